"""``flipopt robot``: the robot description's joints, limits and frames."""

from __future__ import annotations

import argparse
import math

from flipopt.cli.common import robot_of
from flipopt.cli.output import Report
from flipopt.robot.model import RobotDescription, RobotModel


def run(args: argparse.Namespace) -> int:
    robot = RobotModel(RobotDescription.load(robot_of(args.robot)))
    lim = robot.limits
    print(f"robot: {robot.name}, {robot.dof} arm joints")
    print(f"URDF: {robot.description.urdf_path}")
    print("joint limits: position [deg], velocity [deg/s], acceleration [rad/s^2], jerk [rad/s^3]")
    for i, name in enumerate(lim.names):
        print(f"{name}: {math.degrees(lim.lower[i]):.1f}..{math.degrees(lim.upper[i]):.1f} deg, "
              f"{math.degrees(lim.velocity[i]):.1f} deg/s, {lim.acceleration[i]:.2f} rad/s^2, "
              f"{lim.jerk[i]:.1f} rad/s^3")
    print(f"gripper stroke: {robot.finger_stroke * 1000:.0f} mm")
    report = Report()
    report.line("frames", ", ".join(n for n in robot.frame_names if n != "universe"))
    report.emit()
    return 0
