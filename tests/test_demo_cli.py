"""The main job and the command line."""

import contextlib
import io
import json
import math
import re
import subprocess
import sys

import numpy as np
import pytest

from flipopt.cli import main
from flipopt.cli.output import MAX_LINE
from flipopt.io.flipfile import read_flip
from stubs import replace


@pytest.fixture(scope="module")
def demo(tmp_path_factory):
    """One run of ``flipopt demo`` (the README's command) for the tests below: (the DemoReport that
    run_demo returned to the CLI, the printed text, the output directory)."""
    import flipopt.demo

    out, seen, real = tmp_path_factory.mktemp("demo"), {}, flipopt.demo.run_demo

    def recorded(*args, **kwargs):
        seen["report"] = real(*args, **kwargs)
        return seen["report"]

    stdout = io.StringIO()
    with pytest.MonkeyPatch.context() as patch, contextlib.redirect_stdout(stdout):
        replace(patch, "flipopt.demo.run_demo", recorded)
        assert main(["demo", "--out", str(out)]) == 0
    return seen["report"], stdout.getvalue(), out


def test_demo_plans_checks_and_exports_the_default_scenario(demo, robot):
    report, _, out = demo
    plan = report.plan
    assert plan.landing.inside
    violations = plan.trajectory.limits_report(robot.limits).violations()
    assert [v for v in violations if v.quantity != "jerk"] == []  # jerk is bounded by ruckig only
    traj, record = read_flip(out / "flip.csv")
    assert np.array_equal(traj.q, plan.trajectory.q) and record.planner == "ik"  # auto's first choice
    # The paper's closed form (released at rest, no upward launch) asks for more spin than the plan,
    # which buys flight time with an upward launch.
    assert report.paper_spin > plan.spin
    assert report.sensitivity.per_spin < 0  # more spin, less tilt: towards upright
    # the simulated flip: verdict and timings recorded, pictures written
    assert record.sim is not None and "upright" in record.sim and record.timings["total_s"] > 0
    names = {p.name for p in report.files}
    assert {"flip.csv", "flip.json", "flip.gif", "joint_velocities.png"} <= names
    from PIL import Image

    with Image.open(out / "flip.gif") as gif:
        assert gif.n_frames > 20


TIMED = ("planned in", "run time")
"""The labels of lines that are wall-clock times (they vary from run to run)."""

STORE_STATE = ("solved once and kept", "kept in")
"""The labels of lines printed only when the one-off work was solved rather than read from the store."""


def comparable(text: str) -> list[str]:
    """``text``'s lines with their times as N, without the lines that depend on the store's state."""
    lines = []
    for line in text.splitlines():
        label = line.split(":", 1)[0]
        if label not in STORE_STATE:
            lines.append(re.sub(r"\d+(\.\d+)?", "N", line) if label in TIMED else line)
    return lines


def test_demo_command_prints_what_the_readme_shows_and_writes(demo):
    from tests.test_docs import readme_output

    _, out, folder = demo
    assert "plan: ik, duration" in out and "flip.json" in out  # auto's first choice
    assert comparable(out.replace(str(folder), "out")) == comparable(readme_output("flipopt demo --out out"))
    doc = json.loads((folder / "flip.json").read_text())
    lo, hi = doc["predicted_landing"]["window_deg"]
    assert lo < doc["predicted_landing"]["tilt_deg"] < hi


def test_demo_prints_short_label_value_lines(demo):
    _, out, _ = demo
    lines = out.splitlines()
    assert [line for line in lines if len(line) > MAX_LINE] == []
    assert all(re.match(r"[a-z][\w' ,.]*: \S", line) for line in lines), lines
    assert any(line.startswith("survives release: ") and "ms late" in line for line in lines)


def test_demo_json_holds_the_facts_the_text_shows(demo, monkeypatch, tmp_path, capsys):
    """The same run (run_demo's report handed back) printed with --json: one document, the same facts."""
    report, text, _ = demo
    replace(monkeypatch, "flipopt.demo.run_demo", lambda *args, **kwargs: report)
    assert main(["demo", "--json", "--out", str(tmp_path)]) == 0
    doc = json.loads(capsys.readouterr().out)
    plan, verdict = doc["plan"], doc["verdict"]
    assert f"plan: ik, duration {plan['duration_s']:.3f} s, release at {plan['release_time_s']:.3f} s" in text
    assert f"verdict: {'UPRIGHT' if verdict['upright'] else 'FAILED'}, {verdict['reason']}" in text
    assert verdict["upright"] is True and doc["files"] == [str(p) for p in report.files]


