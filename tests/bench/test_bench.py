"""The benchmark: rows for every pose and planner, failures recorded, the summary's figures."""

import csv

import pytest

from flipopt.bench import RESULT_COLUMNS, run_benchmark, summarise, write_results
from flipopt.cli import main
from flipopt.errors import ScenarioFileError
from flipopt.scenario import load_problem_set
from stubs import replace

SET = """
name = "tiny"
[box]
size = [0.20, 0.05, 0.08]
mass = 0.2
friction = 0.8
[flip]
turn = "quarter"
[[pose]]
id = "near"
x = 0.55
y = 0.05
yaw = 0.2
[[pose]]
id = "far"
x = 1.3
y = 0.0
[[pose]]
id = "side"
x = 0.1
y = 0.6
yaw = -1.0
"""


@pytest.fixture
def problems(tmp_path):
    path = tmp_path / "tiny.toml"
    path.write_text(SET)
    return load_problem_set(path)


def test_rows_for_every_pose_and_planner_with_failures_recorded(problems, tmp_path):
    rows = run_benchmark(problems, ["ik", "ruckig"])
    assert [(r.planner, r.problem_id) for r in rows] == [
        (p, i) for p in ("ik", "ruckig") for i in ("near", "far", "side")]
    far = [r for r in rows if r.problem_id == "far"]
    assert all(not r.solved and r.error.startswith("UnreachableError") for r in far)
    solved = [r for r in rows if r.solved]
    assert len(solved) == 4 and all(0 < r.max_qd_ratio <= 0.9 + 1e-3 for r in solved)
    path = write_results(rows, tmp_path / "out" / "results.csv")
    with path.open() as f:
        table = list(csv.DictReader(f))
    assert tuple(table[0]) == RESULT_COLUMNS and len(table) == 6
    text = summarise(rows, problems)
    assert "| ik | 2/3 (66.7 %)" in text and "UnreachableError" in text and "cores" in text


def test_bench_command(problems, tmp_path, capsys):
    import json

    path = tmp_path / "tiny.toml"
    assert main(["bench", "--problems", str(path), "--planners", "ruckig", "--limit", "2", "--out",
                 str(tmp_path / "b")]) == 0
    assert (tmp_path / "b" / "results.csv").exists() and (tmp_path / "b" / "summary.md").exists()
    with (tmp_path / "b" / "results.csv").open() as f:
        assert [row["problem_id"] for row in csv.DictReader(f)] == ["near", "far"]  # --limit 2: the first two
    assert "--limit 2" in json.loads((tmp_path / "b" / "run.json").read_text())["command"]
    lines = capsys.readouterr().out.splitlines()  # short lines; the page is summary.md (printed with --verbose)
    assert lines[0].startswith("ruckig: 1/2 planned, median plan time ") and lines[0].endswith(" s")
    assert f"wrote: {tmp_path / 'b' / 'summary.md'}" in lines and "# Benchmark" not in "\n".join(lines)
    assert main(["bench", "--problems", str(path), "--limit", "0", "--out", str(tmp_path / "b")]) == 2
    assert "--limit 0" in capsys.readouterr().err
    assert main(["bench", "--problems", str(path), "--planners", "nope", "--out", str(tmp_path / "b")]) == 2
    assert "planner 'nope' does not exist" in capsys.readouterr().err


def test_first_poses_keeps_the_first_n_and_their_targets(tmp_path):
    from flipopt.bench import first_poses
    from flipopt.errors import InvalidValueError

    path = tmp_path / "placed.toml"
    path.write_text(PLACED)
    problems = load_problem_set(path)
    two = first_poses(problems, 2)
    assert [pid for pid, _ in two.poses] == ["near", "far"] and two.land_at == {"near": (0.45, -0.1)}
    assert first_poses(problems, None) is problems and first_poses(problems, 10).poses == problems.poses
    with pytest.raises(InvalidValueError, match="at least 1"):
        first_poses(problems, 0)


def test_shipped_problem_sets_load():
    from flipopt.resources import data_dir

    assert len(load_problem_set(data_dir("problems") / "random200.toml").poses) == 200
    paper = load_problem_set(data_dir("problems") / "paper_table1.toml")
    assert len(paper.poses) == 10 and paper.poses[0] == ("paper01", paper.poses[0][1])
    assert paper.poses[6][1].yaw == 0.064


