"""Each shipped robot's perception posture keeps the arm out of the overhead camera's view of its own
workspace: a box anywhere in the radii its random set draws from is seen where it lies.

The Panda waited upright until this test existed: the Franka Hand, 1.2 m up under the camera above the
base, hid boxes within about 0.42 m of the base (estimates 27-34 mm off, or the box cut in two)."""

import math

import numpy as np
import pytest

from flipopt.box import Box, BoxPose
from flipopt.perception import perceive_box
from flipopt.problemsets import AZIMUTH_RAD, RADIUS_M, ROBOT_RADIUS_M
from flipopt.robot.model import DEFAULT_ROBOT, RobotDescription, RobotModel
from flipopt.sim.scene import Scene

WORKSPACES = {DEFAULT_ROBOT: RADIUS_M, **ROBOT_RADIUS_M}
"""The radii [m] of each shipped robot's random set."""


@pytest.mark.parametrize("robot", sorted(WORKSPACES))
def test_the_perception_posture_leaves_the_workspace_in_view(robot):
    inner, outer = WORKSPACES[robot]
    box, rng = Box(), np.random.default_rng(3)
    with Scene(box, robot=RobotModel(RobotDescription.load(robot))) as scene:
        worst = 0.0
        for r in (inner, inner + 0.03, 0.5 * (inner + outer), outer):
            for azimuth in np.linspace(-AZIMUTH_RAD, AZIMUTH_RAD, 7):
                pose = BoxPose(r * math.cos(azimuth), r * math.sin(azimuth), float(rng.uniform(-math.pi, math.pi)))
                scene.reset_arm(scene.robot.description.perception_q)
                scene.place_box(pose)
                estimate = perceive_box(scene.render(), shape=box.shape)
                worst = max(worst, math.hypot(estimate.x - pose.x, estimate.y - pose.y))
    assert worst < 0.002, f"{robot}: a box in its workspace was seen {worst * 1e3:.1f} mm from where it lies"
