"""Scenario files: the built-in sets load by name; a malformed file fails naming the file, the line and
the field."""

import math
import re
import shutil

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from flipopt.box import Box, BoxPose
from flipopt.errors import InvalidValueError, ScenarioFileError
from flipopt.resources import data_dir
from flipopt.scenario import load_problem_set, load_scenario, problem_set_names

ROOT_PROBLEMS = data_dir("problems")

GOOD = """\
# a comment
name = "t"

[box]
size = [0.2, 0.05, 0.08]
mass = 0.2
friction = 0.8

[scene]
table_height = 0.0

[flip]
turn = "half"
aim = 0.9

[[pose]]
id = "a"
x = 0.5
y = 0.1
yaw = 0.3

[[pose]]
id = "b"
x = 0.6
y = -0.1
"""


def line_of(text: str, line: str, occurrence: int = 0) -> int:
    """The 1-based number of the ``occurrence``-th line equal to ``line``."""
    return [i for i, s in enumerate(text.split("\n"), 1) if s == line][occurrence]


def error_of(tmp_path, text: str) -> str:
    path = tmp_path / "s.toml"
    path.write_text(text)
    with pytest.raises(ScenarioFileError) as info:
        load_problem_set(path)
    return str(info.value)


def test_default_scenario_is_graspable_and_realistic():
    s = load_scenario()
    assert s.box == Box(size=(0.20, 0.05, 0.08), mass=0.2, friction=0.8)
    assert min(s.box.size) < 0.110  # narrower than the WSG-50's stroke
    assert 0.5 <= s.box.friction <= 1.0
    assert s.flip_spec().turn == "quarter"


def test_pose_selection(tmp_path):
    path = tmp_path / "s.toml"
    path.write_text(GOOD)
    assert load_scenario(path).box_pose == BoxPose(0.5, 0.1, 0.3)
    assert load_scenario(path, "b").box_pose == BoxPose(0.6, -0.1, 0.0)
    with pytest.raises(ScenarioFileError, match="pose id 'c' not found; available: a, b"):
        load_scenario(path, "c")
    problems = load_problem_set(path)
    assert problems.name == "t" and [p for p, _ in problems.poses] == ["a", "b"] and problems.paper_success == {}


