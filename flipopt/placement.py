"""A flip to a place: where the box must come to rest, and the checks a target meets before any planning.

A target is the box centre's world x, y [m] at rest, standing. The planners reach it by where they
release the box (:meth:`flipopt.release.targets.ReleaseTargets.for_request`: a release at the target's distance
from the base axis, turned to its azimuth; ``opt`` with the rest point inside its programme). Before
that, :func:`check_target` refuses a target the box cannot stand on: off the table, on the robot's base,
or inside the footprint the box starts from. How far from the base the box can be made to stand is the
release programme's to say (:meth:`flipopt.release.targets.ReleaseTargets.rest_radius_band`).

The cell's table (:data:`TABLE_HALF_SIZE_M`) is the one :mod:`flipopt.sim.scene` builds.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from flipopt.errors import InvalidValueError, TargetOutOfReachError

if TYPE_CHECKING:
    from flipopt.box import Box, BoxPose

TABLE_HALF_SIZE_M = (2.0, 2.0)
"""Half the table top's extent along world x and y [m], centred on the world origin (the robot stands on
it)."""

BASE_RADIUS_M = 0.12
"""Radius of the iiwa's base about its axis [m] (its base link's 0.24 m footprint)."""


def as_target(land_at: object) -> tuple[float, float] | None:
    """``land_at`` as a checked (x, y) [m] tuple, or None; raises InvalidValueError unless two finite numbers."""
    if land_at is None:
        return None
    try:
        xy = np.array(land_at, dtype=float).reshape(-1)
    except (TypeError, ValueError) as exc:
        raise InvalidValueError(f"land_at must be two numbers, world x, y [m], got {land_at!r}") from exc
    if xy.shape != (2,) or not np.all(np.isfinite(xy)):
        raise InvalidValueError(f"land_at must be two finite numbers, world x, y [m], got {land_at!r}")
    return float(xy[0]), float(xy[1])


def standing_radius(box: Box) -> float:
    """Half the diagonal of the end face the box stands on [m]: how far its footprint reaches from the
    centre at rest, whatever its yaw."""
    u = box.longest_axis
    others = [box.size[i] for i in range(3) if i != u]
    return 0.5 * math.hypot(*others)


def check_target(target: tuple[float, float], box: Box, box_pose: BoxPose,
                 base_xy: tuple[float, float] = (0.0, 0.0)) -> None:
    """Refuse ``target`` (world x, y [m]) where the box cannot stand: its standing footprint off the table
    (:data:`TABLE_HALF_SIZE_M`), on the robot's base (:data:`BASE_RADIUS_M` about ``base_xy``), or the
    point inside the footprint the box starts from.

    Raises:
        TargetOutOfReachError: naming the reason, the bound and the region the target must lie in.
    """
    x, y = target
    r_box = standing_radius(box)
    hx, hy = TABLE_HALF_SIZE_M[0] - r_box, TABLE_HALF_SIZE_M[1] - r_box
    if abs(x) > hx or abs(y) > hy:
        raise TargetOutOfReachError(
            f"the target ({x:.3f}, {y:.3f}) m is off the table: the standing box needs |x| <= {hx:.3f} m and "
            f"|y| <= {hy:.3f} m (the table top is {2 * TABLE_HALF_SIZE_M[0]:.1f} x {2 * TABLE_HALF_SIZE_M[1]:.1f} m "
            "about the world origin)", target_xy=target, reason="off the table", quantity="table extent",
            value=max(abs(x) - hx, abs(y) - hy), limit=0.0)
    d = math.hypot(x - base_xy[0], y - base_xy[1])
    least = BASE_RADIUS_M + r_box
    if d < least:
        raise TargetOutOfReachError(
            f"the target ({x:.3f}, {y:.3f}) m is on the robot: it lies {d:.3f} m from the base axis, and the "
            f"standing box needs at least {least:.3f} m (base radius {BASE_RADIUS_M} m + its footprint)",
            target_xy=target, reason="on the robot", quantity="distance from the base axis", value=d, limit=least)
    c, s = math.cos(box_pose.yaw), math.sin(box_pose.yaw)
    dx, dy = x - box_pose.x, y - box_pose.y
    along, across = c * dx + s * dy, -s * dx + c * dy
    if abs(along) < 0.5 * box.size[0] and abs(across) < 0.5 * box.size[1]:
        raise TargetOutOfReachError(
            f"the target ({x:.3f}, {y:.3f}) m lies inside the box's start pose ({box_pose.x:.3f}, {box_pose.y:.3f}) m "
            f"(its {box.size[0]:.3f} x {box.size[1]:.3f} m footprint): choose a point outside it",
            target_xy=target, reason="the box's start pose", quantity="distance from the start pose",
            value=math.hypot(dx, dy), limit=0.5 * math.hypot(box.size[0], box.size[1]))
