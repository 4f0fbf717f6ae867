"""The robot model: Pinocchio kinematics of a 7-DoF arm with a parallel gripper, from its description
(``robots/<name>/robot.toml`` and the URDF it names; flipopt's iiwa 14 + WSG-50 by default).

Frames: every pose is ``T_world_<frame>`` (4x4 homogeneous, world frame, metres). The robot's base
(its description's ``base_frame``) sits at ``T_world_base``, identity by default. Velocities of a frame are those of
its origin, expressed in the world frame (Pinocchio's LOCAL_WORLD_ALIGNED): linear [m/s] and angular
[rad/s]. Jacobians are (6, 7): rows vx, vy, vz, wx, wy, wz; columns the arm's joints 1-7.

The planning model has the seven arm joints only; the fingers are fixed at a chosen gap, which does
not move the ``tcp`` frame (it hangs from the flange, midway between the pads).
"""

from __future__ import annotations

import math
import tomllib
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike
import pinocchio as pin

from flipopt.errors import InvalidValueError, RobotDescriptionError, UnknownNameError
from flipopt.resources import robot_dir
from flipopt.robot.limits import JointLimits
from flipopt.robot.urdf import loadable, locate

SHOULDER_MIRROR_SIGNS = np.array([1.0, -1.0, 1.0, 1.0, 1.0, 1.0, 1.0])
"""How joint velocities and accelerations map to the other shoulder posture (:meth:`RobotModel.shoulder_mirror`)."""

DEFAULT_ROBOT = "iiwa14_wsg50"
"""The robot a :class:`RobotModel` is when none is named: flipopt's iiwa 14 + WSG-50."""

DESCRIPTION_FILE = "robot.toml"
"""The file of a robot description, in its folder (``robots/<name>/robot.toml``)."""


@dataclass(frozen=True)
class RobotDescription:
    """One robot, as its ``robot.toml`` describes it (docs/robots.md): files, names, postures, ratings.

    Attributes:
        name: the robot's name, as written in exported files.
        urdf_path: the URDF (position, velocity and effort limits inside), as flipopt loads it
            (:func:`flipopt.robot.urdf.loadable`: package URIs resolved).
        urdf_source: the URDF the description names, before that (what its identity hashes: the same
            on every machine).
        toml_path: the ``robot.toml`` (acceleration and jerk limits, the gripper, the keys below).
        arm_joints: the arm's joints in chain order.
        finger_joints: the gripper's two prismatic joints (left, right); gap = sum of both.
        base_frame, link7_frame, flange_frame, tcp_frame: names of the frames the planners use (the base,
            the last link, the flange, the tool point midway between the pads).
        home_q: the home posture [rad], where plans start by default.
        perception_q: where the arm waits while the overhead camera looks [rad].
        payload_kg: the arm's rated payload [kg].
        controller_rate_hz: the rate its controller takes commands at [Hz].
    """

    name: str
    urdf_path: Path
    urdf_source: Path
    toml_path: Path
    arm_joints: tuple[str, ...]
    finger_joints: tuple[str, str]
    base_frame: str
    link7_frame: str
    flange_frame: str
    tcp_frame: str
    home_q: tuple[float, ...]
    perception_q: tuple[float, ...]
    payload_kg: float
    controller_rate_hz: float

    @classmethod
    def load(cls, robot: str | Path = DEFAULT_ROBOT) -> RobotDescription:
        """The description named ``robot`` (a folder of ``robots/``), or at the path ``robot`` (a
        ``robot.toml``, or the folder holding one)."""
        path = Path(robot)
        if isinstance(robot, str) and path.name == robot and not path.exists():
            path = robot_dir(robot)
        if path.is_dir():
            path = path / DESCRIPTION_FILE
        if not path.is_file():
            raise RobotDescriptionError(f"robot {str(robot)!r}: {path} is missing (a robot description is a "
                                        f"{DESCRIPTION_FILE}; docs/robots.md)")
        return cls.read(path)

    @classmethod
    def read(cls, path: Path) -> RobotDescription:
        """The description in the ``robot.toml`` at ``path``."""
        try:
            data = tomllib.loads(path.read_text())
        except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError) as exc:
            raise RobotDescriptionError(f"cannot read robot description {path}: {exc}") from exc
        table = _Table(path, data)
        arm, gripper = table.table("arm"), table.table("gripper")
        joints = arm.names("joints")
        try:
            source = locate(table.text("urdf"), path.parent)
            urdf = loadable(source)
        except RobotDescriptionError as exc:
            raise RobotDescriptionError(f"{path}: {exc}") from exc
        fingers = gripper.names("finger_joints")
        if len(fingers) != 2:
            raise RobotDescriptionError(f"{path}: [gripper] finger_joints must name 2 prismatic joints, "
                                        f"got {len(fingers)}")
        return cls(name=table.text("name"), urdf_path=urdf, urdf_source=source, toml_path=path, arm_joints=joints,
                   finger_joints=(fingers[0], fingers[1]), base_frame=arm.text("base_frame"),
                   link7_frame=arm.text("link7_frame"), flange_frame=arm.text("flange_frame"),
                   tcp_frame=arm.text("tcp_frame"), home_q=arm.posture("home_rad", len(joints)),
                   perception_q=arm.posture("perception_rad", len(joints)),
                   payload_kg=arm.positive("payload_kg"), controller_rate_hz=arm.positive("controller_rate_hz"))


