"""Key configurations of a flip by IK: above the box, the pick, and the straight vertical line between
them (sampled so that joint-space interpolation between the samples stays on the line)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from flipopt.errors import UnreachableError
from flipopt.grasp import Grasp
from flipopt.robot.reach import DESCENT_SAMPLES, ReachBands

if TYPE_CHECKING:
    from flipopt.robot.ik import PoseIK
    from flipopt.robot.model import RobotModel


@dataclass(frozen=True, eq=False)
class KeyConfigurations:
    """Joint configurations [rad] of the key poses.

    Attributes:
        above: the tcp above the box (pre-grasp and after the lift), (7,).
        pick: the tcp at the pick, (7,).
        descent: (DESCENT_SAMPLES, 7) configurations from above to pick along the vertical line.
    """

    above: np.ndarray
    pick: np.ndarray
    descent: np.ndarray


def key_configurations(robot: RobotModel, ik: PoseIK, grasp: Grasp, start: np.ndarray) -> KeyConfigurations:
    """IK of the key poses, seeded from ``start`` turned towards the box (joint 1 at the box's azimuth about
    the base axis),
    each next pose seeded from the previous one so the solutions stay on one branch.

    Raises:
        UnreachableError: a key pose cannot be reached within the joint limits.
    """
    seed = np.array(start, dtype=float)
    x_base, y_base, _, _ = np.linalg.inv(robot.T_world_base) @ [grasp.box_pose.x, grasp.box_pose.y, 0.0, 1.0]
    seed[0] = np.arctan2(y_base, x_base)  # the box's azimuth about the base axis, from the base's x axis
    try:
        above = ik.solve(grasp.T_world_tcp_above, seed).q
        line = []
        q = above
        for s in np.linspace(0.0, 1.0, DESCENT_SAMPLES):
            T = grasp.T_world_tcp_above.copy()
            T[:3, 3] = (1 - s) * grasp.T_world_tcp_above[:3, 3] + s * grasp.T_world_tcp_pick[:3, 3]
            q = ik.solve(T, q).q
            line.append(q)
    except UnreachableError as exc:
        p = grasp.box_pose
        band = ReachBands.of(robot).band(robot, (grasp.T_world_tcp_pick[2, 3], grasp.T_world_tcp_above[2, 3]))
        raise UnreachableError(
            f"box at x={p.x:.3f} m, y={p.y:.3f} m ({np.hypot(x_base, y_base):.3f} m from the base axis) cannot be "
            f"picked top-down: {exc}. Top-down picks reach {band.describe()} from the base axis "
            f"({band.how_measured()})", status=exc.status, binding=exc.binding,
            value=float(np.hypot(x_base, y_base)), limit=band.outer_m) from exc
    descent = np.array(line)
    return KeyConfigurations(above=descent[0], pick=descent[-1], descent=descent)
