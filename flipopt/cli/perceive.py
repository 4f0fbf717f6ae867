"""``flipopt perceive``: place an object, render the overhead camera, estimate its pose (one JSON line)."""

from __future__ import annotations

import argparse
import json
import math

from flipopt.box import BoxPose
from flipopt.cli.common import check_noise_and_seed, object_of, robot_of
from flipopt.errors import InvalidValueError
from flipopt.perception.pipeline import perceive
from flipopt.planning import shared_robot


def run(args: argparse.Namespace) -> int:
    check_noise_and_seed(args.noise, args.seed)
    robot = robot_of(args.robot)
    box = object_of(args)
    assert box is not None  # perceive has a default object
    if args.standing and not box.is_cylinder:
        raise InvalidValueError(f"--standing stands a cylinder on an end; the object is a box ({box.describe()}): "
                                "give --object NAME of a can or --cylinder D,L")
    result = perceive(box, BoxPose(args.x, args.y, args.yaw), estimator=args.estimator, noise=args.noise,
                      seed=args.seed, standing=args.standing, robot=shared_robot(robot))
    e = result.estimate
    print(json.dumps({
        "robot": shared_robot(robot).name,
        "estimate": {"x": e.x, "y": e.y, "yaw": None if e.standing else e.yaw, "top_height": e.top_height,
                     "length": e.length, "width": e.width, "n_points": e.n_points, "estimator": e.estimator,
                     "standing": e.standing},
        "truth": {"x": result.truth.x, "y": result.truth.y, "yaw": result.truth.yaw, "standing": args.standing},
        "error": {key: None if math.isnan(value) else value for key, value in result.error.items()},
    }))
    return 0
