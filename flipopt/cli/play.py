"""``flipopt play``: play a flip.csv (+ flip.json beside it) in the simulated cell and judge it."""

from __future__ import annotations

import argparse
import math

from flipopt.cli.output import Report
from flipopt.io.flipfile import flip_paths, read_flip
from flipopt.robot.model import RobotModel
from flipopt.sim.executor import execute
from flipopt.sim.judge import judge
from flipopt.sim.scene import Scene
from flipopt.trajectory import check_within_limits


def run(args: argparse.Namespace) -> int:
    trajectory, record = read_flip(args.flip)
    robot = RobotModel()
    check_within_limits(trajectory, robot.limits, robot.finger_stroke, source=str(flip_paths(args.flip)[0]))
    with Scene(record.box, table_height=record.table_height) as scene:
        execution = execute(scene, trajectory, record.box_pose)
    verdict = judge(record.box, execution, record.predicted_landing.window_deg[1])
    spin = math.nan if execution.release_state is None else float(
        sum(w * w for w in execution.release_state.omega_world) ** 0.5)
    report = Report()
    report.line("UPRIGHT" if verdict.upright else "FAILED", verdict.reason)
    report.line("first contact", f"{verdict.first_contact_tilt_deg:.1f} deg (planned "
                f"{record.predicted_landing.tilt_deg:.1f} deg)")
    report.line("spin at separation", f"{spin:.3f} rad/s")
    report.line("tracking error", f"{execution.max_tracking_error_rad:.2e} rad")
    report.emit()
    return 0 if verdict.upright else 1
