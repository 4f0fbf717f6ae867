"""Estimators of the box's planar pose from its top-face points.

Every estimator takes a :class:`~flipopt.perception.segmentation.BoxSegment` and returns a
:class:`BoxEstimate`; they are registered by name (:data:`ESTIMATORS`, :func:`get_estimator`,
:func:`register_estimator`). Frames: world, z up; yaw about world z from world x to the box's long
horizontal axis [rad], reported in [-pi/2, pi/2) because a box looks the same turned by pi.

- ``corners``: the paper's method (Sec. IV.A) as written, kept as the baseline.
- ``min-area-rect`` (the default for boxes): the minimum-area rectangle around the convex hull of the
  top face's points, widened by the sampling bias of the pixel grid.
- ``cylinder`` (the default for cylinders): lying on its side, the axis's direction and the centre
  along it from the silhouette (every point of the object, not only its top), the centre across it
  from a cylinder fitted to its curved side; standing on an end (a flat, round top), the end disc's
  centre (``standing-cylinder``; the yaw is then undefined).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from collections.abc import Callable

import numpy as np

from flipopt.box import Box, BoxPose
from flipopt.errors import InvalidValueError, PerceptionError, StandingObjectError, UnknownNameError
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
        standing: a cylinder standing on an end face: ``x``, ``y`` are its axis's, ``length`` and
            ``width`` its diameter, ``top_height`` the top disc's; it has no yaw (reported as 0). A
            cylinder's two ends are alike, so which one is up does not matter.
    """

    x: float
    y: float
    yaw: float
    top_height: float
    length: float
    width: float
    n_points: int
    estimator: str
    standing: bool = False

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
        this estimate describes; its yaw is that of the box's x axis, one of the two pi-apart choices.

        Raises:
            StandingObjectError: the estimate is of a cylinder standing on an end (nothing to flip).
        """
        if self.standing:
            raise StandingObjectError(self.x, self.y, self.top_height)
        yaw = self.yaw if box.size[0] >= box.size[1] else self.yaw - 0.5 * math.pi
        return BoxPose(self.x, self.y, yaw)

    def summary(self) -> str:
        """One line: centre [m], yaw [deg], top [m], footprint [mm], points."""
        if self.standing:
            return (f"{self.estimator}: standing on an end, axis at ({self.x:.4f}, {self.y:.4f}) m, top "
                    f"{self.top_height:.4f} m, diameter {self.length * 1e3:.1f} mm, {self.n_points} points")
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
"""The estimator :func:`flipopt.perception.perceive_box` uses for a box unless told otherwise."""

DEFAULT_ESTIMATORS = {"box": DEFAULT_ESTIMATOR, "cylinder": "cylinder"}
"""The default estimator of each shape (:data:`flipopt.box.SHAPES`)."""


ESTIMATOR_SHAPES: dict[str, str] = {}
"""The shape each registered estimator sees (``"box"`` or ``"cylinder"``), by name."""


def register_estimator(name: str, shape: str = "box") -> Callable[[Estimator], Estimator]:
    """Decorator: register an estimator of objects of ``shape`` under ``name`` (a name may be registered once)."""

    def add(function: Estimator) -> Estimator:
        if name in ESTIMATORS:
            raise InvalidValueError(f"an estimator named {name!r} is registered already")
        ESTIMATORS[name] = function
        ESTIMATOR_SHAPES[name] = shape
        return function

    return add


def estimators_for(shape: str) -> tuple[str, ...]:
    """The names of the registered estimators of objects of ``shape``, sorted."""
    return tuple(sorted(name for name, seen in ESTIMATOR_SHAPES.items() if seen == shape))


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


def widened_rectangle(xy: np.ndarray, segment: BoxSegment) -> tuple[np.ndarray, float, float, float]:
    """:func:`min_area_rectangle` of ``xy`` [m] with both sides widened by the pixel grid's sampling bias
    (:func:`sampling_bias`, the grid of ``segment``): (centre, angle, side_a, side_b) as there."""
    centre, angle, side_a, side_b = min_area_rectangle(xy)
    relative = angle - segment.pixel_grid_angle
    # side_a is measured across the two edges of length side_b, and the other way round
    widened_a = side_a + 2 * sampling_bias(segment.pixel_pitch, side_b, relative + 0.5 * math.pi)
    widened_b = side_b + 2 * sampling_bias(segment.pixel_pitch, widened_a, relative)
    return centre, angle, widened_a, widened_b


@register_estimator("min-area-rect")
def min_area_rect_estimator(segment: BoxSegment) -> BoxEstimate:
    """The minimum-area rectangle around the top face's points (:func:`min_area_rectangle`); the yaw is
    its long side's, the centre its centre. The footprint's sides are widened by the pixel grid's
    sampling bias (:func:`sampling_bias`), which matters for sides along (or nearly along) the grid."""
    xy = _top_xy(segment)
    centre, angle, side_a, side_b = widened_rectangle(xy, segment)
    yaw = angle if side_a >= side_b else angle + 0.5 * math.pi
    return BoxEstimate(centre[0], centre[1], yaw, segment.top_height, max(side_a, side_b), min(side_a, side_b),
                       len(xy), "min-area-rect")


CYLINDER_END_MARGIN_M = 0.006
"""Points this close to either end of a cylinder's silhouette are left out of its surface fit [m]:
the end face nearer the camera is in view, and it is not on the curved side."""

CURVED_TOP_SHARE = 0.8
"""A cylinder's top layer (the ridge, 2 sqrt(2 r band) wide) must span less than this share of its
silhouette's width [-]; a box's flat top spans all of it."""

ROUND_FOOTPRINT_RATIO = 1.15
"""A flat-topped object seen as a cylinder stands on an end when its silhouette's long side is at most
this many times its short side [-] (a disc's are equal; the lying can's are 1.5)."""

DISC_REACH_MAX = 1.18
"""A standing cylinder's farthest top point lies at most this many half-widths of its footprint from
the top's centroid [-]: a disc's rim lies at 1, a square top's corners at sqrt(2). Measured over 30
poses each with 1 mm of noise: 0.97-1.10 for 50 and 66 mm discs, 1.26-1.41 for 50 and 60 mm squares."""

CYLINDER_FIT_SCALE_M = 0.002
"""The residual beyond which the cylinder fit's soft-L1 loss counts a point as an outlier [m]."""


