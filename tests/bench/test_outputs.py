"""results.csv round trip, the plots, and the summary's simulated sections."""

import math
from dataclasses import replace

import pytest

from flipopt.bench import BenchRow, read_results, summarise, write_results
from flipopt.bench.plots import outcome, write_plots
from flipopt.errors import ResultsFileError
from flipopt.scenario import load_problem_set

ROWS = [
    BenchRow("paper01", "ik", True, "", 0.021, 3.45, 0.9, 0.8955, 3.8996506196797203, 19.62, "true", "0.00"),
    BenchRow("paper02", "ik", True, "", 0.023, 3.56, 0.9, 0.8955, 3.9, 19.62, "false", "90.00"),
    BenchRow("paper01", "opt", False, "PlanningError: no, because", 0.4),
    BenchRow("paper02", "opt", True, "", 0.35, 5.6, 0.9, 0.9, 3.6, 19.6, "true", "0.01"),
]


@pytest.fixture(scope="module")
def paper():
    return load_problem_set("problems/paper_table1.toml")


def test_results_csv_round_trip_is_exact(tmp_path):
    path = write_results(ROWS, tmp_path / "results.csv")
    back = read_results(path)
    assert len(back) == len(ROWS)
    for read, written in zip(back, ROWS, strict=True):
        for a, b in zip(read.__dict__.values(), written.__dict__.values(), strict=True):
            assert a == b or (math.isnan(a) and math.isnan(b))


def test_results_written_before_the_mujoco_columns_read_back_with_them_empty(tmp_path):
    path = write_results(ROWS, tmp_path / "results.csv")
    lines = path.read_text().splitlines()
    old = "\n".join(line.rsplit(",", 2)[0] for line in lines) + "\n"  # the last two columns dropped
    path.write_text(old)
    back = read_results(path)
    assert [r.sim_success for r in back] == [r.sim_success for r in ROWS]
    assert all(r.mujoco_success == "" and r.mujoco_ideal_success == "" for r in back)


def test_summary_reports_both_engines_and_where_they_disagree(paper):
    rows = [replace(ROWS[0], mujoco_success="true", mujoco_ideal_success="true"),
            replace(ROWS[1], mujoco_success="true", mujoco_ideal_success="true"), ROWS[2],
            replace(ROWS[3], mujoco_success="true", mujoco_ideal_success="false")]
    text = summarise(rows, paper)
    assert "| ik | 1/2 (50.0 %) | 2/2 (100.0 %) | 2/2 (100.0 %) | 1/2 (50.0 %) |" in text
    assert "| opt | 1/1 (100.0 %) | 1/1 (100.0 %) | 0/1 (0.0 %) | 1/1 (100.0 %) |" in text
    assert "- ik paper02: PyBullet fell (90.00 deg), MuJoCo upright" in text
    assert "Two engines" not in summarise(ROWS, paper)


def test_malformed_results_name_the_line(tmp_path):
    path = write_results(ROWS, tmp_path / "results.csv")
    lines = path.read_text().splitlines()
    lines[3] = lines[3].replace("False", "maybe", 1)
    path.write_text("\n".join(lines) + "\n")
    with pytest.raises(ResultsFileError, match=r"results.csv:4: expected True or False, got 'maybe'"):
        read_results(path)
    path.write_text("a,b\n1,2\n")
    with pytest.raises(ResultsFileError, match="the header must be problem_id,planner"):
        read_results(path)


def test_summary_reports_simulated_success_and_the_flips_that_fell(paper):
    text = summarise(ROWS, paper, run_info="Run: `flipopt bench ...`")
    assert "| ik | 1/2 | 50.0 % | 9.5-90.5 % |" in text
    assert "- ik: paper02 (90.00 deg)" in text and "- opt paper01: PlanningError: no, because" in text
    assert "Run: `flipopt bench ...`" in text


def test_outcome_is_the_verdict_when_simulated_else_solved():
    assert [outcome(r) for r in ROWS] == [True, False, False, True]
    assert outcome(BenchRow("x", "ik", True, "", 0.1)) and not outcome(BenchRow("x", "ik", False, "e", 0.1))


def test_plots_are_written_as_png(paper, tmp_path):
    paths = write_plots(ROWS, paper, tmp_path)
    assert [p.name for p in paths] == ["outcomes_xy.png", "outcomes_yaw.png", "plan_times.png"]
    for p in paths:
        assert p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and p.stat().st_size > 10_000


def test_the_summary_checks_the_predicted_tolerance_against_the_cell(paper):
    """A run with the release 5 ms early: plans predicted to survive it (tolerance_early_ms >= 5) against
    those predicted not to, with how many of each stood; no such section for a nominal run."""
    rows = [replace(ROWS[0], tolerance_early_ms=8.0), replace(ROWS[1], tolerance_early_ms=12.0),
            replace(ROWS[3], tolerance_early_ms=3.0), replace(ROWS[3], problem_id="paper03", tolerance_early_ms=4.0,
                                                          sim_success="false")]
    text = summarise(rows, paper, release_delay_s=-0.005)
    assert "## Predicted tolerances against the cell" in text and "the release 5 ms early" in text
    assert "| ik | 2 | 1/2 (50.0 %) | 0 | n/a |" in text
    assert "| opt | 0 | n/a | 2 | 1/2 (50.0 %) |" in text
    late = summarise([replace(r, tolerance_late_ms=50.0) for r in rows], paper, release_delay_s=0.005)
    assert "| ik | 2 | 1/2 (50.0 %) |" in late and "the release 5 ms late" in late
    offset = summarise([replace(r, tolerance_offset_mm=30.0) for r in rows], paper, grasp_offset_m=0.005)
    assert "the grasp 5 mm off centre" in offset
    assert "against the cell" not in summarise(rows, paper)
