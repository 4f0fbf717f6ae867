"""How far from the base axis a top-down pick can lie, from the arm's own geometry.

The iiwa's joints 2, 4 and 6 are its shoulder, elbow and wrist: joints 1, 3, 5 and 7 turn about the
lines between them, so the distance from the shoulder (joint 2's origin) to the wrist (joint 6's
origin) depends on joint 4 alone: ``d(q4)^2 = L1^2 + L2^2 + 2 L1 L2 cos(q4)``, from ``L1 + L2`` (arm
straight) down to its value at joint 4's position limit (arm folded). With the tcp pointing straight
down, the wrist lies right above the tcp by the wrist-to-tcp length, so a tcp at height ``z`` is
reachable only at horizontal distances from the shoulder in
``[sqrt(max(0, d_min^2 - dz^2)), sqrt(d_max^2 - dz^2)]`` with ``dz`` the wrist's height above the
shoulder. These are necessary conditions (the other joints' limits can only narrow the range), so
refusing a pose outside them never refuses a plannable one; they are checked before any solver sees
the pose.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from flipopt.errors import UnreachableError

if TYPE_CHECKING:
    from flipopt.robot.model import RobotModel


@dataclass(frozen=True)
class ArmGeometry:
    """The lengths and positions that bound a top-down pick, world frame.

    Attributes:
        shoulder_xyz: joint 2's origin [m] (on joint 1's axis).
        upper_arm: shoulder to elbow, joint 2 to joint 4 [m].
        forearm: elbow to wrist, joint 4 to joint 6 [m].
        wrist_to_tcp: joint 6's origin to the tcp along the tool axis [m].
        elbow_limit: joint 4's largest |position| [rad].
    """

    shoulder_xyz: tuple[float, float, float]
    upper_arm: float
    forearm: float
    wrist_to_tcp: float
    elbow_limit: float

    @classmethod
    def of(cls, robot: RobotModel) -> ArmGeometry:
        """The geometry of ``robot`` (a :class:`flipopt.robot.model.RobotModel`) at its zero posture."""
        q0 = np.zeros(robot.dof)
        joints = robot.description.arm_joints
        shoulder, elbow, wrist = (robot.frame_pose(q0, joints[i])[:3, 3] for i in (1, 3, 5))
        tcp = robot.frame_pose(q0, robot.description.tcp_frame)[:3, 3]
        limits = robot.limits
        return cls(shoulder_xyz=tuple(float(v) for v in shoulder),  # type: ignore[arg-type]
                   upper_arm=float(np.linalg.norm(elbow - shoulder)),
                   forearm=float(np.linalg.norm(wrist - elbow)),
                   wrist_to_tcp=float(np.linalg.norm(tcp - wrist)),
                   elbow_limit=float(min(-limits.lower[3], limits.upper[3])))

    def horizontal_range(self, tcp_z: float) -> tuple[float, float]:
        """(least, largest) horizontal distance [m] from joint 1's axis of a tcp pointing straight down
        at height ``tcp_z`` [m]; (nan, nan) when no distance works."""
        l1, l2 = self.upper_arm, self.forearm
        d_max = l1 + l2
        d_min = math.sqrt(l1 * l1 + l2 * l2 + 2 * l1 * l2 * math.cos(self.elbow_limit))
        dz = tcp_z + self.wrist_to_tcp - self.shoulder_xyz[2]
        if abs(dz) > d_max:
            return math.nan, math.nan
        return math.sqrt(max(0.0, d_min * d_min - dz * dz)), math.sqrt(d_max * d_max - dz * dz)

    def pick_range(self, tcp_heights: Iterable[float]) -> tuple[float, float]:
        """(least, largest) horizontal distance [m] at which the tcp can point down at every height in
        ``tcp_heights`` [m] (the pick and the pose above it)."""
        ranges = [self.horizontal_range(float(z)) for z in tcp_heights]
        return max(r[0] for r in ranges), min(r[1] for r in ranges)


def check_top_down_reach(robot: RobotModel, x: float, y: float, tcp_heights: Iterable[float],
                         what: str = "box") -> None:
    """Raise :class:`UnreachableError` when a tcp pointing down at (``x``, ``y``) [m], world frame,
    cannot be at every height in ``tcp_heights`` [m]: outside :meth:`ArmGeometry.pick_range`."""
    geometry = ArmGeometry.of(robot)
    inner, outer = geometry.pick_range(tcp_heights)
    distance = math.hypot(x - geometry.shoulder_xyz[0], y - geometry.shoulder_xyz[1])
    if math.isnan(inner) or not inner <= distance <= outer:
        where = "beyond the arm's reach" if not distance < outer else "closer than the folded arm can reach"
        raise UnreachableError(
            f"{what} at x={x:.6g} m, y={y:.6g} m lies {_metres(distance)} m from the base axis, {where}: "
            f"top-down picks are possible only {inner:.3f}-{outer:.3f} m from it (from the arm's link lengths and "
            "joint 4's limit); move the box within that range",
            status="out_of_reach", binding="reach", value=distance, limit=outer if distance >= inner else inner)


def _metres(value: float) -> str:
    """A distance [m] to the millimetre, or in three figures when it is too large for that to read."""
    return f"{value:.3f}" if value < 1e6 else f"{value:.3g}"
