"""The box to flip and its pose on the table.

Box frame: origin at the box's centre, axes along its edges; ``size`` gives the edge lengths along
the box frame's x, y and z [m]. Resting on the table, the box's z axis points up (world +z).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from flipopt.errors import InvalidValueError

MAX_REALISTIC_FRICTION = 2.0
"""Largest Coulomb friction coefficient accepted [-]; rubber on cardboard is about 1."""


@dataclass(frozen=True)
class Box:
    """A rigid box of uniform density.

    Attributes:
        size: edge lengths along the box frame's x, y, z [m].
        mass: [kg].
        friction: Coulomb friction coefficient against table and pads [-], in (0, 2].
        restitution: coefficient of restitution on impact [-], in [0, 1].
    """

    size: tuple[float, float, float] = (0.20, 0.05, 0.08)
    mass: float = 0.2
    friction: float = 0.8
    restitution: float = 0.0

    def __post_init__(self) -> None:
        size = tuple(float(s) for s in self.size)
        if len(size) != 3 or not all(math.isfinite(s) and s > 0 for s in size):
            raise InvalidValueError(f"Box.size must be three positive finite lengths [m], got {self.size!r}")
        object.__setattr__(self, "size", size)
        if not (math.isfinite(self.mass) and self.mass > 0):
            raise InvalidValueError(f"Box.mass must be a positive finite mass [kg], got {self.mass!r}")
        if not (0 < self.friction <= MAX_REALISTIC_FRICTION):
            raise InvalidValueError(
                f"Box.friction must lie in (0, {MAX_REALISTIC_FRICTION}], got {self.friction!r}; "
                "realistic pads and cardboard are 0.5-1.0 (the paper's 1e7 glues the box to the fingers)"
            )
        if not (0 <= self.restitution <= 1):
            raise InvalidValueError(f"Box.restitution must lie in [0, 1], got {self.restitution!r}")

    @property
    def half_extents(self) -> np.ndarray:
        """Half the edge lengths along box x, y, z [m], shape (3,)."""
        return 0.5 * np.asarray(self.size)

    @property
    def inertia(self) -> np.ndarray:
        """Rotational inertia about the centre in the box frame [kg m^2], shape (3, 3), diagonal."""
        sx, sy, sz = self.size
        k = self.mass / 12.0
        return np.diag([k * (sy**2 + sz**2), k * (sx**2 + sz**2), k * (sx**2 + sy**2)])

    @property
    def longest_axis(self) -> int:
        """Index (0, 1, 2 for x, y, z) of the box's longest edge: the axis that stands upright."""
        return int(np.argmax(self.size))

    def corners(self) -> np.ndarray:
        """The eight corners in the box frame [m], shape (8, 3)."""
        signs = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)], dtype=float)
        return signs * self.half_extents


@dataclass(frozen=True)
class BoxPose:
    """Where the box rests on the table: its centre's x, y [m] and its yaw [rad], world frame.

    The box's z axis is world +z; yaw turns the box's x axis from world x about world z.
    """

    x: float
    y: float
    yaw: float = 0.0

    def __post_init__(self) -> None:
        for name in ("x", "y", "yaw"):
            value = getattr(self, name)
            if not math.isfinite(value):
                raise InvalidValueError(f"BoxPose.{name} must be finite, got {value!r}")
            object.__setattr__(self, name, float(value))

    def transform(self, box: Box, table_height: float = 0.0) -> np.ndarray:
        """T_world_box (4x4) of the resting box: its centre half its height above the table [m]."""
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        T = np.eye(4)
        T[:2, :2] = [[c, -s], [s, c]]
        T[:3, 3] = [self.x, self.y, table_height + 0.5 * box.size[2]]
        return T

    def shifted_along(self, box: Box, distance: float) -> BoxPose:
        """The pose moved ``distance`` [m] along the box's longer horizontal edge (its x or y axis,
        world frame), yaw unchanged: where a planner would grip it off centre by that much."""
        angle = self.yaw + (0.0 if box.size[0] >= box.size[1] else math.pi / 2)
        return BoxPose(self.x + distance * math.cos(angle), self.y + distance * math.sin(angle), self.yaw)
