"""``--robot NAME|PATH`` on every command that plans, simulates, perceives or benchmarks, ``bench
--robots A,B``, flip.json naming its robot, and ``play`` refusing another robot's file."""

from __future__ import annotations

import csv
import json
import shutil
from pathlib import Path

import pytest

from flipopt.cli import main
from flipopt.cli.parser import DEFAULT_ROBOT, build_parser
from flipopt.robot.model import RobotDescription, RobotModel
from stubs import replace

ROBOT_COMMANDS = {  # a command that takes --robot, and the rest of a command line it parses
    "demo": [],
    "flip": ["--x", "0.6", "--y", "0.1"],
    "perceive": ["--x", "0.6", "--y", "0.1"],
    "feasibility": [],
    "robustness": [],
    "robot": [],
}


def never(*args, **kwargs):
    raise AssertionError("the work ran though the robot was refused")


@pytest.fixture
def panda_copy(tmp_path) -> Path:
    """A user's own robot: the Panda's description under another name, in a temporary folder."""
    source = RobotDescription.load("panda").toml_path
    folder = tmp_path / "my_panda"
    folder.mkdir()
    text = source.read_text()
    assert 'name = "panda"' in text
    (folder / "robot.toml").write_text(text.replace('name = "panda"', 'name = "my_panda"', 1))
    return folder


# ----- parsing -----------------------------------------------------------------------------------------


def test_every_command_that_plans_simulates_perceives_or_benchmarks_takes_a_robot():
    parser = build_parser()
    assert DEFAULT_ROBOT == __import__("flipopt.robot.model", fromlist=["DEFAULT_ROBOT"]).DEFAULT_ROBOT
    for command, rest in ROBOT_COMMANDS.items():
        assert parser.parse_args([command, *rest]).robot == DEFAULT_ROBOT, command
        assert parser.parse_args([command, *rest, "--robot", "panda"]).robot == "panda", command
    assert parser.parse_args(["play", "out"]).robot is None  # the file's robot
    assert parser.parse_args(["play", "out", "--robot", "panda"]).robot == "panda"
    bench = ["bench", "--problems", "random200"]
    assert parser.parse_args(bench).robots is None  # the problem set's [scene] robot
    assert parser.parse_args([*bench, "--robots", "iiwa14_wsg50, panda"]).robots == ("iiwa14_wsg50", "panda")


@pytest.mark.parametrize("value", ["a,,b", ",", "panda,panda"])
def test_a_malformed_robots_list_is_a_usage_error(value, capsys):
    with pytest.raises(SystemExit) as exited:
        build_parser().parse_args(["bench", "--problems", "random200", "--robots", value])
    assert exited.value.code == 2 and "--robots" in capsys.readouterr().err


def test_the_recorded_command_names_the_robots():
    from flipopt.cli.common import command_line

    args = build_parser().parse_args(["bench", "--problems", "p", "--robots", "iiwa14_wsg50,panda"])
    command = command_line(args)
    assert "--robots iiwa14_wsg50,panda" in command
    assert build_parser().parse_args(command.split()[1:]).robots == ("iiwa14_wsg50", "panda")
    assert "--robot" not in command_line(build_parser().parse_args(["flip", "--x", "0.6", "--y", "0"]))


# ----- refusals before any work ------------------------------------------------------------------------


COMMAND_LINES = [
    ["flip", "--x", "0.6", "--y", "0.1", "--planner", "ik"],
    ["flip", "--x", "0.6", "--y", "0.1", "--planner", "ik", "--sim"],
    ["demo", "--no-pictures"],
    ["perceive", "--x", "0.6", "--y", "0.1"],
    ["feasibility"],
    ["robustness", "--planners", "ik", "--poses", "1"],
    ["robot"],
]


@pytest.mark.parametrize("argv", COMMAND_LINES, ids=lambda a: " ".join(a[:2]))
def test_an_unknown_robot_is_refused_with_the_robots_there_are(argv, tmp_path, monkeypatch, capsys):
    for target in ("flipopt.planning.plan_flip", "flipopt.run.run_flip", "flipopt.sim.scene.Scene",
                   "flipopt.bench.robustness.run_study", "flipopt.release.targets.ReleaseTargets"):
        replace(monkeypatch, target, never)
    out = ["--out", str(tmp_path / "out")] if argv[0] not in ("perceive", "robot") else []
    assert main([*argv, *out, "--robot", "ur5"]) == 2
    err = capsys.readouterr().err
    assert "--robot: robot 'ur5' not found" in err and "available: iiwa14_wsg50, panda" in err


