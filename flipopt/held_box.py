"""The box the hand holds along a trajectory: its pose and velocity at any instant, by forward kinematics
of the trajectory's sample and the grasp (the box's state at release, and at an early or late release)."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from flipopt.physics import BoxState

if TYPE_CHECKING:
    from flipopt.grasp import Grasp
    from flipopt.robot.model import RobotModel
    from flipopt.trajectory import Trajectory


def release_box_state(robot: RobotModel, trajectory: Trajectory, grasp: Grasp) -> BoxState:
    """The box's state at the trajectory's release instant, carried by the grasp
    (:class:`flipopt.physics.BoxState`, world frame)."""
    return box_state_at(robot, trajectory, grasp.T_link7_box, trajectory.require_release())


def box_state_at(robot: RobotModel, trajectory: Trajectory, T_link7_box: np.ndarray, t: float) -> BoxState:
    """The state of a box held at ``T_link7_box`` (4x4, link-7 frame) at time ``t`` [s] of the
    trajectory: its pose and the hand's twist carried to its centre (world frame)."""
    sample = trajectory.at_time(t)
    link7 = robot.description.link7_frame
    T_world_link7 = robot.frame_pose(sample.q, link7)
    T_world_box = T_world_link7 @ T_link7_box
    v_link7, w = robot.frame_velocity(sample.q, sample.qd, link7)
    r = T_world_box[:3, 3] - T_world_link7[:3, 3]
    return BoxState(T_world_box[:3, 3], T_world_box[:3, :3], v_link7 + np.cross(w, r), w)
