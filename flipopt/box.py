"""The object to flip and its pose on the table: a rectangular box, or a cylinder (a can).

Box frame: origin at the object's centre, axes along its edges; ``size`` gives the edge lengths along
the box frame's x, y and z [m]. Resting on the table, the box's z axis points up (world +z).

A cylinder (``shape="cylinder"``, made by :meth:`Box.cylinder`) is the one inscribed in its box:
its axis of symmetry is the box frame's x axis, ``size`` is (length, diameter, diameter), and it
lies on its curved side. Everything that sees the object only in the plane normal to a transverse
axis (the release, the landing window, the edge impact) sees the same D x L rectangle as for a box;
what differs is the inertia, the lowest point off that plane (:meth:`Box.extent_along`), the
footprint on the table and the collision shape in the engines.

Non-uniform density (``com_offset``): the centre of mass lies ``com_offset`` from the centre (box
frame) [m]. The body's second moments about its centre are taken as the uniform body's, so its
inertia about the centre of mass is the uniform one moved there by the parallel-axis theorem (exact
for contents settled in one half of a box, and for any offset along one axis of a body whose mass
spreads along that axis as a uniform one's would). Everything that flies or lands the object uses
the centre of mass; everything that sees its shape (grasp, perception, contact) the centre.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from flipopt.errors import InvalidValueError

DEFAULT_FRICTION = 0.8
"""Coulomb friction of a box against the table and the pads when none is given [-] (cardboard on the
cell's surfaces; objects whose friction is not published take it too)."""

MAX_REALISTIC_FRICTION = 2.0
"""Largest Coulomb friction coefficient accepted [-]; rubber on cardboard is about 1."""


SHAPES = ("box", "cylinder")
"""The object shapes flipopt models."""


@dataclass(frozen=True)
class Box:
    """A rigid object: a box, or the cylinder inscribed in it along its x axis; of uniform density unless
    its centre of mass is offset.

    Attributes:
        size: edge lengths along the box frame's x, y, z [m]; a cylinder's (length, diameter, diameter).
        mass: [kg].
        friction: Coulomb friction coefficient against table and pads [-], in (0, 2].
        restitution: coefficient of restitution on impact [-], in [0, 1].
        shape: ``"box"`` or ``"cylinder"`` (:data:`SHAPES`).
        com_offset: the centre of mass from the centre, box frame [m], shape (3,); (0, 0, 0) for uniform
            density. It must lie inside the body and leave a realisable inertia (:attr:`inertia`).
    """

    size: tuple[float, float, float] = (0.20, 0.05, 0.08)
    mass: float = 0.2
    friction: float = DEFAULT_FRICTION
    restitution: float = 0.0
    shape: str = "box"
    com_offset: tuple[float, float, float] = (0.0, 0.0, 0.0)

    def __post_init__(self) -> None:
        size = tuple(float(s) for s in self.size)
        if len(size) != 3 or not all(math.isfinite(s) and s > 0 for s in size):
            raise InvalidValueError(f"Box.size must be three positive finite lengths [m], got {self.size!r}")
        object.__setattr__(self, "size", size)
        if self.shape not in SHAPES:
            raise InvalidValueError(f"Box.shape must be one of {', '.join(SHAPES)}, got {self.shape!r}")
        if self.shape == "cylinder":
            length, d1, d2 = size
            if abs(d1 - d2) > 1e-9:
                raise InvalidValueError(
                    f"a cylinder's size is (length, diameter, diameter) along box x, y, z [m]; got {size!r}, whose "
                    "y and z differ: give equal diameters (Box.cylinder(diameter, length, mass) does)")
            if length <= d1:
                raise InvalidValueError(
                    f"a cylinder {d1 * 1e3:.0f} mm across and {length * 1e3:.0f} mm long is no longer than it is wide: "
                    "it rests on an end face already and its curved side cannot land it on one; flipopt flips "
                    "cylinders longer than their diameter")
        if not (math.isfinite(self.mass) and self.mass > 0):
            raise InvalidValueError(f"Box.mass must be a positive finite mass [kg], got {self.mass!r}")
        if not (0 < self.friction <= MAX_REALISTIC_FRICTION):
            raise InvalidValueError(
                f"Box.friction must lie in (0, {MAX_REALISTIC_FRICTION}], got {self.friction!r}; "
                "realistic pads and cardboard are 0.5-1.0 (the paper's 1e7 glues the box to the fingers)"
            )
        if not (0 <= self.restitution <= 1):
            raise InvalidValueError(f"Box.restitution must lie in [0, 1], got {self.restitution!r}")
        self._check_com_offset()

    def _check_com_offset(self) -> None:
        try:
            offset = tuple(float(c) for c in self.com_offset)
        except (TypeError, ValueError):
            offset = ()
        if len(offset) != 3 or not all(math.isfinite(c) for c in offset):
            raise InvalidValueError(
                f"Box.com_offset must be three finite lengths [m] (box frame), got {self.com_offset!r}")
        object.__setattr__(self, "com_offset", tuple(0.0 if c == 0 else c for c in offset))
        c = np.asarray(offset)
        if self.is_cylinder:
            inside = abs(c[0]) < 0.5 * self.size[0] and math.hypot(c[1], c[2]) < 0.5 * self.size[1]
        else:
            inside = bool(np.all(np.abs(c) < self.half_extents))
        if not inside:
            raise InvalidValueError(
                f"Box.com_offset {offset_mm(offset)} mm puts the centre of mass outside the {self.describe()}: "
                "give an offset inside the body (box frame, from its centre)")
        moments = np.linalg.eigvalsh(self.inertia)
        realisable = moments[0] > 0 and moments[0] + moments[1] >= moments[2] * (1 - 1e-9)
        if not realisable:
            raise InvalidValueError(
                f"Box.com_offset {offset_mm(offset)} mm is too far from the centre for flipopt's inertia model (the "
                "uniform body's second moments about its centre, moved to the centre of mass) to stay a "
                f"rigid body's (principal moments {', '.join(f'{v:.3g}' for v in moments)} kg m^2): give a "
                "smaller offset")

    @property
    def has_com_offset(self) -> bool:
        """Whether the centre of mass is off the centre (non-uniform density)."""
        return any(c != 0.0 for c in self.com_offset)

    def seen_from_above(self) -> Box:
        """The object as a plan from the overhead camera's estimate may take it: without the horizontal part
        of its centre-of-mass offset. The camera sees a lying object's yaw only to a half turn (its two ends
        look alike), which turns an offset along box x or y end for end; along z (up) it is unchanged."""
        if not (self.com_offset[0] or self.com_offset[1]):
            return self
        from dataclasses import replace

        return replace(self, com_offset=(0.0, 0.0, self.com_offset[2]))

    @property
    def has_products_of_inertia(self) -> bool:
        """Whether :attr:`inertia` has off-diagonal terms (a centre of mass off two axes): the box frame's
        axes are then not its principal axes."""
        inertia = self.inertia
        return bool(np.any(inertia - np.diag(np.diag(inertia))))

    @property
    def com(self) -> np.ndarray:
        """The centre of mass in the box frame [m], shape (3,) (:attr:`com_offset`)."""
        return np.asarray(self.com_offset, dtype=float)

    @classmethod
    def cylinder(cls, diameter: float, length: float, mass: float, friction: float = DEFAULT_FRICTION,
                 restitution: float = 0.0, com_offset: tuple[float, float, float] = (0.0, 0.0, 0.0)) -> Box:
        """A cylinder ``diameter`` across and ``length`` long [m] of ``mass`` [kg], lying on its side:
        its axis is the box frame's x axis (size (length, diameter, diameter))."""
        return cls((length, diameter, diameter), mass, friction, restitution, "cylinder", com_offset)

    @property
    def is_cylinder(self) -> bool:
        """Whether the object is a cylinder (its axis the box frame's x axis)."""
        return self.shape == "cylinder"

    @property
    def half_extents(self) -> np.ndarray:
        """Half the edge lengths along box x, y, z [m], shape (3,) (a cylinder's: of its box)."""
        return 0.5 * np.asarray(self.size)

    @property
    def inertia(self) -> np.ndarray:
        """Rotational inertia about the centre of mass in the box frame [kg m^2], shape (3, 3).

        Uniform density: diagonal, about the centre; a box: m (b^2 + c^2) / 12 about each axis; a
        cylinder of radius r and length L: m r^2 / 2 about its axis (x), m (3 r^2 + L^2) / 12 about each
        transverse axis. With a centre-of-mass offset c: that inertia moved to the centre of mass,
        ``I - m (|c|^2 1 - c c^T)`` (products of inertia where c has two non-zero components)."""
        uniform = self._uniform_inertia()
        if not self.has_com_offset:
            return uniform
        c = self.com
        return uniform - self.mass * (float(c @ c) * np.eye(3) - np.outer(c, c))

    def _uniform_inertia(self) -> np.ndarray:
        k = self.mass / 12.0
        if self.is_cylinder:
            length, diameter = self.size[0], self.size[1]
            r2 = 0.25 * diameter**2
            transverse = k * (3.0 * r2 + length**2)
            return np.diag([0.5 * self.mass * r2, transverse, transverse])
        sx, sy, sz = self.size
        return np.diag([k * (sy**2 + sz**2), k * (sx**2 + sz**2), k * (sx**2 + sy**2)])

    def extent_along(self, R_world_box: np.ndarray, direction: np.ndarray) -> float:
        """How far the object reaches from its centre along the unit vector ``direction`` (world) when
        turned by ``R_world_box`` [m]: its support function. A box's farthest point is a corner; a
        cylinder's is on a rim, (L/2) |d.a| + r sqrt(1 - (d.a)^2) for its axis a."""
        d = np.asarray(direction, dtype=float)
        along = np.asarray(R_world_box, dtype=float).T @ d  # the direction in the box frame
        if self.is_cylinder:
            axial = min(1.0, abs(float(along[0])))
            return 0.5 * self.size[0] * axial + 0.5 * self.size[1] * math.sqrt(max(0.0, 1.0 - axial * axial))
        return float(self.half_extents @ np.abs(along))

    def lowest_offset(self, R_world_box: np.ndarray) -> float:
        """The object's lowest point below its centre when turned by ``R_world_box`` [m] (negative)."""
        return -self.extent_along(R_world_box, np.array([0.0, 0.0, -1.0]))

    def support_width(self, R_world_box: np.ndarray, direction: np.ndarray, upright_axis: int) -> float:
        """The base's extent along the horizontal unit ``direction`` (world) when ``upright_axis`` stands
        up [m]: a box's from its two other axes; a cylinder's end disc is its diameter."""
        if self.is_cylinder and upright_axis == 0:
            return self.size[1]
        R = np.asarray(R_world_box, dtype=float)
        d = np.asarray(direction, dtype=float)
        return float(2.0 * sum(self.half_extents[j] * abs(d @ R[:, j]) for j in range(3) if j != upright_axis))

    def describe(self) -> str:
        """The shape and size in words: "box 200 x 50 x 80 mm, 200 g", "cylinder 66 mm across, 101 mm long,
        349 g"; an offset centre of mass adds ", centre of mass at (15, 0, 0) mm"."""
        if self.is_cylinder:
            text = (f"cylinder {self.size[1] * 1e3:.0f} mm across, {self.size[0] * 1e3:.0f} mm long, "
                    f"{self.mass * 1e3:.0f} g")
        else:
            text = f"box {' x '.join(f'{s * 1e3:.0f}' for s in self.size)} mm, {self.mass * 1e3:.0f} g"
        if self.has_com_offset:
            text += f", centre of mass at {offset_mm(self.com_offset)} mm"
        return text

    @property
    def longest_axis(self) -> int:
        """Index (0, 1, 2 for x, y, z) of the box's longest edge: the axis that stands upright."""
        return int(np.argmax(self.size))

    def corners(self) -> np.ndarray:
        """The eight corners in the box frame [m], shape (8, 3); a cylinder's are its box's (they bound it)."""
        signs = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)], dtype=float)
        return signs * self.half_extents


def offset_mm(offset: tuple[float, ...] | list[float]) -> str:
    """An offset [m] (three lengths) in millimetres, for messages and pages: "(15, 0, 0)"."""
    return "(" + ", ".join(f"{float(c) * 1e3:g}" for c in offset) + ")"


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