@pytest.mark.parametrize("argv", COMMAND_LINES, ids=lambda a: " ".join(a[:2]))
def test_a_path_without_a_description_says_what_is_missing(argv, tmp_path, monkeypatch, capsys):
    for target in ("flipopt.planning.plan_flip", "flipopt.run.run_flip", "flipopt.sim.scene.Scene",
                   "flipopt.bench.robustness.run_study", "flipopt.release.targets.ReleaseTargets"):
        replace(monkeypatch, target, never)
    empty = tmp_path / "my_robot"
    empty.mkdir()
    out = ["--out", str(tmp_path / "out")] if argv[0] not in ("perceive", "robot") else []
    assert main([*argv, *out, "--robot", str(empty)]) == 2
    assert f"{empty / 'robot.toml'} is missing" in capsys.readouterr().err


def test_bench_refuses_an_unknown_robot_and_two_descriptions_of_one_name(tmp_path, monkeypatch, capsys, panda_copy):
    replace(monkeypatch, "flipopt.bench.run_benchmark", never)
    base = ["bench", "--problems", "paper_table1", "--planners", "ik", "--out", str(tmp_path / "b")]
    assert main([*base, "--robots", "iiwa14_wsg50,ur5"]) == 2
    assert "--robots: robot 'ur5' not found" in capsys.readouterr().err
    twin = tmp_path / "twin"
    shutil.copytree(panda_copy, twin)
    assert main([*base, "--robots", f"{panda_copy},{twin}"]) == 2
    assert "more than one description is named 'my_panda'" in capsys.readouterr().err


# ----- a user's own robot, by path ---------------------------------------------------------------------


def test_a_copy_of_the_pandas_description_loads_by_path_and_its_model_builds(panda_copy, capsys):
    from flipopt.cli.common import robot_of

    description = RobotDescription.load(panda_copy)
    panda = RobotDescription.load("panda")
    assert description.name == "my_panda" and description.arm_joints == panda.arm_joints
    model = RobotModel(description)
    assert model.name == "my_panda" and model.dof == 7
    assert robot_of(str(panda_copy / "robot.toml")) == str((panda_copy / "robot.toml").resolve())
    assert main(["robot", "--robot", str(panda_copy)]) == 0
    assert capsys.readouterr().out.startswith("robot: my_panda, 7 arm joints")


# ----- flip.json names its robot, and play plays only on it --------------------------------------------


@pytest.fixture(scope="module")
def planned(tmp_path_factory) -> Path:
    """A planned iiwa flip (flip.csv + flip.json)."""
    out = tmp_path_factory.mktemp("planned")
    assert main(["flip", "--x", "0.6", "--y", "0.1", "--yaw", "0.3", "--planner", "ik", "--out", str(out)]) == 0
    return out


def copy_of(planned: Path, tmp_path: Path, **robot: object) -> Path:
    """``planned`` copied into ``tmp_path``, its flip.json's ``robot`` section changed by ``robot``
    (None: the key removed)."""
    folder = tmp_path / f"copy{len(list(tmp_path.glob('copy*')))}"
    shutil.copytree(planned, folder)
    doc = json.loads((folder / "flip.json").read_text())
    for key, value in robot.items():
        if value is None:
            del doc["robot"][key]
        else:
            doc["robot"][key] = value
    (folder / "flip.json").write_text(json.dumps(doc))
    return folder


def test_flip_json_names_the_robot_its_description_hash_and_its_joints(planned):
    from flipopt.io.flipfile import read_flip
    from flipopt.planning import shared_robot
    from flipopt.problem import RobotIdentity

    robot = shared_robot()
    doc = json.loads((planned / "flip.json").read_text())["robot"]
    assert doc["name"] == "iiwa14_wsg50" and doc["joints"] == list(robot.description.arm_joints)
    assert doc["description_sha256"] == RobotIdentity.of(robot).files_sha256
    with (planned / "flip.csv").open() as f:
        assert next(csv.reader(f))[1:8] == ["q1", "q2", "q3", "q4", "q5", "q6", "q7"]  # the joints' order: above
    record = read_flip(planned)[1]
    assert (record.robot_name, record.robot_description_sha256) == ("iiwa14_wsg50", doc["description_sha256"])
    assert record.robot_joints == tuple(doc["joints"])


