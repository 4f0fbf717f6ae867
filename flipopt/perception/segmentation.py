"""Which points of the overhead cloud are the box: remove the table and the robot, label what is left.

World frame, z up; the table plane at ``table_height`` [m]; the robot's base axis is the vertical
line through ``robot_base_xy`` [m]. What remains after the table (points within
``table_tolerance_m`` of its plane) and the robot (points higher than ``max_object_height_m`` above
the table, and points within ``robot_radius_m`` of the base axis) are removed is labelled into
8-connected components in the image; components smaller than ``min_pixels`` are depth noise. Exactly
one component must remain: the box. Its top face is the horizontal layer of its points around the
densest height (the visible side faces spread over all heights below it).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from flipopt.errors import InvalidValueError, PerceptionError
from flipopt.perception.camera import PointCloud


TABLE_SIGMAS = 5.0
"""With depth noise, points within this many noise sigmas of the table plane are the table."""

TOP_SIGMAS = 3.0
"""With depth noise, the top-face layer is at least this many noise sigmas thick (half-width)."""


@dataclass(frozen=True)
class SegmentationConfig:
    """Thresholds of the segmentation.

    Attributes:
        table_tolerance_m: points at most this far above (or below) the table plane are the table [m].
        max_object_height_m: points higher than this above the table are the robot [m]; boxes' tops
            must lie below it.
        robot_radius_m: points within this horizontal distance of the robot's base axis are the robot [m].
        min_pixels: components with fewer pixels are noise and ignored [px].
        top_band_m: half-width of the top-face layer around the top's height [m].
    """

    table_tolerance_m: float = 0.005
    max_object_height_m: float = 0.2
    robot_radius_m: float = 0.2
    min_pixels: int = 30
    top_band_m: float = 0.002

    def __post_init__(self) -> None:
        for name in ("table_tolerance_m", "max_object_height_m", "robot_radius_m", "top_band_m"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise InvalidValueError(f"SegmentationConfig.{name} must be a positive length [m], got {value!r}")
        if self.max_object_height_m <= self.table_tolerance_m:
            raise InvalidValueError(
                f"SegmentationConfig.max_object_height_m ({self.max_object_height_m} m) must exceed "
                f"table_tolerance_m ({self.table_tolerance_m} m)")
        if self.min_pixels < 1:
            raise InvalidValueError(f"SegmentationConfig.min_pixels must be at least 1, got {self.min_pixels!r}")

    @classmethod
    def for_noise(cls, noise_sigma: float, name: str = "noise_sigma", **overrides: Any) -> SegmentationConfig:
        """Thresholds widened for Gaussian depth noise of ``noise_sigma`` [m]: the table tolerance to
        at least TABLE_SIGMAS sigma, the top band to at least TOP_SIGMAS sigma.

        Raises:
            InvalidValueError: naming ``name``, for a negative or non-finite noise, or one so large that
                the widened table tolerance reaches ``max_object_height_m`` (nothing is left between
                the table and the robot).
        """
        base = cls(**overrides)
        if not (math.isfinite(noise_sigma) and noise_sigma >= 0):
            raise InvalidValueError(f"{name} must be a non-negative depth noise [m], got {noise_sigma!r}")
        largest = base.max_object_height_m / TABLE_SIGMAS
        if noise_sigma >= largest:
            raise InvalidValueError(
                f"{name} = {noise_sigma!r} m is too much depth noise to segment: the table tolerance widens to "
                f"{TABLE_SIGMAS:g} sigma ({TABLE_SIGMAS * noise_sigma:.3g} m), which must stay below the "
                f"{base.max_object_height_m:g} m above which points are the robot; use a noise below {largest:g} m")
        return cls(**{**base.__dict__,
                      "table_tolerance_m": max(base.table_tolerance_m, TABLE_SIGMAS * noise_sigma),
                      "top_band_m": max(base.top_band_m, TOP_SIGMAS * noise_sigma)})


@dataclass(frozen=True, eq=False)
class BoxSegment:
    """The box's points in one image.

    Attributes:
        cloud: all points of the box's component (top face and visible sides) [m, world].
        top: the top-face points [m, world].
        top_height: height of the top face [m, world z].
        table_height: the table plane's height [m, world z].
        pixel_pitch: side of one pixel's footprint on the top face [m] (the sampling step of ``top``).
        pixel_grid_angle: direction of the image's columns axis on the table, from world x [rad]
            (the pixel grid's orientation; 0 or pi/2 for a camera whose image axes lie along world axes).
    """

    cloud: PointCloud
    top: PointCloud
    top_height: float
    table_height: float
    pixel_pitch: float
    pixel_grid_angle: float = 0.0


def segment_box(cloud: PointCloud, *, table_height: float = 0.0, pixel_pitch: float,
                pixel_grid_angle: float = 0.0, robot_base_xy: tuple[float, float] = (0.0, 0.0),
                config: SegmentationConfig = SegmentationConfig()) -> BoxSegment:
    """The one box in ``cloud`` (world frame) and its top face.

    Args:
        cloud: the overhead camera's points [m, world].
        table_height: the table plane's z [m].
        pixel_pitch: side of one pixel's footprint near the box's top [m]
            (:func:`flipopt.perception.camera.pixel_pitch_at`).
        pixel_grid_angle: the pixel grid's direction on the table [rad] (:attr:`BoxSegment.pixel_grid_angle`).
        robot_base_xy: where the robot's base axis meets the table [m, world].
        config: thresholds.

    Raises:
        PerceptionError: no object is left after removing table and robot ("no box in view"), more than
            one is ("two objects"), or the box touches the image's border (partly out of view).
    """
    from scipy import ndimage

    p = cloud.points
    height = p[:, 2] - table_height
    radius = np.hypot(p[:, 0] - robot_base_xy[0], p[:, 1] - robot_base_xy[1])
    keep = (height > config.table_tolerance_m) & (height <= config.max_object_height_m) & (
        radius > config.robot_radius_m)
    candidates = cloud.select(keep)
    mask = candidates.pixel_mask()
    labels, _ = ndimage.label(mask, structure=np.ones((3, 3), dtype=int))
    point_labels = labels[candidates.pixels[:, 0], candidates.pixels[:, 1]]
    sizes = np.bincount(point_labels, minlength=1)
    sizes[0] = 0
    objects = [int(i) for i in np.nonzero(sizes >= config.min_pixels)[0]]
    if not objects:
        raise PerceptionError(
            f"no box in view: after removing the table (within {config.table_tolerance_m * 1e3:.1f} mm of "
            f"z = {table_height} m) and the robot (above {config.max_object_height_m} m or within "
            f"{config.robot_radius_m} m of its base axis), no group of at least {config.min_pixels} pixels is left; "
            "place the box in the camera's view, farther than robot_radius_m from the base, or lower the "
            "thresholds")
    if len(objects) > 1:
        described = ", ".join(
            f"{sizes[i]} px at ({candidates.points[point_labels == i, 0].mean():.3f}, "
            f"{candidates.points[point_labels == i, 1].mean():.3f}) m" for i in objects)
        raise PerceptionError(
            f"two objects or more in view ({len(objects)}: {described}); the perception expects exactly one "
            "box on the table: remove the others")
    box = candidates.select(point_labels == objects[0])
    rows, cols = box.pixels[:, 0], box.pixels[:, 1]
    h, w = cloud.image_shape
    if rows.min() == 0 or cols.min() == 0 or rows.max() == h - 1 or cols.max() == w - 1:
        raise PerceptionError(
            f"the box touches the image's border (around ({box.points[:, 0].mean():.3f}, "
            f"{box.points[:, 1].mean():.3f}) m): it is partly out of view; place it nearer the camera's axis")
    top_height = _top_level(box.points[:, 2], config.top_band_m)
    top = box.select(np.abs(box.points[:, 2] - top_height) <= config.top_band_m)
    return BoxSegment(box, top, top_height, float(table_height), float(pixel_pitch), float(pixel_grid_angle))


def _top_level(z: np.ndarray, band: float) -> float:
    """The height of the densest horizontal layer (half-width ``band`` [m]) of ``z`` [m], the highest
    such layer on a tie, refined to the median of its points."""
    z_sorted = np.sort(z)
    counts = np.searchsorted(z_sorted, z_sorted + band, side="right") - np.searchsorted(
        z_sorted, z_sorted - band, side="left")
    best = np.flatnonzero(counts == counts.max())[-1]
    level = z_sorted[best]
    layer = z_sorted[np.abs(z_sorted - level) <= band]
    return float(np.median(layer))