# (replace this line, by this text or None to delete it, the line reported, what the message says)
MALFORMED = [
    ("mass = 0.2", None, "[box]", r"field 'box.mass' is missing; add to \[box\] a line like: mass = 0.2  # kg"),
    ("mass = 0.2", 'mass = "heavy"', 'mass = "heavy"', r"field 'box.mass' must be a float, got 'heavy'; write it like"),
    ("friction = 0.8", "friction = true", "friction = true", r"'box.friction' must be a float, got True"),
    ("size = [0.2, 0.05, 0.08]", 'size = ["a", 0.05, 0.08]', 'size = ["a", 0.05, 0.08]',
     r"'box.size' must be an array of numbers"),
    ("size = [0.2, 0.05, 0.08]", "size = [0.2, 0.05]", "[box]", r"\[box\]: Box.size must be three positive"),
    ("friction = 0.8", "friction = 1e7", "[box]", r"\[box\]: Box.friction must lie in \(0, 2.0\]"),
    ("mass = 0.2", "mass = -0.2", "[box]", r"Box.mass must be a positive finite mass \[kg\], got -0.2"),
    ("friction = 0.8", "friction = 0.8\nmasss = 0.2", "masss = 0.2",
     r"field 'box.masss' is not a key of \[box\]; did you mean 'mass'\? allowed: size, mass, friction, restitution"),
    ("table_height = 0.0", 'table_height = "low"', 'table_height = "low"', r"'scene.table_height' must be a float"),
    ("table_height = 0.0", "height = 0.0", "height = 0.0",
     r"'scene.height' is not a key of \[scene\]; did you mean 'table_height'\? allowed: table_height"),
    ('turn = "half"', 'turn = "double"', "[flip]", r"\[flip\]: FlipSpec.turn 'double' is not a named flip"),
    ("aim = 0.9", "aim = 2", "[flip]", r"FlipSpec.aim must lie in \(0, 1\]"),
    ("aim = 0.9", "aim = 0.9\nspin = 4.0", "spin = 4.0", r"'flip.spin' is not a key of \[flip\]; allowed: turn, aim"),
    ('name = "t"', 'name = "t"\nnmae = "u"', 'nmae = "u"', r"unknown top-level key 'nmae'; allowed: name, \[box\]"),
    ("[scene]", "[scenery]", "[scenery]", r"unknown top-level key 'scenery'"),
    ('name = "t"', "name = 3", "name = 3", r"field 'name' must be a string, got 3"),
    ("[box]", "[[box]]", "[[box]]", r"field 'box' must be a table: write \[box\]"),
    ("x = 0.6", None, "[[pose]]#1",
     r"field 'pose\[1\].x' \(id 'b'\) is missing; add to \[\[pose\]\] 1 \(id 'b'\) a line like: x = 0.55"),
    ("x = 0.6", 'x = "abc"', 'x = "abc"', r"field 'pose\[1\].x' \(id 'b'\) must be a float, got 'abc'"),
    ("x = 0.6", "x = inf", "[[pose]]#1", r"\[\[pose\]\] 1 \(id 'b'\): BoxPose.x must be finite, got inf"),
    ("yaw = 0.3", "yaww = 0.3", "yaww = 0.3",
     r"field 'pose\[0\].yaww' \(id 'a'\) is not a key of \[\[pose\]\]; did you mean 'yaw'\? allowed: id, x, y, yaw, "),
    ("yaw = 0.3", 'yaw = 0.3\npaper_success = "yes"', 'paper_success = "yes"',
     r"'pose\[0\].paper_success' \(id 'a'\) must be a boolean \(true or false\)"),
    ('id = "a"', "id = 1", "id = 1", r"field 'pose\[0\].id' must be a string, got 1"),
    ('id = "b"', 'id = "a"', 'id = "a"#1',
     r"pose ids must be unique; repeated: a \(field 'pose\[1\].id', first used by pose\[0\] at line 17\); rename"),
    ("x = 0.5", "x = 0.5 0.1", "x = 0.5 0.1", r"not valid TOML: .*\(at line \d+, column \d+\)"),
]


@pytest.mark.parametrize("old, new, at, message", MALFORMED, ids=[m[3][:40] for m in MALFORMED])
def test_malformed_files_name_the_line_and_the_field(tmp_path, old, new, at, message):
    lines = GOOD.split("\n")
    lines[lines.index(old)] = new
    text = "\n".join(line for line in lines if line is not None)
    mark, _, occurrence = at.partition("#")
    error = error_of(tmp_path, text)
    assert error.startswith(f"{tmp_path / 's.toml'}:{line_of(text, mark, int(occurrence or 0))}: "), error
    assert re.search(message, error), error


BOX_TABLE = "[box]\nsize = [0.2, 0.05, 0.08]\nmass = 0.2\nfriction = 0.8\n"


@pytest.mark.parametrize("text, message", [
    (GOOD[:GOOD.index("[[pose]]")], "no poses; add at least one [[pose]] table with id, x, y (and yaw)"),
    (GOOD.replace(BOX_TABLE, ""), "table [box] is missing; add it with size, mass, friction (or an [object]: a "
                                  "catalogue name, a box or a cylinder)"),
])
def test_missing_tables_name_the_file(tmp_path, text, message):
    assert error_of(tmp_path, text) == f"{tmp_path / 's.toml'}: {message}"


def test_pose_table_must_be_an_array(tmp_path):
    text = GOOD[:GOOD.index("[[pose]]")] + "[pose]\nx = 0.5\ny = 0.0\n"
    error = error_of(tmp_path, text)
    assert error.startswith(f"{tmp_path / 's.toml'}:{line_of(text, '[pose]')}: field 'pose' must be an array of tables")


# Random well-formed problem files, one field of one pose broken: the line reported is the broken one.
BREAKS = {
    "missing x": ("x", None, "header", "is missing"),
    "missing y": ("y", None, "header", "is missing"),
    "wrong type": ("x", '"abc"', "key", "must be a float, got 'abc'"),
    "bool yaw": ("yaw", "false", "key", "must be a float, got False"),
    "not finite": ("y", "nan", "header", "BoxPose.y must be finite"),
    "unknown key": ("yaww", "0.1", "key", "is not a key of [[pose]]"),
    "bad id": ("id", "[1]", "key", "must be a string"),
}