def test_play_refuses_another_robots_file(planned, tmp_path, monkeypatch, capsys):
    replace(monkeypatch, "flipopt.sim.scene.Scene", never)
    assert main(["play", str(planned), "--robot", "panda"]) == 2
    assert "was planned for robot 'iiwa14_wsg50'; --robot 'panda' is robot 'panda'" in capsys.readouterr().err
    pandas = copy_of(planned, tmp_path, name="panda")  # a file that says panda, with the iiwa's hash
    assert main(["play", str(pandas)]) == 2
    err = capsys.readouterr().err
    assert "was planned for robot 'panda' (description sha256 " in err
    assert "this flipopt's 'panda' has " in err and "replan, or pass --robot PATH" in err


def test_play_refuses_an_unknown_robot_and_a_description_that_changed(planned, tmp_path, monkeypatch, capsys):
    replace(monkeypatch, "flipopt.sim.scene.Scene", never)
    unknown = copy_of(planned, tmp_path, name="ur5")
    assert main(["play", str(unknown)]) == 2
    err = capsys.readouterr().err
    assert "was planned for robot 'ur5', which this flipopt does not know" in err
    assert "available: iiwa14_wsg50, panda" in err and "pass --robot PATH" in err
    changed = copy_of(planned, tmp_path, description_sha256="0" * 64)
    assert main(["play", str(changed)]) == 2
    assert f"(description sha256 {'0' * 64}); this flipopt's 'iiwa14_wsg50' has " in capsys.readouterr().err


def test_play_takes_the_description_the_flip_was_planned_with_by_path(planned, tmp_path):
    from flipopt.cli.play import recorded_robot
    from flipopt.io.flipfile import read_flip
    from flipopt.robot.model import DESCRIPTION_FILE

    record = read_flip(planned)[1]
    source = RobotDescription.load()
    same = tmp_path / "iiwa_here"  # the same description, kept elsewhere
    same.mkdir()
    (same / source.urdf_path.name).write_bytes(source.urdf_path.read_bytes())
    (same / DESCRIPTION_FILE).write_bytes(source.toml_path.read_bytes())
    assert recorded_robot(record, str(same), planned / "flip.json").description.toml_path == same / DESCRIPTION_FILE
    assert recorded_robot(record, None, planned / "flip.json").name == "iiwa14_wsg50"
    older = read_flip(copy_of(planned, tmp_path, description_sha256=None, joints=None))[1]
    assert older.robot_description_sha256 is None and older.robot_joints is None
    assert recorded_robot(older, None, planned / "flip.json").name == "iiwa14_wsg50"  # taken by its name


def test_play_plays_the_file_on_its_robot(planned, capsys):
    assert main(["play", str(planned)]) == 0
    out = capsys.readouterr().out
    assert out.startswith("UPRIGHT") and "\nrobot: iiwa14_wsg50\n" in out


# ----- bench --robots ----------------------------------------------------------------------------------


def test_bench_compares_robots_side_by_side_in_one_table(tmp_path, monkeypatch, capsys):
    from flipopt.bench import BenchRow, read_results
    from flipopt.bench.first_plan import FirstPlan

    seen = {}

    def fake_benchmark(problems, names, *, robots, **kwargs):
        seen["robots"] = robots
        return [BenchRow(pid, name, robot == "iiwa14_wsg50", "", 0.01, 3.0, 0.5, 0.5, 3.6, 10.0, robot=robot)
                for robot in robots for name in names for pid, _ in problems.poses]

    def fake_first_plans(tasks):
        seen["first"] = sorted({(t.planner, t.robot) for t in tasks})
        return {"ik (iiwa14_wsg50)": FirstPlan("ik", "x", 2.0, 1.0, 0.1, 0.0, True),
                "ik (panda)": FirstPlan("ik", "x", 3.0, 1.0, 0.2, 0.0, False, "PlanningError: no")}

    replace(monkeypatch, "flipopt.bench.run_benchmark", fake_benchmark)
    replace(monkeypatch, "flipopt.bench.first_plan.first_plans", fake_first_plans)
    out = tmp_path / "b"
    assert main(["bench", "--problems", "paper_table1", "--planners", "ik", "--robots", "iiwa14_wsg50,panda",
                 "--limit", "2", "--no-plots", "--out", str(out)]) == 0
    assert seen["robots"] == ["iiwa14_wsg50", "panda"]
    assert seen["first"] == [("ik", "iiwa14_wsg50"), ("ik", "panda")]
    rows = read_results(out / "results.csv")
    assert [(r.robot, r.solved) for r in rows] == [("iiwa14_wsg50", True)] * 2 + [("panda", False)] * 2
    with (out / "results.csv").open() as f:
        assert next(csv.reader(f))[-1] == "robot"
    summary = (out / "summary.md").read_text()
    assert "| planner | robot | solved |" in summary and "Robots: iiwa14_wsg50, panda" in summary
    assert "| ik | iiwa14_wsg50 | 2/2 (100.0 %) |" in summary and "| ik | panda | 0/2 (0.0 %) |" in summary
    assert "| 3.00 (failed) |" in summary  # the panda's first plan
    info = json.loads((out / "run.json").read_text())
    assert info["robots"] == ["iiwa14_wsg50", "panda"] and "--robots iiwa14_wsg50,panda" in info["command"]
    printed = capsys.readouterr().out
    assert "ik (iiwa14_wsg50): 2/2 planned" in printed and "ik (panda): 0/2 planned" in printed