@register_estimator("cylinder", shape="cylinder")
def cylinder_estimator(segment: BoxSegment) -> BoxEstimate:
    """A cylinder lying on its side, its axis horizontal at its radius above the table.

    The silhouette (the minimum-area rectangle around all of the object's points, widened by the pixel
    grid's bias) gives a first axis direction and the centre along the axis. Then the curved side's
    points (the silhouette's ends left out, :data:`CYLINDER_END_MARGIN_M`) are fitted with a cylinder
    whose axis lies at its radius above the table: least squares in the axis's direction, its offset
    across the silhouette and the radius (SciPy's ``least_squares``, a soft-L1 loss). Every point of
    the curved top then counts, not only the silhouette's few outermost: across 30 poses with 1 mm of
    depth noise the yaw's p95 error was 0.45 deg against 1.3 deg from the silhouette alone. The
    silhouette alone is also biased across the axis: the far side's equator faces away from an oblique
    ray, so the silhouette there stops short by r (1 - cos a) at a ray a off vertical.
    """
    from scipy.optimize import least_squares

    points = segment.cloud.points
    xy = points[:, :2]
    if len(xy) < MIN_TOP_POINTS:
        raise PerceptionError(
            f"only {len(xy)} points of the cylinder (at least {MIN_TOP_POINTS} needed): it is too small for the "
            f"camera's {segment.pixel_pitch * 1e3:.1f} mm pixels; use a finer camera or a larger object")
    centre, angle, side_a, side_b = widened_rectangle(xy, segment)
    yaw0 = angle if side_a >= side_b else angle + 0.5 * math.pi
    length = max(side_a, side_b)
    axis0 = np.array([math.cos(yaw0), math.sin(yaw0)])
    across0 = np.array([-axis0[1], axis0[0]])
    top_across = (segment.top.points[:, :2] - centre) @ across0
    top_width = float(np.ptp(np.percentile(top_across, [2, 98]))) if len(top_across) else 0.0
    if top_width > CURVED_TOP_SHARE * min(side_a, side_b):
        if max(side_a, side_b) <= ROUND_FOOTPRINT_RATIO * min(side_a, side_b):
            return standing_cylinder_estimator(segment)
        raise PerceptionError(
            f"the object seen at ({centre[0]:.3f}, {centre[1]:.3f}) m has a flat top {top_width * 1e3:.0f} mm across "
            f"of its {min(side_a, side_b) * 1e3:.0f} mm and a {side_a * 1e3:.0f} x {side_b * 1e3:.0f} mm footprint: "
            "it is neither a cylinder lying on its curved side nor one standing on an end (a box?); give the object's "
            "true shape")
    side = points[np.abs((xy - centre) @ axis0) < 0.5 * length - CYLINDER_END_MARGIN_M]
    if len(side) < MIN_TOP_POINTS:
        raise PerceptionError(
            f"only {len(side)} points on the cylinder's curved side (at least {MIN_TOP_POINTS} needed): it is too "
            "short for the camera's pixels; use a finer camera or a longer object")

    def residual(x: np.ndarray) -> np.ndarray:
        offset, yaw, radius = x
        direction = np.array([math.cos(yaw), math.sin(yaw), 0.0])
        origin = np.array([*(centre + offset * across0), segment.table_height + radius])
        relative_points = side - origin
        across_axis = relative_points - np.outer(relative_points @ direction, direction)
        return np.linalg.norm(across_axis, axis=1) - radius

    radius0 = 0.5 * (segment.top_height - segment.table_height)
    fit = least_squares(residual, np.array([0.0, yaw0, radius0]), loss="soft_l1", f_scale=CYLINDER_FIT_SCALE_M)
    offset, yaw, radius = (float(v) for v in fit.x)
    if not (fit.success and 0 < radius and abs(offset) < side_b and yaw_error(yaw, yaw0) < math.radians(10)):
        raise PerceptionError(
            f"the cylinder seen at ({centre[0]:.3f}, {centre[1]:.3f}) m does not fit a cylinder lying on its side "
            f"(fit: {fit.message}; radius {radius * 1e3:.1f} mm, {offset * 1e3:.1f} mm across and "
            f"{math.degrees(yaw_error(yaw, yaw0)):.1f} deg from its silhouette); is it lying on its curved side?")
    axis = np.array([math.cos(yaw), math.sin(yaw)])
    on_axis = centre + offset * across0
    centre = on_axis + float((centre - on_axis) @ axis) * axis  # the silhouette's centre, moved onto the axis
    diameter = 2.0 * radius
    return BoxEstimate(centre[0], centre[1], yaw, segment.top_height, max(length, diameter), min(length, diameter),
                       len(xy), "cylinder")


