"""How far from the base axis the planners' key poses reach top-down picks of the default box, by radius.

    python tools/reach_sweep.py [--robot panda] [--samples 24]

For each radius (1 cm steps) it draws ``--samples`` poses at random azimuths (within +-2.36 rad) and yaws,
plans the grasp (:func:`flipopt.grasp.plan_grasp`) and the key poses the planners start from
(:func:`flipopt.planners.keyposes.key_configurations`, seeded from the robot's home), and prints how many
fail. The random sets' radii (``flipopt.problemsets``) lie 0.04 m inside the range where none fails.
"""

from __future__ import annotations

import argparse
import math

import numpy as np

from flipopt.box import Box, BoxPose
from flipopt.errors import FlipoptError
from flipopt.grasp import plan_grasp
from flipopt.planners.keyposes import key_configurations
from flipopt.robot.ik import PoseIK
from flipopt.robot.model import RobotDescription, RobotModel


def failures(robot: RobotModel, radius: float, samples: int, rng: np.random.Generator) -> int:
    """How many of ``samples`` random poses at ``radius`` [m] have no grasp or no key poses."""
    ik, bad = PoseIK(robot), 0
    for _ in range(samples):
        azimuth, yaw = rng.uniform(-2.36, 2.36), rng.uniform(-math.pi, math.pi)
        try:
            grasp = plan_grasp(Box(), BoxPose(radius * math.cos(azimuth), radius * math.sin(azimuth), yaw), robot)
            key_configurations(robot, ik, grasp, np.array(robot.description.home_q))
        except FlipoptError:
            bad += 1
    return bad


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--robot", default="iiwa14_wsg50")
    parser.add_argument("--samples", type=int, default=24)
    parser.add_argument("--from", dest="start", type=float, default=0.20, help="first radius [m]")
    parser.add_argument("--to", dest="stop", type=float, default=0.85, help="last radius [m]")
    args = parser.parse_args()
    robot, rng = RobotModel(RobotDescription.load(args.robot)), np.random.default_rng(1)
    for radius in np.arange(args.start, args.stop + 1e-9, 0.01):
        print(f"radius {radius:.2f} m: {failures(robot, float(radius), args.samples, rng)}/{args.samples} fail")


if __name__ == "__main__":
    main()