def test_bench_tasks_carry_each_robot_to_the_workers(panda_copy):
    from flipopt.bench import bench_tasks
    from flipopt.scenario import load_problem_set

    problems = load_problem_set("paper_table1")
    tasks = bench_tasks(problems, ["ik", "ruckig"], robots=["iiwa14_wsg50", str(panda_copy)])
    assert len(tasks) == 4 * len(problems.poses)
    assert [t.robot for t in tasks[:: len(problems.poses)]] == ["iiwa14_wsg50"] * 2 + [str(panda_copy)] * 2
    assert {t.robot for t in bench_tasks(problems, ["ik"])} == {DEFAULT_ROBOT}


def test_a_results_file_without_the_robot_column_reads_with_it_empty(tmp_path):
    from flipopt.bench import RESULT_COLUMNS, BenchRow, read_results, write_results

    path = write_results([BenchRow("p1", "ik", True, "", 0.01, robot="panda")], tmp_path / "results.csv")
    assert read_results(path)[0].robot == "panda"
    lines = path.read_text().splitlines()
    assert lines[0].endswith(",robot") and RESULT_COLUMNS[-1] == "robot"
    path.write_text("\n".join([lines[0].removesuffix(",robot"), lines[1].removesuffix(",panda")]) + "\n")
    assert read_results(path)[0].robot == ""


def test_a_users_own_robot_plans_by_path_and_plays_only_from_its_description(tmp_path, capsys):
    """A copy of the iiwa's description under another name, in a temporary folder: `flip --robot PATH`
    plans for it, flip.json names it, and `play` finds it only by its path."""
    source = RobotDescription.load()
    mine = tmp_path / "my_iiwa"
    mine.mkdir()
    (mine / source.urdf_path.name).write_bytes(source.urdf_path.read_bytes())
    text = source.toml_path.read_text()
    assert 'name = "iiwa14_wsg50"' in text
    (mine / "robot.toml").write_text(text.replace('name = "iiwa14_wsg50"', 'name = "my_iiwa"', 1))
    out = tmp_path / "out"
    assert main(["flip", "--x", "0.6", "--y", "0.1", "--yaw", "0.3", "--planner", "ik", "--robot", str(mine),
                 "--out", str(out), "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["plan"]["robot"] == "my_iiwa"
    assert json.loads((out / "flip.json").read_text())["robot"]["name"] == "my_iiwa"
    assert main(["play", str(out)]) == 2
    assert "planned for robot 'my_iiwa', which this flipopt does not know" in capsys.readouterr().err
    assert main(["play", str(out), "--robot", str(mine / "robot.toml")]) == 0
    assert "\nrobot: my_iiwa\n" in capsys.readouterr().out


def test_perceive_looks_with_the_named_robot_in_the_cell(capsys):
    assert main(["perceive", "--x", "0.5", "--y", "0.1", "--yaw", "0.3", "--robot", "panda"]) == 0
    seen = json.loads(capsys.readouterr().out)
    assert seen["robot"] == "panda" and seen["error"]["position_m"] < 0.002


def test_bench_flies_the_robot_its_problem_set_names_unless_robots_says(monkeypatch, tmp_path):
    """random200_panda names the Panda: bench takes it without --robots, and --robots overrides it."""
    from flipopt.cli.bench import prepare

    args = build_parser().parse_args(["bench", "--problems", "random200_panda", "--out", str(tmp_path / "a")])
    assert prepare(args).robot_names == ["panda"]
    args = build_parser().parse_args(["bench", "--problems", "random200_panda", "--robots", "iiwa14_wsg50",
                                      "--out", str(tmp_path / "b")])
    assert prepare(args).robot_names == ["iiwa14_wsg50"]
