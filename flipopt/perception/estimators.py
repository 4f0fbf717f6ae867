"""Estimators of the box's planar pose from its top-face points.

Every estimator takes a :class:`~flipopt.perception.segmentation.BoxSegment` and returns a
:class:`BoxEstimate`; they are registered by name (:data:`ESTIMATORS`, :func:`get_estimator`,
:func:`register_estimator`). Frames: world, z up; yaw about world z from world x to the box's long
horizontal axis [rad], reported in [-pi/2, pi/2) because a box looks the same turned by pi.

- ``corners``: the paper's method (Sec. IV.A) as written, kept as the baseline.
- ``min-area-rect`` (the default): the minimum-area rectangle around the convex hull of the top
  face's points, widened by the sampling bias of the pixel grid.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from collections.abc import Callable

import numpy as np

from flipopt.box import Box, BoxPose
from flipopt.errors import InvalidValueError, PerceptionError, UnknownNameError
from flipopt.perception.segmentation import BoxSegment

MIN_TOP_POINTS = 8
"""Fewest top-face points an estimator accepts [-]."""


@dataclass(frozen=True)
class BoxEstimate:
    """Where the box is, as seen from above.

    Attributes:
        x, y: centre of the top face [m, world].
        yaw: direction of the long horizontal side from world x about world z [rad], in [-pi/2, pi/2).
        top_height: height of the top face [m, world z].
        length, width: the footprint's long and short side [m].
        n_points: number of top-face points used [-].
        estimator: the estimator's name.
    """

    x: float
    y: float
    yaw: float
    top_height: float
    length: float
    width: float
    n_points: int
    estimator: str

    def __post_init__(self) -> None:
        for name in ("x", "y", "yaw", "top_height", "length", "width"):
            value = getattr(self, name)
            if not math.isfinite(value):
                raise InvalidValueError(f"BoxEstimate.{name} must be finite, got {value!r}")
            object.__setattr__(self, name, float(value))
        object.__setattr__(self, "yaw", wrap_half_turn(self.yaw))
        if self.length < self.width:
            raise InvalidValueError(f"BoxEstimate: length ({self.length} m) must be the long side, width "
                                    f"({self.width} m) the short one")

    @property
    def footprint(self) -> tuple[float, float]:
        """(long, short) side of the footprint [m]."""
        return (self.length, self.width)

    def pose_for(self, box: Box) -> BoxPose:
        """The :class:`~flipopt.box.BoxPose` of ``box`` (whose x or y is the long horizontal side) that
        this estimate describes; its yaw is that of the box's x axis, one of the two pi-apart choices."""
        yaw = self.yaw if box.size[0] >= box.size[1] else self.yaw - 0.5 * math.pi
        return BoxPose(self.x, self.y, yaw)

    def summary(self) -> str:
        """One line: centre [m], yaw [deg], top [m], footprint [mm], points."""
        return (f"{self.estimator}: centre ({self.x:.4f}, {self.y:.4f}) m, yaw {math.degrees(self.yaw):.2f} deg, "
                f"top {self.top_height:.4f} m, footprint {self.length * 1e3:.1f} x {self.width * 1e3:.1f} mm, "
                f"{self.n_points} points")


def wrap_half_turn(angle: float) -> float:
    """``angle`` [rad] modulo pi, in [-pi/2, pi/2)."""
    return float((angle + 0.5 * math.pi) % math.pi - 0.5 * math.pi)


def yaw_error(a: float, b: float) -> float:
    """The angle between two axes (yaws modulo pi) [rad], in [0, pi/2]."""
    return abs(wrap_half_turn(a - b))


Estimator = Callable[[BoxSegment], BoxEstimate]
"""An estimator: the box's segment in, its estimate out."""

ESTIMATORS: dict[str, Estimator] = {}
"""The registered estimators by name."""

DEFAULT_ESTIMATOR = "min-area-rect"
"""The estimator :func:`flipopt.perception.perceive_box` uses unless told otherwise."""


def register_estimator(name: str) -> Callable[[Estimator], Estimator]:
    """Decorator: register an estimator under ``name`` (a name may be registered once)."""

    def add(function: Estimator) -> Estimator:
        if name in ESTIMATORS:
            raise InvalidValueError(f"an estimator named {name!r} is registered already")
        ESTIMATORS[name] = function
        return function

    return add


def get_estimator(name: str) -> Estimator:
    """The estimator registered as ``name``.

    Raises:
        UnknownNameError: no such estimator (the message lists those that exist).
    """
    try:
        return ESTIMATORS[name]
    except KeyError:
        raise UnknownNameError("estimator", name, sorted(ESTIMATORS)) from None


def _top_xy(segment: BoxSegment) -> np.ndarray:
    xy = segment.top.points[:, :2]
    if len(xy) < MIN_TOP_POINTS:
        raise PerceptionError(
            f"only {len(xy)} top-face points (at least {MIN_TOP_POINTS} needed): the box is too small for the "
            f"camera's {segment.pixel_pitch * 1e3:.1f} mm pixels; use a finer camera or a larger box")
    return xy


