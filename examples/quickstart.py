"""Quickstart: the robot's tcp pose and velocity, and the release that lands the default box.

Run: python examples/quickstart.py
"""

import numpy as np

import flipopt
from flipopt.physics import FlipSpec, nominal_release_orientation, solve_release

robot = flipopt.RobotModel()
q, qd = np.zeros(7), np.full(7, 0.1)
T_world_tcp = robot.frame_pose(q, "tcp")  # 4x4 [m], world frame
v, w = robot.frame_velocity(q, qd, "tcp")  # [m/s], [rad/s], world frame
print(f"tcp at {T_world_tcp[:3, 3].round(3).tolist()} m, moving {v.round(3).tolist()} m/s")

box = flipopt.Box()  # 0.20 x 0.05 x 0.08 m, 0.2 kg
spec = FlipSpec("quarter")
release = solve_release(box, spec, 0.5, nominal_release_orientation(box, spec))  # centre 0.5 m high
print(release.summary())
