"""CasADi expressions of the arm's forward kinematics, built from the Pinocchio model.

PyPI's Pinocchio wheels have no ``pinocchio.casadi``, so flipopt composes the kinematics itself from
the model's joint placements (``model.jointPlacements``), joint axes and frame placements: the same
numbers Pinocchio uses, so the expressions agree with Pinocchio to round-off (tests check 1e-9) and
CasADi differentiates them exactly for the optimiser.

Conventions are :mod:`flipopt.robot.model`'s: positions in the world frame [m], rotations
``R_world_frame``, Jacobians (6, 7) with rows vx, vy, vz, wx, wy, wz of the frame's origin in
world-aligned axes. Works with ``casadi.SX`` and ``casadi.MX`` alike.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, TypeAlias, TypeVar, overload

import casadi as ca
import numpy as np

from flipopt.errors import RobotDescriptionError
from flipopt.robot.model import RobotModel

if TYPE_CHECKING:
    from collections.abc import Sequence

    import pinocchio as pin

Symbolic = TypeVar("Symbolic", ca.DM, ca.SX, ca.MX)
"""A CasADi matrix type: the kinematics of a ``q`` of one type are expressions of that type, and a
:data:`Numeric` ``q`` gives ``casadi.DM`` (CasADi's own functions are typed the same way). The methods'
overloads say so; their one implementation takes ``Any``, since a union (DM | SX | MX) cannot say that
the expressions of one call share q's type (SX and MX never mix)."""

Matrix: TypeAlias = "ca.DM | ca.SX | ca.MX"
"""Any CasADi matrix."""

Numeric: TypeAlias = "np.ndarray | Sequence[float]"
"""A numeric ``q`` or ``qd`` (n,) [rad, rad/s], taken as a ``casadi.DM``."""

_REVOLUTE_AXES = {"JointModelRX": (1.0, 0.0, 0.0), "JointModelRY": (0.0, 1.0, 0.0), "JointModelRZ": (0.0, 0.0, 1.0)}
_PRISMATIC_AXES = {"JointModelPX": (1.0, 0.0, 0.0), "JointModelPY": (0.0, 1.0, 0.0), "JointModelPZ": (0.0, 0.0, 1.0)}


@dataclass(frozen=True)
class _Joint:
    """One joint of the chain: parent index (0 = base), placement in the parent, unit axis, kind."""

    parent: int
    R_parent_joint: np.ndarray
    p_parent_joint: np.ndarray
    axis: np.ndarray
    revolute: bool
    idx_q: int


def _joint_from_pinocchio(model: pin.Model, jid: int) -> _Joint:
    joint = model.joints[jid]
    name = joint.shortname()
    placement = model.jointPlacements[jid]
    if name in _REVOLUTE_AXES or name in _PRISMATIC_AXES:
        axis = np.array(_REVOLUTE_AXES.get(name) or _PRISMATIC_AXES[name])
        revolute = name in _REVOLUTE_AXES
    elif name in ("JointModelRevoluteUnaligned", "JointModelPrismaticUnaligned"):
        axis = np.array(joint.extract().axis, dtype=float).reshape(3)
        revolute = name == "JointModelRevoluteUnaligned"
    else:
        raise RobotDescriptionError(
            f"joint {model.names[jid]!r} is a {name}; flipopt's symbolic kinematics handles revolute and "
            "prismatic joints only"
        )
    return _Joint(int(model.parents[jid]), placement.rotation.copy(), placement.translation.copy(),
                  axis / np.linalg.norm(axis), revolute, int(joint.idx_q))


def _axis_rotation(axis: np.ndarray, angle: Symbolic) -> Symbolic:
    """Rodrigues' rotation about a constant unit ``axis`` by a symbolic ``angle`` [rad]."""
    K = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    K2 = K @ K
    return ca.DM(np.eye(3)) + ca.sin(angle) * ca.DM(K) + (1 - ca.cos(angle)) * ca.DM(K2)


class SymbolicKinematics:
    """Symbolic forward kinematics of a :class:`RobotModel`'s arm.

    ``frame_pose(q, frame)`` returns (p_world_frame (3x1), R_world_frame (3x3)) as CasADi expressions
    of a symbolic (or numeric) q (7x1) [rad]; ``frame_jacobian`` the (6, 7) Jacobian;
    ``frame_velocity(q, qd, frame)`` the origin's linear [m/s] and angular [rad/s] velocity, world frame.
    ``function(frame)`` wraps them into a compiled-once ``casadi.Function`` for numeric use.
    """

    def __init__(self, robot: RobotModel) -> None:
        self.robot = robot
        model = robot.model
        self._joints = [_joint_from_pinocchio(model, jid) for jid in range(1, model.njoints)]
        self.nq = model.nq

    # --- the chain -------------------------------------------------------------------------------
    @overload
    def joint_placements(self, q: Symbolic) -> list[tuple[Symbolic, Symbolic]]: ...
    @overload
    def joint_placements(self, q: Numeric) -> list[tuple[ca.DM, ca.DM]]: ...
    def joint_placements(self, q: Any) -> list[tuple[Any, Any]]:
        """(p, R) of every joint frame in the world, index 1..n (index 0: the base, identity)."""
        q = _column(q, self.nq)
        poses = [(ca.DM.zeros(3, 1), ca.DM(np.eye(3)))]
        for joint in self._joints:
            p_par, R_par = poses[joint.parent]
            p = p_par + R_par @ ca.DM(joint.p_parent_joint)
            R = R_par @ ca.DM(joint.R_parent_joint)
            qi = q[joint.idx_q]
            if joint.revolute:
                R = R @ _axis_rotation(joint.axis, qi)
            else:
                p = p + R @ ca.DM(joint.axis) * qi
            poses.append((p, R))
        return poses

    @overload
    def frame_pose(self, q: Symbolic, frame: str) -> tuple[Symbolic, Symbolic]: ...
    @overload
    def frame_pose(self, q: Numeric, frame: str) -> tuple[ca.DM, ca.DM]: ...
    def frame_pose(self, q: Any, frame: str) -> tuple[Any, Any]:
        """(p_world_frame (3x1) [m], R_world_frame (3x3)) of a named frame at q."""
        fid = self.robot.frame_id(frame)
        f = self.robot.model.frames[fid]
        p_j, R_j = self.joint_placements(q)[f.parentJoint]
        return p_j + R_j @ ca.DM(f.placement.translation), R_j @ ca.DM(f.placement.rotation)

    @overload
    def frame_jacobian(self, q: Symbolic, frame: str) -> Symbolic: ...
    @overload
    def frame_jacobian(self, q: Numeric, frame: str) -> ca.DM: ...
    def frame_jacobian(self, q: Any, frame: str) -> Any:
        """(6, 7) Jacobian of the frame origin's velocity (linear; angular), world-aligned axes."""
        fid = self.robot.frame_id(frame)
        f = self.robot.model.frames[fid]
        poses = self.joint_placements(q)
        p_j, R_j = poses[f.parentJoint]
        p_frame = p_j + R_j @ ca.DM(f.placement.translation)
        ancestors = self._ancestors(f.parentJoint)
        columns = []
        for i, joint in enumerate(self._joints, start=1):
            if i not in ancestors:
                columns.append(ca.DM.zeros(6, 1))
                continue
            p_i, R_i = poses[i]
            axis_world = R_i @ ca.DM(joint.axis)
            if joint.revolute:
                columns.append(ca.vertcat(ca.cross(axis_world, p_frame - p_i), axis_world))
            else:
                columns.append(ca.vertcat(axis_world, ca.DM.zeros(3, 1)))
        order = np.argsort([j.idx_q for j in self._joints])
        return ca.horzcat(*[columns[k] for k in order])

    @overload
    def frame_velocity(self, q: Symbolic, qd: Symbolic | Numeric, frame: str) -> tuple[Symbolic, Symbolic]: ...
    @overload
    def frame_velocity(self, q: Numeric, qd: Numeric, frame: str) -> tuple[ca.DM, ca.DM]: ...
    def frame_velocity(self, q: Any, qd: Any, frame: str) -> tuple[Any, Any]:
        """(v (3x1) [m/s], w (3x1) [rad/s]): the frame origin's twist in world-aligned axes."""
        twist = self.frame_jacobian(q, frame) @ _column(qd, self.nq)
        return twist[:3], twist[3:]

    def function(self, frame: str) -> ca.Function:
        """casadi.Function ``fk_<frame>(q, qd) -> (p, R, v, w)`` for numeric evaluation."""
        q = ca.SX.sym("q", self.nq)
        qd = ca.SX.sym("qd", self.nq)
        p, R = self.frame_pose(q, frame)
        v, w = self.frame_velocity(q, qd, frame)
        return ca.Function(f"fk_{frame}", [q, qd], [p, R, v, w], ["q", "qd"], ["p", "R", "v", "w"])

    def _ancestors(self, jid: int) -> set[int]:
        chain = set()
        while jid > 0:
            chain.add(jid)
            jid = self._joints[jid - 1].parent
        return chain


@overload
def _column(x: Symbolic, n: int) -> Symbolic: ...
@overload
def _column(x: Numeric, n: int) -> ca.DM: ...
def _column(x: Matrix | Numeric, n: int) -> Matrix:
    """x as an n x 1 CasADi column (symbolic stays symbolic; numbers become DM)."""
    if isinstance(x, (ca.SX, ca.MX, ca.DM)):
        if x.shape != (n, 1):
            x = ca.reshape(x, n, 1)
        return x
    return ca.DM(np.asarray(x, dtype=float).reshape(n, 1))
