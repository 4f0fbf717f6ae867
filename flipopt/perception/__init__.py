"""Perception: from the overhead depth camera to the box's pose on the table.

Pipeline (one module each): :mod:`~flipopt.perception.camera` (depth buffer -> world point cloud),
:mod:`~flipopt.perception.segmentation` (remove table and robot, find the one box and its top face),
:mod:`~flipopt.perception.estimators` (top face -> :class:`BoxEstimate`, by name) and
:mod:`~flipopt.perception.pipeline` (:func:`perceive_box` on an image, :func:`perceive` on a scene).
See ``docs/perception.md``.
"""

from flipopt.perception.camera import PointCloud, metric_depth, pixel_pitch_at, project, unproject
from flipopt.errors import PerceptionError
from flipopt.perception.estimators import (
    DEFAULT_ESTIMATOR,
    ESTIMATORS,
    BoxEstimate,
    get_estimator,
    min_area_rectangle,
    register_estimator,
    wrap_half_turn,
    yaw_error,
)
from flipopt.perception.pipeline import (
    Perception,
    estimate_error,
    grip_width_limit,
    perceive,
    perceive_box,
    segment_image,
)
from flipopt.perception.segmentation import BoxSegment, SegmentationConfig, segment_box

__all__ = [
    "DEFAULT_ESTIMATOR", "ESTIMATORS", "BoxEstimate", "BoxSegment", "Perception", "PerceptionError", "PointCloud",
    "SegmentationConfig", "estimate_error", "get_estimator", "grip_width_limit", "metric_depth",
    "min_area_rectangle", "perceive", "perceive_box", "pixel_pitch_at", "project", "register_estimator",
    "segment_box", "segment_image", "unproject", "wrap_half_turn", "yaw_error",
]