@dataclass(frozen=True)
class _Table:
    """A table of a ``robot.toml``, read key by key with errors that name the file and the key."""

    path: Path
    data: dict[str, Any]
    where: str = ""

    def _get(self, key: str) -> Any:
        if key not in self.data:
            raise RobotDescriptionError(f"{self.path}: {self.where}{key} is missing (docs/robots.md)")
        return self.data[key]

    def _bad(self, key: str, wanted: str) -> RobotDescriptionError:
        return RobotDescriptionError(f"{self.path}: {self.where}{key} must be {wanted}, got {self.data[key]!r}")

    def table(self, key: str) -> _Table:
        value = self._get(key)
        if not isinstance(value, dict):
            raise self._bad(key, "a table")
        return _Table(self.path, value, f"[{key}] ")

    def text(self, key: str) -> str:
        value = self._get(key)
        if not isinstance(value, str) or not value:
            raise self._bad(key, "a non-empty string")
        return value

    def names(self, key: str) -> tuple[str, ...]:
        value = self._get(key)
        if not isinstance(value, list) or not value or not all(isinstance(v, str) and v for v in value):
            raise self._bad(key, "a list of names")
        if len(set(value)) != len(value):
            raise self._bad(key, "a list of distinct names")
        return tuple(value)

    def posture(self, key: str, n: int) -> tuple[float, ...]:
        value = self._get(key)
        if (not isinstance(value, list) or len(value) != n
                or not all(isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v) for v in value)):
            raise self._bad(key, f"{n} finite joint angles [rad]")
        return tuple(float(v) for v in value)

    def positive(self, key: str) -> float:
        value = self._get(key)
        if isinstance(value, bool) or not isinstance(value, int | float) or not (math.isfinite(value) and value > 0):
            raise self._bad(key, "a positive number")
        return float(value)