@st.composite
def broken_files(draw):
    """(text, line of the error, what the message says), for a file of 1-8 poses with padding lines."""
    n = draw(st.integers(1, 8))
    bad = draw(st.integers(0, n - 1))
    key, value, where, says = BREAKS[draw(st.sampled_from(sorted(BREAKS)))]
    number = st.floats(-1.0, 1.0, allow_nan=False)
    padding = st.lists(st.sampled_from(["", "# note", "  # indented note"]), max_size=3)
    lines = [*draw(padding), "[box]", "size = [0.2, 0.05, 0.08]", "mass = 0.2", "friction = 0.8", *draw(padding)]
    expected = None
    for i in range(n):
        lines += draw(padding)
        lines.append("[[pose]]")
        header = len(lines)
        fields = {"id": f'"p{i}"', "x": repr(draw(number)), "y": repr(draw(number))}
        if draw(st.booleans()):
            fields["yaw"] = repr(draw(number))
        if i == bad:
            if value is None:
                del fields[key]
            else:
                fields[key] = value
        order = draw(st.permutations(sorted(fields)))
        for k in order:
            lines += draw(padding)
            lines.append(f"{k} = {fields[k]}")
            if i == bad and k == key:
                expected = len(lines)
        if i == bad and where == "header":
            expected = header
    return "\n".join(lines) + "\n", expected, says


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(broken_files())
def test_reported_line_is_the_broken_one(tmp_path, case):
    text, line, says = case
    error = error_of(tmp_path, text)
    assert error.startswith(f"{tmp_path / 's.toml'}:{line}: "), (error, text)
    assert says in error


