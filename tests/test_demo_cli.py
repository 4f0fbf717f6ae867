"""The main job and the command line: the default scenario's flip, checked by the full flight model."""

import json
import math
import subprocess
import sys

import numpy as np

from flipopt.cli import main
from flipopt.demo import run_demo
from flipopt.physics import evaluate_landing, simulate_flight
from flipopt.scenario import load_scenario


def test_demo_release_lands_in_the_window():
    report = run_demo(load_scenario())
    assert report.lands_upright
    r = report.release
    lo, hi = r.window
    assert lo < report.simulated_landing.tilt < hi
    # The aimed tilt: 0.75 of the window's top, confirmed by an independent flight.
    assert math.isclose(report.simulated_landing.tilt, 0.75 * hi, rel_tol=1e-3)
    again = evaluate_landing(report.scenario.box, simulate_flight(report.scenario.box, r.release_state).contact_state)
    assert math.isclose(again.tilt, report.simulated_landing.tilt, abs_tol=1e-9)
    # Released at rest from the nominal height, the paper's closed form (box upright assumption) agrees
    # within a few percent for the quarter turn.
    assert abs(report.paper_spin - r.spin) / r.spin < 0.05


def test_demo_command_writes_its_report(tmp_path, capsys):
    assert main(["demo", "--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "lands upright" in out and "release.json" in out
    doc = json.loads((tmp_path / "release.json").read_text())
    assert doc["simulated_landing"]["inside_window"] is True
    assert np.isfinite(doc["release"]["spin"]) and doc["release"]["spin"] > 0
    lo, hi = doc["predicted_landing"]["window_deg"]
    assert lo < doc["predicted_landing"]["tilt_deg"] < hi


def test_errors_exit_non_zero_with_a_message(tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text("[box]\nsize = [0.2, 0.05]\nmass = 0.2\nfriction = 0.8\n[[pose]]\nx = 0.5\ny = 0\n")
    assert main(["demo", "--scenario", str(bad), "--out", str(tmp_path)]) == 2
    assert "Box.size must be three positive finite lengths" in capsys.readouterr().err


def test_console_script_runs():
    out = subprocess.run([sys.executable, "-m", "flipopt.cli", "robot"], capture_output=True, text=True, check=True)
    assert "iiwa_joint_7" in out.stdout and "175.0" in out.stdout and "135.0" in out.stdout