class RobotModel:
    """Forward kinematics, Jacobians and frame velocities of the arm, on Pinocchio.

    Args:
        description: which robot; the default is flipopt's iiwa 14 + WSG-50.
        T_world_base: pose of the robot's base in the world (4x4), identity by default.
        finger_gap: gap between the pads [m] at which the fingers are fixed in the planning model.
    """

    def __init__(
        self,
        description: RobotDescription | None = None,
        T_world_base: np.ndarray | None = None,
        finger_gap: float = 0.0,
    ):
        self.description = description or RobotDescription.load()
        self.T_world_base = np.eye(4) if T_world_base is None else _checked_transform(T_world_base, "T_world_base")
        try:
            full = pin.buildModelFromUrdf(str(self.description.urdf_path))
        except Exception as exc:  # Pinocchio raises plain ValueError/RuntimeError
            raise RobotDescriptionError(f"Pinocchio cannot load {self.description.urdf_path}: {exc}") from exc
        self.full_model = full
        for name in (*self.description.arm_joints, *self.description.finger_joints):
            if not full.existJointName(name):
                raise UnknownNameError("joint", name, list(full.names)[1:])
        self.limits = JointLimits.from_files(
            self.description.urdf_path, self.description.toml_path, self.description.arm_joints
        )
        stroke = float(sum(full.upperPositionLimit[full.joints[full.getJointId(n)].idx_q]
                           for n in self.description.finger_joints))
        if not 0 <= finger_gap <= stroke:
            raise InvalidValueError(f"finger_gap must lie in [0, {stroke}] m, got {finger_gap}")
        self.finger_stroke = stroke
        self.finger_gap = float(finger_gap)
        q_ref = pin.neutral(full)
        for name in self.description.finger_joints:
            q_ref[full.joints[full.getJointId(name)].idx_q] = 0.5 * finger_gap
        locked = [full.getJointId(n) for n in self.description.finger_joints]
        self.model = pin.buildReducedModel(full, locked, q_ref)
        self._place_base(pin.SE3(self.T_world_base))
        if self.model.nq != len(self.description.arm_joints):
            raise RobotDescriptionError(
                f"{self.description.urdf_path}: expected {len(self.description.arm_joints)} arm joints after "
                f"fixing the fingers, found {self.model.nq}; flipopt plans for serial arms of revolute joints"
            )
        self.data = self.model.createData()
        self.frame_names = tuple(f.name for f in self.model.frames)
        for frame in (self.description.base_frame, self.description.link7_frame, self.description.flange_frame,
                      self.description.tcp_frame):
            self.frame_id(frame)
        for name, posture in (("home_rad", self.description.home_q), ("perception_rad", self.description.perception_q)):
            if not self.within_position_limits(posture):
                raise RobotDescriptionError(f"{self.description.toml_path}: [arm] {name} {list(posture)} lies outside "
                                            "the URDF's joint position limits")

    def _place_base(self, M_world_base: pin.SE3) -> None:
        """Move everything attached to the universe (joint 1 and the base's frames) by T_world_base."""
        for jid in range(1, self.model.njoints):
            if self.model.parents[jid] == 0:
                self.model.jointPlacements[jid] = M_world_base * self.model.jointPlacements[jid]
        for frame in self.model.frames:
            if frame.parentJoint == 0 and frame.name != "universe":
                frame.placement = M_world_base * frame.placement

    def at_base(self, T_world_base: ArrayLike) -> RobotModel:
        """The same robot (description, finger gap) with its base at ``T_world_base`` (4x4)."""
        return RobotModel(self.description, T_world_base=np.asarray(T_world_base, dtype=float),
                          finger_gap=self.finger_gap)

    # --- names -----------------------------------------------------------------------------------
    @property
    def name(self) -> str:
        """The robot's name."""
        return self.description.name

    @property
    def dof(self) -> int:
        """Number of arm joints (7)."""
        return self.model.nq

    def frame_id(self, frame: str) -> int:
        """Pinocchio's index of ``frame``; an unknown name raises UnknownNameError listing the frames."""
        if frame not in self.frame_names or frame == "universe":
            raise UnknownNameError("frame", frame, [n for n in self.frame_names if n != "universe"])
        return self.model.getFrameId(frame)

    # --- configurations --------------------------------------------------------------------------
    def check_configuration(self, q: ArrayLike) -> np.ndarray:
        """q as a float array of shape (7,) [rad]; raises InvalidValueError otherwise."""
        arr = np.asarray(q, dtype=float).reshape(-1)
        if arr.shape != (self.dof,) or not np.all(np.isfinite(arr)):
            raise InvalidValueError(f"a configuration must be {self.dof} finite joint angles [rad], got {q!r}")
        return arr

    def random_configuration(self, rng: np.random.Generator, margin: float = 0.0) -> np.ndarray:
        """A configuration drawn uniformly within the position limits shrunk by ``margin`` [rad]."""
        return rng.uniform(self.limits.lower + margin, self.limits.upper - margin)

    def within_position_limits(self, q: ArrayLike, tol: float = 0.0) -> bool:
        """Whether every joint of q lies within its position limits (widened by ``tol`` [rad])."""
        q = self.check_configuration(q)
        return bool(np.all(q >= self.limits.lower - tol) and np.all(q <= self.limits.upper + tol))

    def shoulder_mirror(self, q: ArrayLike, margin: float = 0.0) -> np.ndarray | None:
        """The other shoulder posture of the same arm pose, turned half a turn about the base axis.

        The iiwa's joints 1-3 turn about z, y, z axes through one point, and
        Rz(q1) Ry(q2) Rz(q3) = Rz(q1 + pi) Ry(-q2) Rz(q3 + pi), so ``(q1, -q2, q3 +- pi, q4..q7)`` puts
        every link beyond the shoulder where ``q`` puts it, turned by pi about the base's z axis; joint
        velocities and accelerations map by :data:`SHOULDER_MIRROR_SIGNS`. A local solver cannot pass from
        one posture to the other (joint 2 would cross zero); this gives a start in the other.

        Args:
            q: configurations, (7,) or (N, 7) [rad] (a motion's samples: one shift of joint 3 for all).
            margin: joint 3 stays this far inside its limits [rad].

        Returns:
            The mirrored configurations (same shape), or None when joint 3 would leave its limits either way.
        """
        q = np.array(q, dtype=float)
        if q.shape[-1] != self.dof or not np.all(np.isfinite(q)):
            raise InvalidValueError(f"shoulder_mirror takes finite configurations of {self.dof} joints, got {q.shape}")
        lo, hi = self.limits.lower[2] + margin, self.limits.upper[2] - margin
        for shift in (np.pi, -np.pi):
            q3 = q[..., 2] + shift
            if np.all((q3 >= lo) & (q3 <= hi)):
                out = q * SHOULDER_MIRROR_SIGNS
                out[..., 2] = q3
                return out
        return None

    # --- kinematics ------------------------------------------------------------------------------
    def frame_pose(self, q: ArrayLike, frame: str) -> np.ndarray:
        """T_world_frame (4x4) at configuration q [rad]."""
        fid = self.frame_id(frame)
        pin.framesForwardKinematics(self.model, self.data, self.check_configuration(q))
        return self.data.oMf[fid].homogeneous.copy()

    def frame_poses(self, q: ArrayLike, frames: Iterable[str]) -> dict[str, np.ndarray]:
        """T_world_frame (4x4) for several frames at one configuration, by name."""
        ids = {name: self.frame_id(name) for name in frames}
        pin.framesForwardKinematics(self.model, self.data, self.check_configuration(q))
        return {name: self.data.oMf[fid].homogeneous.copy() for name, fid in ids.items()}

    def jacobian(self, q: ArrayLike, frame: str) -> np.ndarray:
        """(6, 7) Jacobian of ``frame``'s origin velocity [m/s; rad/s], world-aligned axes."""
        fid = self.frame_id(frame)
        q = self.check_configuration(q)
        pin.computeJointJacobians(self.model, self.data, q)
        pin.updateFramePlacements(self.model, self.data)
        return pin.getFrameJacobian(self.model, self.data, fid, pin.LOCAL_WORLD_ALIGNED).copy()

    def frame_velocity(self, q: ArrayLike, qd: ArrayLike, frame: str) -> tuple[np.ndarray, np.ndarray]:
        """(v, w): linear velocity of ``frame``'s origin [m/s] and angular velocity [rad/s], world frame."""
        fid = self.frame_id(frame)
        q, qd = self.check_configuration(q), self.check_configuration(qd)
        pin.forwardKinematics(self.model, self.data, q, qd)
        twist = pin.getFrameVelocity(self.model, self.data, fid, pin.LOCAL_WORLD_ALIGNED)
        return twist.linear.copy(), twist.angular.copy()

    def point_velocity(self, q: ArrayLike, qd: ArrayLike, frame: str, p_frame_point: ArrayLike) -> np.ndarray:
        """Velocity [m/s] in the world of a point fixed in ``frame`` at ``p_frame_point`` [m] (frame coordinates)."""
        T = self.frame_pose(q, frame)
        v, w = self.frame_velocity(q, qd, frame)
        return v + np.cross(w, T[:3, :3] @ np.asarray(p_frame_point, dtype=float))

    def __repr__(self) -> str:
        return f"RobotModel({self.name!r}, dof={self.dof}, frames={len(self.frame_names)})"


def _checked_transform(T: ArrayLike, name: str) -> np.ndarray:
    T = np.array(T, dtype=float)
    if T.shape != (4, 4) or not np.all(np.isfinite(T)):
        raise InvalidValueError(f"{name} must be a finite 4x4 homogeneous transform")
    R = T[:3, :3]
    if not np.allclose(R.T @ R, np.eye(3), atol=1e-9) or np.linalg.det(R) < 0 or not np.allclose(T[3], [0, 0, 0, 1]):
        raise InvalidValueError(f"{name} must be a homogeneous transform with a proper rotation")
    return T