@register_estimator("standing-cylinder", shape="cylinder")
def standing_cylinder_estimator(segment: BoxSegment) -> BoxEstimate:
    """A cylinder standing on an end face: the top disc's points give its axis (their centroid: the disc
    is seen whole from above and its points are spread evenly over it, so the pixel grid biases the
    centroid by far less than a pixel) and its diameter (the minimum-area rectangle around them, widened
    by the pixel grid's bias, its two sides averaged). Its yaw is undefined (reported 0, ``standing``)."""
    top = segment.top.points[:, :2]
    if len(top) < MIN_TOP_POINTS:
        raise PerceptionError(
            f"only {len(top)} points on the standing cylinder's top (at least {MIN_TOP_POINTS} needed): it is too "
            f"small for the camera's {segment.pixel_pitch * 1e3:.1f} mm pixels; use a finer camera or a larger object")
    _, _, side_a, side_b = widened_rectangle(top, segment)
    x, y = top.mean(axis=0)
    diameter = 0.5 * (side_a + side_b)
    reach = float(np.linalg.norm(top - (x, y), axis=1).max()) / (0.5 * diameter)
    if max(side_a, side_b) > ROUND_FOOTPRINT_RATIO * min(side_a, side_b) or reach > DISC_REACH_MAX:
        raise PerceptionError(
            f"the top seen at ({x:.3f}, {y:.3f}) m is {side_a * 1e3:.0f} x {side_b * 1e3:.0f} mm with points "
            f"{reach:.2f} half-widths from its centre (a disc's rim lies at 1, a square's corners at 1.41): it is not "
            "round, so not a cylinder standing on an end; give the object's true shape or the estimator for how it "
            "lies")
    return BoxEstimate(x, y, 0.0, segment.top_height, diameter, diameter, len(top), "standing-cylinder",
                       standing=True)
