"""Scenario files: the built-in default loads; malformed files name the file and the field."""

import pytest

from flipopt.box import Box, BoxPose
from flipopt.errors import ScenarioFileError
from flipopt.scenario import load_scenario

GOOD = """
name = "t"
[box]
size = [0.2, 0.05, 0.08]
mass = 0.2
friction = 0.8
[flip]
turn = "half"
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


@pytest.mark.parametrize(
    "change, message",
    [
        (("mass = 0.2\n", ""), "'box.mass' is missing"),
        (("mass = 0.2", 'mass = "heavy"'), "'box.mass' must be float"),
        (("friction = 0.8", "friction = 1e7"), r"\[box\] Box.friction must lie in"),
        (('turn = "half"', 'turn = "double"'), "is not a named flip"),
        (("x = 0.5", "x = 0.5 0.1"), "s.toml"),  # TOML syntax error names the file (and line)
    ],
)
def test_malformed_files_name_the_field(tmp_path, change, message):
    path = tmp_path / "s.toml"
    path.write_text(GOOD.replace(*change, 1))
    with pytest.raises(ScenarioFileError, match=message):
        load_scenario(path)


def test_missing_file(tmp_path):
    with pytest.raises(ScenarioFileError, match="cannot read scenario"):
        load_scenario(tmp_path / "nope.toml")