@register_estimator("corners")
def corners_estimator(segment: BoxSegment) -> BoxEstimate:
    """The paper's method (Sec. IV.A): the four "corners" are the top-face points of minimum and
    maximum x and y; the centre is their mean; the long side is the longest of the pairwise distances
    between corners that are not diagonals (min x with max x and min y with max y are the diagonals);
    the yaw is the arctangent of its slope.

    (Taking "the two largest distances are the diagonals" instead fails on boxes a little turned: the
    pixel grid clips the corners, and a sampled diagonal can come out shorter than a long side.)

    It breaks where the paper says it does (Sec. VI.A): with a side along a world axis, a whole edge of
    points ties for the extreme and the "corners" are arbitrary points of that edge.
    """
    xy = _top_xy(segment)
    corners = xy[[np.argmin(xy[:, 0]), np.argmin(xy[:, 1]), np.argmax(xy[:, 0]), np.argmax(xy[:, 1])]]
    centre = corners.mean(axis=0)
    # around the rectangle: min x, min y, max x, max y; neighbours are sides, opposites diagonals
    sides = [(0, 1), (1, 2), (2, 3), (3, 0)]
    lengths = np.array([np.linalg.norm(corners[i] - corners[j]) for i, j in sides])
    k = int(np.argmax(lengths))
    i, j = sides[k]
    dx, dy = corners[j] - corners[i]
    yaw = math.atan(dy / dx) if dx != 0 else -0.5 * math.pi
    length = float(lengths[k])
    short = float(max(lengths[(k + 1) % 4], lengths[(k + 3) % 4]))
    return BoxEstimate(centre[0], centre[1], yaw, segment.top_height, max(length, short), min(length, short),
                       len(xy), "corners")


def min_area_rectangle(xy: np.ndarray) -> tuple[np.ndarray, float, float, float]:
    """The smallest-area rectangle enclosing the points ``xy`` (N, 2) [m]: rotating calipers over the
    edges of their convex hull (the optimal rectangle has a side along a hull edge).

    Returns:
        (centre (2,), angle of its first side [rad], first side's length, second side's length) [m].
    """
    from scipy.spatial import ConvexHull, QhullError

    try:
        hull = xy[ConvexHull(xy).vertices]
    except QhullError as exc:
        raise PerceptionError(
            f"the top face's {len(xy)} points are collinear or too few for a rectangle: the box is thinner than "
            "the camera's pixels; use a finer camera") from exc
    edges = np.roll(hull, -1, axis=0) - hull
    angles = np.unique(np.mod(np.arctan2(edges[:, 1], edges[:, 0]), 0.5 * math.pi))
    c, s = np.cos(angles), np.sin(angles)
    # hull in each candidate frame: u along the edge, v across it
    u = hull[:, 0, None] * c + hull[:, 1, None] * s
    v = -hull[:, 0, None] * s + hull[:, 1, None] * c
    extent_u, extent_v = u.max(axis=0) - u.min(axis=0), v.max(axis=0) - v.min(axis=0)
    k = int(np.argmin(extent_u * extent_v))
    mid_u, mid_v = 0.5 * (u[:, k].max() + u[:, k].min()), 0.5 * (v[:, k].max() + v[:, k].min())
    centre = np.array([mid_u * c[k] - mid_v * s[k], mid_u * s[k] + mid_v * c[k]])
    return centre, float(angles[k]), float(extent_u[k]), float(extent_v[k])


def sampling_bias(pitch: float, edge_length: float, edge_angle: float) -> float:
    """How far inside the true edge the hull of the pixel samples lies, on average [m]: the half-pixel
    bias of a side of length ``edge_length`` [m] at ``edge_angle`` [rad] to the pixel grid of pitch
    ``pitch`` [m].

    An edge along a grid axis keeps all its row's samples at one distance from it, uniform in
    [0, pitch): half a pitch on average. A slanted edge crosses ``k = edge_length |sin a| / pitch``
    grid rows (``a``: its angle to the nearest grid axis) and the hull passes through the outermost
    samples, whose phases spread out: the gap shrinks to zero at about one row crossed. Modelled as
    ``pitch / 2 * max(0, 1 - k)``; measured residuals are in ``docs/perception.md``.
    """
    a = abs(wrap_half_turn(edge_angle))
    a = min(a, 0.5 * math.pi - a)  # angle to the nearest grid axis, in [0, pi/4]
    rows_crossed = edge_length * math.sin(a) / pitch
    return 0.5 * pitch * max(0.0, 1.0 - rows_crossed)


@register_estimator("min-area-rect")
def min_area_rect_estimator(segment: BoxSegment) -> BoxEstimate:
    """The minimum-area rectangle around the top face's points (:func:`min_area_rectangle`); the yaw is
    its long side's, the centre its centre. The footprint's sides are widened by the pixel grid's
    sampling bias (:func:`sampling_bias`), which matters for sides along (or nearly along) the grid."""
    xy = _top_xy(segment)
    centre, angle, side_a, side_b = min_area_rectangle(xy)
    relative = angle - segment.pixel_grid_angle
    # side_a is measured across the two edges of length side_b, and the other way round
    side_a += 2 * sampling_bias(segment.pixel_pitch, side_b, relative + 0.5 * math.pi)
    side_b += 2 * sampling_bias(segment.pixel_pitch, side_a, relative)
    yaw = angle if side_a >= side_b else angle + 0.5 * math.pi
    return BoxEstimate(centre[0], centre[1], yaw, segment.top_height, max(side_a, side_b), min(side_a, side_b),
                       len(xy), "min-area-rect")
