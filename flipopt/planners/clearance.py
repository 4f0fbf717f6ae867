"""Keeping the held box and the wrist above the table on joint-space paths.

A straight joint-space line between two configurations whose held box is well above the table can
still drag it across the table in between: half flips' transfers from above the pick to the run-up
start (the gripper turning from pointing down to pointing sideways) dragged the box on the table for
0.3 s, and it slipped 22 deg in the grip. :func:`clear_waypoints` checks a line densely and, where it
dips, inserts a midpoint lifted by the box-height gradient, recursively; :func:`table_clearance` is
the quantity checked (also used by the planner contract).

Frames: world, z up; configurations [rad], (7,); heights [m] above the table plane.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from flipopt.errors import FailureKind, PlanningError

# the same clearances as the release programme's run-up and brake (one definition, there)
from flipopt.release.brake import TABLE_CLEARANCE_M, WRIST_CLEARANCE_M

if TYPE_CHECKING:
    from flipopt.box import Box
    from flipopt.robot.model import RobotModel

CHECK_STEP_RAD = 0.02
"""Largest joint-space distance between two checked configurations of a line [rad]."""

LIFT_MARGIN_M = 0.03
"""A lifted midpoint is raised this much above the clearance it lacked [m]."""

MAX_DEPTH = 5
"""Largest number of nested midpoint insertions."""

ROUND_OFF_M = 1e-4
"""Clearance deficits up to this are round-off (the release programme puts the run-up start on its bound) [m]."""


def lowest_box_height(robot: RobotModel, q: np.ndarray, T_link7_box: np.ndarray, box: Box,
                      table_height: float = 0.0) -> float:
    """Height of the held box's lowest corner above the table at ``q`` [m] (negative: inside it)."""
    T = robot.frame_pose(q, robot.description.link7_frame) @ T_link7_box
    return float(np.min((T[:3, :3] @ box.corners().T)[2] + T[2, 3])) - table_height


def table_clearance(robot: RobotModel, q: np.ndarray, T_link7_box: np.ndarray, box: Box,
                    table_height: float = 0.0) -> float:
    """Smallest margin [m] at ``q``: the box's lowest corner above ``table_height + TABLE_CLEARANCE_M``,
    or the link-7 origin above ``table_height + WRIST_CLEARANCE_M``, whichever is smaller (negative: too low)."""
    T7 = robot.frame_pose(q, robot.description.link7_frame)
    T = T7 @ T_link7_box
    lowest = float(np.min((T[:3, :3] @ box.corners().T)[2] + T[2, 3]))
    return min(lowest - table_height - TABLE_CLEARANCE_M, float(T7[2, 3]) - table_height - WRIST_CLEARANCE_M)


def _line_margin(robot: RobotModel, q_from: np.ndarray, q_to: np.ndarray, T_link7_box: np.ndarray, box: Box,
                 table_height: float) -> tuple[float, float]:
    """(worst margin [m], where along the line in [0, 1])."""
    n = max(2, int(np.ceil(np.linalg.norm(q_to - q_from) / CHECK_STEP_RAD)) + 1)
    worst, at = np.inf, 0.0
    for s in np.linspace(0.0, 1.0, n):
        m = table_clearance(robot, (1 - s) * q_from + s * q_to, T_link7_box, box, table_height)
        if m < worst:
            worst, at = m, float(s)
    return worst, at


def _lifted(robot: RobotModel, q: np.ndarray, T_link7_box: np.ndarray, box: Box, table_height: float,
            lower: np.ndarray, upper: np.ndarray) -> np.ndarray:
    """``q`` moved along the gradient of its table clearance until it has LIFT_MARGIN_M to spare."""
    q = q.copy()
    for _ in range(20):
        m = table_clearance(robot, q, T_link7_box, box, table_height)
        if m >= LIFT_MARGIN_M:
            return q
        eps = 1e-5
        grad = np.array([(table_clearance(robot, q + eps * e, T_link7_box, box, table_height) - m) / eps
                         for e in np.eye(len(q))])
        norm2 = float(grad @ grad)
        if norm2 < 1e-12:
            break
        step = grad * (LIFT_MARGIN_M + 0.01 - m) / norm2
        q = np.clip(q + np.clip(step, -0.3, 0.3), lower, upper)
    return q


def clear_waypoints(robot: RobotModel, q_from: np.ndarray, q_to: np.ndarray, T_link7_box: np.ndarray, box: Box, *,
                    table_height: float = 0.0, position_margin: float = 0.03) -> list[np.ndarray]:
    """Configurations from ``q_from`` to ``q_to`` (both included) whose straight joint-space lines keep
    the held box and the wrist above the table (:func:`table_clearance` >= 0 at every checked point).

    Raises:
        PlanningError: no such path was found within MAX_DEPTH insertions (binding ``table clearance``).
    """
    lim = robot.limits
    lower, upper = lim.lower + position_margin, lim.upper - position_margin
    q_from, q_to = np.asarray(q_from, dtype=float), np.asarray(q_to, dtype=float)

    def solve(a: np.ndarray, b: np.ndarray, depth: int) -> list[np.ndarray]:
        worst, at = _line_margin(robot, a, b, T_link7_box, box, table_height)
        if worst >= -ROUND_OFF_M:
            return [b]
        if depth >= MAX_DEPTH:
            raise PlanningError(
                f"the path between two key configurations drives the held box or the wrist {-worst * 1000:.1f} mm "
                "below its table clearance and could not be lifted clear", kind=FailureKind.NO_CLEAR_PATH,
                binding="table clearance", quantity="table clearance", value=worst, limit=0.0)
        mid = _lifted(robot, (1 - at) * a + at * b if 0.05 < at < 0.95 else 0.5 * (a + b), T_link7_box, box,
                      table_height, lower, upper)
        return solve(a, mid, depth + 1) + solve(mid, b, depth + 1)

    return [q_from] + solve(q_from, q_to, 0)
