"""The results page is written from the runs' own files, and says how each run was made."""

import json
import shutil
from pathlib import Path

import pytest

from flipopt.bench.report import SUITE, suite_commands, write_page, write_run_info
from flipopt.bench.robustness import plot_sensitivity, run_study, summarise_study, write_study
from flipopt.cli import main
from flipopt.errors import ResultsFileError
from flipopt.scenario import load_problem_set, problem_set_names

from tests.bench.conftest import RecordingExecutor

PROJECT = Path(__file__).resolve().parents[2]


def test_suite_runs_name_built_in_sets_and_real_planners():
    from flipopt.planners.registry import available_planners

    for run in SUITE:
        if run.envelope:
            continue
        assert run.problems in problem_set_names()
        assert set(run.planners) <= set(available_planners())
    commands = dict((run.name, argv) for run, argv in suite_commands(Path("R"), 2, False))
    assert commands["random200-sim"][:2] == ["bench", "--problems"] and "--sim" in commands["random200-sim"]
    assert commands["robustness"][0] == "robustness" and "--poses" in commands["robustness"]
    planning = commands["random200-planning"]
    assert "--sim" not in planning and planning[planning.index("--workers") + 1] == "1"  # timings unshared
    assert commands["random200-sim"][commands["random200-sim"].index("--workers") + 1] == "2"
    half = commands["random200-sim-half"]
    assert half[half.index("--flip") + 1] == "half" and "--sim" in half
    assert commands["envelope"][:3] == ["feasibility", "--margins", "1.0"]


def test_report_can_make_only_some_runs_and_refuses_unknown_names(tmp_path, capsys):
    only = suite_commands(Path("R"), 2, False, ("envelope", "random100-drake"))
    assert [run.name for run, _ in only] == ["envelope", "random100-drake"]
    assert main(["report", "--run", "--only", "no-such-run", "--results", str(tmp_path)]) == 2
    assert "suite run 'no-such-run' does not exist; available: envelope" in capsys.readouterr().err


def test_page_shows_the_envelope(tmp_path):
    """From the suite's own `flipopt feasibility` run (docs/results/envelope; the command itself is tested in
    tests/test_demo_cli.py, and solving it again here took 80 s)."""
    results = tmp_path / "results"
    shutil.copytree(PROJECT / "docs" / "results" / "envelope", results / "envelope")
    envelope = json.loads((results / "envelope" / "envelope.json").read_text())
    text = write_page(results, tmp_path / "results.md").read_text()
    assert "## The flip envelope of the iiwa 14" in text
    for margin in envelope["margins"]:
        assert f"| {margin['margin']:.2f} | {margin['largest_rotation_rad']:.3f} |" in text
    flips = envelope["flips"]
    assert f"| half | {flips['half']['rotation_rad']:.3f} |" in text
    assert f"| three-quarter | {flips['three-quarter']['rotation_rad']:.3f} |" in text


def test_page_from_runs(tmp_path):
    results = tmp_path / "results"
    assert main(["bench", "--problems", "paper_table1", "--planners", "ruckig,ik", "--workers", "1",
                 "--out", str(results / "paper-table1-sim")]) == 0
    problems = load_problem_set("paper_table1")
    rows = run_study(problems, ["ik"], n_poses=2, executor=RecordingExecutor())
    folder = results / "robustness"
    write_study(rows, folder / "robustness.csv")
    (folder / "robustness.md").write_text(summarise_study(rows, problems, 2))
    plot_sensitivity(rows, folder / "sensitivity.png")
    write_run_info(folder, command="flipopt robustness ...", executor="recorder", wall_s=1.0, machine="test")

    page = write_page(results, tmp_path / "results.md")
    text = page.read_text()
    assert "`flipopt bench --problems paper_table1 --planners ruckig,ik --workers 1 --out" in text
    assert "### Table I, pose by pose" in text
    assert "| paper02 | 0.62717 | -0.194997 | 0.3027 | fail | planned | planned |" in text
    assert "The paper: 6/10 (60 %)." in text
    assert "![outcomes over x-y](results/paper-table1-sim/outcomes_xy.png)" in text
    assert (results / "paper-table1-sim" / "outcomes_xy.png").exists()
    assert "### late release [ms]" in text and "![sensitivity](results/robustness/sensitivity.png)" in text


def test_page_without_runs_says_how_to_make_them(tmp_path):
    with pytest.raises(ResultsFileError, match="flipopt report --run"):
        write_page(tmp_path, tmp_path / "results.md")


def test_the_page_names_the_object_a_run_flew(tmp_path):
    # a suite run that flies a catalogue object (--object) is summarised for that object, not the set's box
    import shutil

    source = Path(__file__).resolve().parents[2] / "docs" / "results" / "random100-sim-sugar-box"
    folder = tmp_path / "results" / "random100-sim-sugar-box"
    folder.mkdir(parents=True)
    for name in ("results.csv", "run.json"):
        shutil.copy(source / name, folder / name)
    text = write_page(tmp_path / "results", tmp_path / "results.md").read_text()
    assert "Box: 175 x 38 x 89 mm, 514 g, friction 0.8." in text and "Box: 200 x 50 x 80 mm" not in text
    # and the per-object table has its row, counted from its results.csv
    assert "| `ycb-sugar-box` (box 175 x 38 x 89 mm, 514 g) | quarter | [random100-sim-sugar-box]" in text
    assert "| 27.0 deg | 100/100 | **100/100** | 96.3-100.0 % |" in text


def test_the_heavy_end_runs_plan_for_the_offset_or_only_the_cell_has_it(tmp_path):
    import shutil

    commands = dict((run.name, argv) for run, argv in suite_commands(Path("R"), 2, False))
    told, unaware = commands["random100-sim-com-offset"], commands["random100-sim-cell-com-offset"]
    assert "--com-offset=0.025,0,0" in told and "--no-perception" in told and "--cell-com-offset=0.025,0,0" not in told
    assert "--cell-com-offset=0.025,0,0" in unaware and not any(a.startswith("--com-offset") for a in unaware)
    results = Path(__file__).resolve().parents[2] / "docs" / "results"
    for name in ("random100-sim-com-offset", "random100-sim-cell-com-offset"):
        folder = tmp_path / "results" / name
        folder.mkdir(parents=True)
        for file in ("results.csv", "run.json"):
            shutil.copy(results / name / file, folder / file)
    text = write_page(tmp_path / "results", tmp_path / "results.md").read_text()
    assert text.count("Box: 200 x 50 x 80 mm, 200 g, centre of mass at (25, 0, 0) mm, friction 0.8.") == 1
    assert "The cell's box has its centre of mass at (25, 0, 0) mm from its centre" in text


def test_the_page_says_how_long_the_grip_relaxed_and_flags_older_runs(tmp_path):
    import json
    import shutil

    source = Path(__file__).resolve().parents[2] / "docs" / "results" / "random100-sim-sugar-box"
    folder = tmp_path / "results" / "random100-sim-sugar-box"
    folder.mkdir(parents=True)
    shutil.copy(source / "results.csv", folder / "results.csv")
    info = json.loads((source / "run.json").read_text())
    for ramp, flagged in ((None, True), (0.005, True), (0.08, False)):
        info.pop("release_ramp_s", None)
        if ramp is not None:
            info["release_ramp_s"] = ramp
        (folder / "run.json").write_text(json.dumps(info))
        text = write_page(tmp_path / "results", tmp_path / "results.md").read_text()
        shown = 5 if ramp is None else round(ramp * 1e3)
        assert f"The grip relaxed over the last {shown} ms before the release" in text
        assert ("not today's 80 ms" in text) == flagged