def test_flip_command_writes_the_exchange_files(tmp_path, capsys):
    argv = ["flip", "--x", "0.6", "--y", "-0.1", "--yaw", "0.4", "--planner", "ruckig", "--out", str(tmp_path)]
    assert main(argv) == 0
    out = capsys.readouterr().out
    assert "plan: ruckig, duration" in out and "ms late" in out  # the plan lines, then its predicted tolerances
    assert [line for line in out.splitlines() if len(line) > MAX_LINE] == []
    traj, record = read_flip(tmp_path)
    assert record.box_pose.yaw == 0.4 and math.isclose(traj.release_time, record_release(tmp_path))
    tolerance = record.predicted_landing.tolerance
    assert tolerance is not None and tolerance.late_ms > 0 and tolerance.spin_pct > 0
    assert main([*argv, "--verbose"]) == 0
    verbose = capsys.readouterr().out
    assert "solver status: " in verbose and "solver status" not in out
    assert [line for line in verbose.splitlines() if len(line) > MAX_LINE] == []
    assert main([*argv, "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    plan = doc["plan"]
    assert f"plan: ruckig, duration {plan['duration_s']:.3f} s, release at {plan['release_time_s']:.3f} s" in out
    assert plan["release_time_s"] == traj.release_time
    assert doc["files"] == [str(tmp_path / "flip.csv"), str(tmp_path / "flip.json")]
    late = doc["tolerance"]["late_ms"]
    assert f"{'>= ' if 'late_ms' in doc['tolerance']['at_search_limit'] else ''}{late:.1f} ms late" in out


def record_release(path):
    return json.loads((path / "flip.json").read_text())["release_time_s"]


def test_flip_command_refuses_what_cannot_be_done(tmp_path, capsys):
    assert main(["flip", "--x", "1.3", "--y", "0", "--out", str(tmp_path)]) == 2
    assert "x=1.3 m" in capsys.readouterr().err
    assert main(["flip", "--x", "0.55", "--y", "0", "--flip", "three-quarter", "--out", str(tmp_path)]) == 2
    assert "largest rotation" in capsys.readouterr().err
    assert not (tmp_path / "flip.csv").exists()


def test_errors_exit_non_zero_with_a_message(tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text("[box]\nsize = [0.2, 0.05]\nmass = 0.2\nfriction = 0.8\n[[pose]]\nx = 0.5\ny = 0\n")
    assert main(["demo", "--scenario", str(bad), "--out", str(tmp_path)]) == 2
    assert "Box.size must be three positive finite lengths" in capsys.readouterr().err


def test_console_script_runs():
    out = subprocess.run([sys.executable, "-m", "flipopt.cli", "robot"], capture_output=True, text=True, check=True)
    assert "iiwa_joint_7" in out.stdout and "175.0" in out.stdout and "135.0" in out.stdout


@pytest.mark.slow
def test_feasibility_json_reports_the_envelope_and_the_named_flips(tmp_path, capsys):
    assert main(["feasibility", "--json", "--margins", "1.0", "0.9", "--out", str(tmp_path)]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["object"] == "box 200 x 50 x 80 mm, 200 g"
    full, planning = data["margins"]
    assert full["margin"] == 1.0 and full["largest_rotation_rad"] >= 3.77
    assert planning["largest_rotation_rad"] <= full["largest_rotation_rad"]
    assert all(isinstance(b, str) and ("velocity" in b or "position" in b) for b in full["binding"])
    for key in ("spin_rad_s", "flight_s", "impact_speed_m_s"):
        assert full[key] > 0
    flips = data["flips"]
    assert flips["quarter"]["feasible"] and flips["half"]["feasible"] and not flips["three-quarter"]["feasible"]
    assert flips["half"]["rotation_rad"] == json.loads((tmp_path / "envelope.json").read_text())["flips"]["half"][
        "rotation_rad"]
    reach = data["reach"]  # a flip to a place: measured 0.31-0.835 m from the base axis
    assert 0.25 < reach["rest_radius_m"][0] < 0.4 and 0.75 < reach["rest_radius_m"][1] < 0.9
    lo, hi = reach["rest_azimuth_deg"]
    assert lo < 0 < hi and hi - lo < 360
    assert 0.02 < reach["rest_from_release_m"][0] <= reach["rest_from_release_m"][1] < 0.06


def test_feasibility_of_an_object_the_gripper_cannot_take_is_refused_naming_it(capsys):
    assert main(["feasibility", "--object", "ycb-master-chef-can"]) == 2
    assert "cylinder 102 mm across, 139 mm long, 414 g is too wide for the gripper" in capsys.readouterr().err


def test_feasibility_refuses_a_margin_outside_0_1(capsys):
    assert main(["feasibility", "--margins", "-1"]) == 2
    assert "--margins" in capsys.readouterr().err


def test_flip_command_plans_and_exports_the_half_flip(tmp_path, capsys):
    assert main(["flip", "--x", "0.55", "--y", "0.1", "--yaw", "0.3", "--flip", "half", "--planner", "ik",
                 "--out", str(tmp_path)]) == 0
    assert "plan: ik, duration" in capsys.readouterr().out
    record = json.loads((tmp_path / "flip.json").read_text())
    assert record["diagnostics"]["flip"]["turn"] == "half"