def test_duplicate_pose_ids_are_refused(tmp_path):
    path = tmp_path / "dup.toml"
    path.write_text(SET.replace('id = "far"', 'id = "near"'))
    with pytest.raises(ScenarioFileError, match="repeated: near"):
        load_problem_set(path)


def test_a_planner_without_its_extra_fails_before_any_work(problems, monkeypatch):
    import sys

    from flipopt.errors import MissingExtraError

    from tests.bench.conftest import RecordingExecutor

    monkeypatch.setitem(sys.modules, "pydrake", None)  # `import pydrake` now raises ImportError
    executor = RecordingExecutor()
    with pytest.raises(MissingExtraError, match=r"pip install -e '\.\[drake\]'"):
        run_benchmark(problems, ["ik", "drake-kto"], executor=executor)
    assert executor.tasks == []


def test_bench_sim_records_the_cells_errors_in_run_json_and_the_summary(tmp_path, monkeypatch, capsys):
    import json

    from flipopt.bench import BenchRow, Perturbation

    seen = {}

    def fake_benchmark(problems, names, *, simulate, perceive, executor, progress, perturbation, engine="pybullet",
                       robots=None):
        seen["perturbation"] = perturbation
        return [BenchRow(pid, names[0], True, "", 0.01, sim_success="true", final_tilt_deg="0.50")
                for pid, _ in problems.poses]

    replace(monkeypatch, "flipopt.bench.run_benchmark", fake_benchmark)
    out = tmp_path / "b"
    assert main(["bench", "--problems", "paper_table1", "--planners", "ik", "--sim", "--release-delay=-0.005",
                 "--grasp-offset", "0.005", "--tracking", "lag", "--no-plots", "--out", str(out)]) == 0
    assert seen["perturbation"] == Perturbation(release_delay_s=-0.005, grasp_offset_m=0.005, tracking="lag")
    info = json.loads((out / "run.json").read_text())
    assert (info["release_delay_s"], info["grasp_offset_m"], info["tracking"]) == (-0.005, 0.005, "lag")
    assert "--release-delay=-0.005 --grasp-offset 0.005 --tracking lag" in info["command"]
    summary = (out / "summary.md").read_text().splitlines()
    assert summary[2] == "Cell: release 5 ms early, grasp 5 mm off centre, lag tracking (docs/simulation.md)."
    capsys.readouterr()
    assert main(["bench", "--problems", "paper_table1", "--planners", "ik", "--sim", "--no-plots", "--verbose",
                 "--out", str(out)]) == 0
    assert seen["perturbation"] == Perturbation()
    printed = capsys.readouterr().out
    assert printed.startswith("# Benchmark: paper_table1") and "\nik in the cell: 10/10 upright\n" in printed
    assert json.loads((out / "run.json").read_text())["tracking"] == "ideal"


PLACED = SET.replace('yaw = 0.2\n', 'yaw = 0.2\nland_at = [0.45, -0.1]\n').replace(
    'yaw = -1.0\n', 'yaw = -1.0\nland_at = [0.02, 0.05]\n')


def test_a_flip_to_a_place_is_planned_and_reported_per_pose(tmp_path):
    path = tmp_path / "placed.toml"
    path.write_text(PLACED)
    problems = load_problem_set(path)
    assert problems.land_at == {"near": (0.45, -0.1), "side": (0.02, 0.05)}
    rows = {r.problem_id: r for r in run_benchmark(problems, ["ik"])}
    near, far, side = rows["near"], rows["far"], rows["side"]
    assert near.solved and (near.target_x, near.target_y) == (0.45, -0.1)
    assert not side.solved and side.error.startswith("TargetOutOfReachError") and "on the robot" in side.error
    assert side.target_x == 0.02 and far.target_x != far.target_x  # nan: no target
    write_results(list(rows.values()), tmp_path / "results.csv")
    from flipopt.bench import read_results

    again = {r.problem_id: r for r in read_results(tmp_path / "results.csv")}
    assert again["near"].target_y == -0.1 and again["side"].target_x == 0.02
    text = summarise(list(rows.values()), problems)
    assert "## Flips to a place" in text and "| ik | 2 | 1 | 0/0 |" in text


def test_a_bad_target_in_a_problem_set_names_its_line(tmp_path):
    path = tmp_path / "bad.toml"
    path.write_text(SET.replace('yaw = 0.2\n', 'yaw = 0.2\nland_at = [0.45]\n'))
    with pytest.raises(ScenarioFileError, match="land_at"):
        load_problem_set(path)