@settings(max_examples=50, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(st.lists(st.tuples(st.floats(-1, 1), st.floats(-1, 1), st.floats(-math.pi, math.pi)), min_size=1, max_size=6))
def test_well_formed_files_load_exactly(tmp_path, poses):
    text = GOOD[:GOOD.index("[[pose]]")] + "".join(
        f'\n[[pose]]\nid = "p{i}"\nx = {x!r}\ny = {y!r}\nyaw = {yaw!r}\n' for i, (x, y, yaw) in enumerate(poses))
    path = tmp_path / "s.toml"
    path.write_text(text)
    problems = load_problem_set(path)
    assert problems.poses == tuple((f"p{i}", BoxPose(*p)) for i, p in enumerate(poses))
    assert problems.base.turn == "half" and problems.base.box_pose == BoxPose(*poses[0])


def test_built_in_sets_by_name():
    assert {"default", "paper_table1", "random100", "random200", "axis_aligned", "hard"} <= set(problem_set_names())
    assert len(load_problem_set("random200").poses) == 200
    assert load_scenario("paper_table1", "paper07").box_pose.yaw == 0.064
    paper = load_problem_set("paper_table1")
    assert sum(paper.paper_success.values()) == 6 and len(paper.paper_success) == 10  # the paper's 60 %
    with pytest.raises(ScenarioFileError, match="built-in sets: axis_aligned, default, hard, paper_table1"):
        load_problem_set("random300")


def test_an_existing_path_wins_over_a_built_in_name(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "random200").write_text(GOOD)
    assert load_problem_set("random200").name == "t"


def test_missing_file(tmp_path):
    with pytest.raises(ScenarioFileError, match=r"cannot read scenario .*nope\.toml'?: no such file"):
        load_scenario(tmp_path / "nope.toml")


def test_a_problem_set_with_another_flip_takes_that_flips_default_aim():
    from flipopt.physics import HALF_FLIP_AIM

    problems = load_problem_set("random200")
    half = problems.with_turn("half")
    assert half.poses == problems.poses and half.base.turn == "half"
    assert half.base.flip_spec().aim == HALF_FLIP_AIM
    assert problems.with_turn(2.5).base.turn == 2.5
    with pytest.raises(InvalidValueError, match="not a named flip"):
        problems.with_turn("double")


@pytest.mark.parametrize("table, expected", [
    ('[object]\nname = "ycb-sugar-box"\n', Box((0.175, 0.038, 0.089), 0.514)),
    ('[object]\nshape = "cylinder"\ndiameter = 0.066\nlength = 0.101\nmass = 0.349\n',
     Box.cylinder(0.066, 0.101, 0.349)),
    ('[object]\nshape = "box"\nsize = [0.1, 0.04, 0.06]\nmass = 0.15\nfriction = 0.7\n',
     Box((0.1, 0.04, 0.06), 0.15, 0.7)),
    ('[object]\nshape = "box"\nsize = [0.1, 0.04, 0.06]\nmass = 0.15\ncom_offset = [0.01, 0.0, -0.005]\n',
     Box((0.1, 0.04, 0.06), 0.15, com_offset=(0.01, 0.0, -0.005))),
    ('[object]\nname = "ycb-sugar-box"\ncom_offset = [0.02, 0.0, 0.0]\n',
     Box((0.175, 0.038, 0.089), 0.514, com_offset=(0.02, 0.0, 0.0))),
    ('[box]\nsize = [0.2, 0.05, 0.08]\nmass = 0.2\nfriction = 0.8\ncom_offset = [0.0, 0.0, 0.01]\n',
     Box(com_offset=(0.0, 0.0, 0.01))),
])
def test_an_object_table_names_a_catalogue_object_a_box_or_a_cylinder(tmp_path, table, expected):
    path = tmp_path / "s.toml"
    path.write_text(GOOD.replace(BOX_TABLE, table))
    assert load_problem_set(path).base.box == expected


@pytest.mark.parametrize("table, mark, message", [
    ('[object]\nname = "ycb-sugar-box"\nmass = 0.3\n', "mass = 0.3", r"has its own figures; drop mass"),
    ('[object]\nname = "ycb-soup"\n', 'name = "ycb-soup"', r"object 'ycb-soup' does not exist; available: default-box"),
    ('[object]\nshape = "cone"\nmass = 0.3\n', 'shape = "cone"', r'shape must be "box" or "cylinder"'),
    ('[object]\nshape = "cylinder"\ndiameter = 0.066\nmass = 0.3\n', "[object]", r"a cylinder needs length"),
    ('[object]\nshape = "cylinder"\ndiameter = 0.066\nlength = 0.1\nsize = [1, 1, 1]\nmass = 0.3\n',
     "size = [1, 1, 1]", r"a cylinder has no size; give diameter, length, mass"),
    ('[object]\nshape = "cylinder"\ndiameter = 0.1\nlength = 0.08\nmass = 0.3\n', "[object]",
     r"\[object\]: a cylinder 100 mm across and 80 mm long is no longer than it is wide"),
    (BOX_TABLE + '[object]\nname = "ycb-sugar-box"\n', "[object]", r"give the object once: \[box\] or \[object\]"),
])
def test_a_bad_object_table_names_its_line_and_what_to_change(tmp_path, table, mark, message):
    text = GOOD.replace(BOX_TABLE, table)
    error = error_of(tmp_path, text)
    assert error.startswith(f"{tmp_path / 's.toml'}:{line_of(text, mark)}: "), error
    assert re.search(message, error), error


def test_a_set_names_its_robot_by_name_or_by_a_path_beside_it(tmp_path):
    text = (ROOT_PROBLEMS / "default.toml").read_text()
    assert load_problem_set(ROOT_PROBLEMS / "default.toml").base.robot == "iiwa14_wsg50"
    panda = tmp_path / "panda.toml"
    panda.write_text(text.replace("[scene]", '[scene]\nrobot = "panda"', 1))
    assert load_problem_set(panda).scenario(load_problem_set(panda).poses[0][0]).robot == "panda"
    mine = tmp_path / "mine"
    shutil.copytree(data_dir("robots") / "panda", mine)
    by_path = tmp_path / "by_path.toml"
    by_path.write_text(text.replace("[scene]", '[scene]\nrobot = "mine"', 1))
    assert load_problem_set(by_path).base.robot == str(mine)
    unknown = tmp_path / "unknown.toml"
    unknown.write_text(text.replace("[scene]", '[scene]\nrobot = "no_such_robot"', 1))
    line = unknown.read_text().splitlines().index('robot = "no_such_robot"') + 1
    message = rf"unknown.toml:{line}: \[scene\] robot: robot 'no_such_robot' not found"
    with pytest.raises(ScenarioFileError, match=message):
        load_problem_set(unknown)
