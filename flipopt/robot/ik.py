"""Inverse kinematics of a frame pose with placo (a QP-based task-space IK on Pinocchio).

Targets are ``T_world_frame`` (4x4, world frame, metres). The fingers are held at a fixed gap; the
arm's position limits are hard constraints, shrunk by ``limit_margin`` [rad] so that a solution leaves
room to move. Failure raises :class:`flipopt.errors.UnreachableError` with the residual.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike

from flipopt.errors import InvalidValueError, UnreachableError

if TYPE_CHECKING:
    from flipopt.robot.model import RobotModel

POSITION_TOL_M = 1e-5
ORIENTATION_TOL_RAD = 1e-4


@dataclass(frozen=True, eq=False)
class IKResult:
    """An IK solution: ``q`` (7,) [rad], residuals [m, rad] and iterations used."""

    q: np.ndarray
    position_error_m: float
    orientation_error_rad: float
    iterations: int


def pose_error(T_a: np.ndarray, T_b: np.ndarray) -> tuple[float, float]:
    """(position distance [m], rotation angle [rad]) between two 4x4 poses."""
    dp = float(np.linalg.norm(T_a[:3, 3] - T_b[:3, 3]))
    c = (np.trace(T_a[:3, :3].T @ T_b[:3, :3]) - 1.0) / 2.0
    return dp, float(math.acos(max(-1.0, min(1.0, c))))


class PoseIK:
    """IK of one frame of a :class:`flipopt.robot.model.RobotModel` by placo.

    Args:
        robot: the robot model (its URDF, base pose and limits are used).
        frame: the frame to place (default: the tcp).
        limit_margin: position limits are shrunk by this much [rad] on both sides.
        finger_gap: gap between the pads held during IK [m] (does not move the tcp).
    """

    def __init__(self, robot: RobotModel, frame: str | None = None, *, limit_margin: float = 0.02,
                 finger_gap: float = 0.0):
        import placo

        self.robot = robot
        self.frame = frame or robot.description.tcp_frame
        robot.frame_id(self.frame)  # raises UnknownNameError listing the frames
        self._wrapper = placo.RobotWrapper(str(robot.description.urdf_path),
                                           placo.Flags.ignore_collisions)
        lim = robot.limits
        for name, lo, hi in zip(lim.names, lim.lower, lim.upper, strict=True):
            self._wrapper.set_joint_limits(name, lo + limit_margin, hi - limit_margin)
        self._solver = placo.KinematicsSolver(self._wrapper)
        self._solver.mask_fbase(True)
        self._solver.enable_joint_limits(True)
        self._solver.enable_velocity_limits(False)
        self._task = self._solver.add_frame_task(self.frame, np.eye(4))
        self._task.configure(self.frame, "soft", 1.0, 1.0)
        fingers = self._solver.add_joints_task()
        fingers.set_joints({n: 0.5 * finger_gap for n in robot.description.finger_joints})
        fingers.configure("fingers", "hard", 1.0)
        self._T_base_world = np.linalg.inv(robot.T_world_base)
        self.limit_margin = limit_margin

    def solve(
        self,
        T_world_target: np.ndarray,
        seed: ArrayLike,
        *,
        position_tol: float = POSITION_TOL_M,
        orientation_tol: float = ORIENTATION_TOL_RAD,
        max_iterations: int = 200,
    ) -> IKResult:
        """The configuration that puts the frame at ``T_world_target``, starting from ``seed`` (7,) [rad];
        the solution is the one the damped iterations reach from the seed (seed picks the branch)."""
        seed = self.robot.check_configuration(seed)
        T = np.asarray(T_world_target, dtype=float)
        if T.shape != (4, 4) or not np.all(np.isfinite(T)):
            raise InvalidValueError("T_world_target must be a finite 4x4 transform")
        names = self.robot.description.arm_joints
        lo, hi = self.robot.limits.lower + self.limit_margin, self.robot.limits.upper - self.limit_margin
        seed = np.clip(seed, lo, hi)
        for name, value in zip(names, seed, strict=True):
            self._wrapper.set_joint(name, float(value))
        self._wrapper.update_kinematics()
        self._task.T_world_frame = self._T_base_world @ T
        dp = dr = math.inf
        for iteration in range(1, max_iterations + 1):
            self._solver.solve(True)
            self._wrapper.update_kinematics()
            dp, dr = pose_error(self._T_base_world @ T, self._wrapper.get_T_world_frame(self.frame))
            if dp <= position_tol and dr <= orientation_tol:
                q = np.array([self._wrapper.get_joint(n) for n in names])
                return IKResult(q, dp, dr, iteration)
        reach = float(np.linalg.norm(T[:2, 3] - self.robot.T_world_base[:2, 3]))
        raise UnreachableError(
            f"IK cannot place {self.frame!r} at {np.round(T[:3, 3], 4).tolist()} m ({reach:.3f} m from the base axis) "
            f"within the joint limits: residual {dp * 1000:.2f} mm, {math.degrees(dr):.2f} deg after {max_iterations} "
            "iterations",
            status="ik_not_converged",
            binding="reach or joint position limits",
            value=reach,
        )
