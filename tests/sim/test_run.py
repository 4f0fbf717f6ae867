"""The full loop: perceive, plan, simulate, judge, export; and its commands."""

import json

import numpy as np
import pytest

from flipopt.cli import main
from flipopt.io.flipfile import read_flip
from flipopt.run import run_flip


def test_run_flip_perceives_plans_simulates_and_writes_sim_and_timings(tmp_path):
    run = run_flip((0.55, 0.1, 0.3), planner="ik", noise_sigma=0.001, seed=3, out_dir=tmp_path)
    assert run.success, run.verdict.reason
    assert abs(run.estimate.x - 0.55) < 3e-3 and abs(run.estimate.y - 0.1) < 3e-3
    traj, record = read_flip(tmp_path)
    assert np.array_equal(traj.t, run.plan.trajectory.t)
    assert record.sim["upright"] is True and record.sim["perception"]["truth"]["x"] == 0.55
    assert abs(record.sim["spin_error"]) < 0.05
    assert set(record.timings) == {"perception_s", "planning_s", "simulation_s", "total_s"}
    assert record.timings["total_s"] >= record.timings["simulation_s"] > 0


def test_flip_command_with_sim(tmp_path, capsys):
    assert main(["flip", "--x", "0.6", "--y", "-0.15", "--yaw", "1.0", "--planner", "ruckig", "--sim",
                 "--out", str(tmp_path)]) == 0
    assert "UPRIGHT" in capsys.readouterr().out
    doc = json.loads((tmp_path / "flip.json").read_text())
    assert doc["sim"]["upright"] is True and doc["timings"]["total_s"] > 0
    assert doc["sim"]["cell"] == {"release_delay_s": 0.0, "grasp_offset_m": 0.0, "tracking": "ideal",
                                  "release_ramp_s": 0.08, "com_offset_m": [0.0, 0.0, 0.0]}


@pytest.mark.parametrize("estimator", ["min-area-rect", "corners"])
def test_perceive_command_prints_one_json_line(capsys, estimator):
    assert main(["perceive", "--x", "0.6", "--y", "0.2", "--yaw", "0.4", "--estimator", estimator,
                 "--noise", "0.001", "--seed", "1"]) == 0
    lines = capsys.readouterr().out.strip().splitlines()
    assert len(lines) == 1
    doc = json.loads(lines[0])
    assert set(doc) == {"estimate", "truth", "error", "robot"} and doc["estimate"]["estimator"] == estimator
    assert doc["error"]["position_m"] < 0.01


def test_perceive_command_sees_a_standing_can_without_a_yaw(capsys):
    assert main(["perceive", "--object", "ycb-tomato-soup-can", "--standing", "--x", "0.55", "--y", "-0.2",
                 "--noise", "0.001"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["estimate"]["standing"] is True and doc["truth"]["standing"] is True
    assert doc["estimate"]["yaw"] is None and doc["error"]["yaw_deg"] is None
    assert doc["estimate"]["estimator"] == "standing-cylinder" and doc["error"]["position_m"] < 3e-3


def test_play_command_replays_an_exported_flip(tmp_path, capsys):
    assert main(["flip", "--x", "0.55", "--y", "0.1", "--yaw", "0.3", "--planner", "ik", "--out", str(tmp_path)]) == 0
    capsys.readouterr()
    assert main(["play", str(tmp_path / "flip.csv")]) == 0
    out = capsys.readouterr().out
    assert out.startswith("UPRIGHT") and "tracking error" in out
