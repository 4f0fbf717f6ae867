"""The perception pipeline: overhead depth image -> point cloud -> box segment -> box estimate.

:func:`perceive_box` works on a :class:`~flipopt.sim.scene.CameraImage` (so it runs without
re-rendering); :func:`perceive` builds a scene, renders it once with the arm out of view and compares
the estimate with the truth.
"""

from __future__ import annotations

import math
from dataclasses import replace
from typing import TYPE_CHECKING, NamedTuple

import numpy as np

from flipopt.box import Box, BoxPose
from flipopt.errors import InvalidValueError, PerceptionError
from flipopt.grasp import GripperGeometry
from flipopt.perception.camera import pixel_pitch_at, unproject
from flipopt.perception.estimators import DEFAULT_ESTIMATORS, BoxEstimate, get_estimator, yaw_error
from flipopt.perception.segmentation import BoxSegment, SegmentationConfig, segment_box
from flipopt.robot.model import RobotModel
from flipopt.sim.scene import Scene, SimConfig
from flipopt.validation import random_seed

if TYPE_CHECKING:
    from flipopt.sim.scene import CameraImage

GRIP_CLEARANCE_M = 0.02
"""What a box's narrower side must leave of the gripper's stroke to be taken [m] (a clearance of
:data:`flipopt.grasp.CLEARANCE_M` on both sides)."""


def grip_width_limit(robot: RobotModel | None = None) -> float:
    """The widest box side the gripper can take [m]: its stroke less :data:`GRIP_CLEARANCE_M`
    (``robot``: a :class:`~flipopt.robot.model.RobotModel`; the default iiwa + WSG-50 if None)."""
    return GripperGeometry.of(robot or RobotModel()).stroke - GRIP_CLEARANCE_M


def segment_image(image: CameraImage, *, noise_sigma: float = 0.0, seed: int = 0, table_height: float = 0.0,
                  robot_base_xy: tuple[float, float] = (0.0, 0.0),
                  config: SegmentationConfig | None = None) -> BoxSegment:
    """The box's points in an overhead :class:`~flipopt.sim.scene.CameraImage` (world frame, [m]).

    Args:
        image: the overhead camera's rendering.
        noise_sigma: Gaussian depth noise added along each ray [m] (seeded by ``seed``).
        table_height: the table plane's z [m].
        robot_base_xy: the robot base axis's x, y [m, world].
        config: segmentation thresholds; None: :meth:`SegmentationConfig.for_noise` of ``noise_sigma``.

    Raises:
        PerceptionError: no box, several objects, or a box partly out of view.
    """
    config = config or SegmentationConfig.for_noise(noise_sigma)
    cloud = unproject(image, noise_sigma=noise_sigma, seed=seed)
    view = np.asarray(image.view, dtype=float)
    grid_angle = math.atan2(view[0, 1], view[0, 0])  # the camera's x axis (image columns) in the world
    segment = segment_box(cloud, table_height=table_height, pixel_pitch=pixel_pitch_at(image, table_height),
                          pixel_grid_angle=grid_angle, robot_base_xy=robot_base_xy, config=config)
    # the pitch at the measured top face (the one above is the table's)
    return replace(segment, pixel_pitch=pixel_pitch_at(image, segment.top_height))


def check_graspable(estimate: BoxEstimate, max_grip_width: float) -> None:
    """Raise :class:`PerceptionError` if the estimated footprint's short side exceeds ``max_grip_width`` [m]."""
    if estimate.width > max_grip_width:
        raise PerceptionError(
            f"the box seen at ({estimate.x:.3f}, {estimate.y:.3f}) m measures {estimate.length * 1e3:.0f} x "
            f"{estimate.width * 1e3:.0f} mm: both horizontal sides exceed the {max_grip_width * 1e3:.0f} mm the "
            "gripper can take (stroke less clearance); use a box with a side at most that wide")


def perceive_box(image: CameraImage, *, estimator: str | None = None, noise_sigma: float = 0.0, seed: int = 0,
                 table_height: float = 0.0, robot_base_xy: tuple[float, float] = (0.0, 0.0),
                 config: SegmentationConfig | None = None, max_grip_width: float | None = None,
                 shape: str = "box") -> BoxEstimate:
    """The box's planar pose from one overhead depth image.

    Args:
        image: a :class:`~flipopt.sim.scene.CameraImage` of the overhead camera (the arm out of view of
            the box, e.g. at the robot's perception posture (its description's ``perception_rad``)).
        estimator: a registered estimator's name (:data:`~flipopt.perception.estimators.ESTIMATORS`);
            None: the shape's default (:data:`~flipopt.perception.estimators.DEFAULT_ESTIMATORS`).
        noise_sigma: Gaussian depth noise added along each ray [m], seeded by ``seed``.
        table_height: the table plane's z [m].
        robot_base_xy: the robot base axis's x, y [m, world].
        config: segmentation thresholds (default: widened for ``noise_sigma``).
        max_grip_width: widest side the gripper can take [m]; None: :func:`grip_width_limit` of the
            default robot.
        shape: what lies on the table, ``"box"`` or ``"cylinder"`` (on its side).

    Returns:
        The :class:`~flipopt.perception.estimators.BoxEstimate` (world frame).

    Raises:
        PerceptionError: no box, several objects, a box partly out of view or too large for the gripper.
        UnknownNameError: no estimator of that name.
    """
    if shape not in DEFAULT_ESTIMATORS:
        raise InvalidValueError(f"shape must be one of {', '.join(DEFAULT_ESTIMATORS)}, got {shape!r}")
    function = get_estimator(DEFAULT_ESTIMATORS[shape] if estimator is None else estimator)
    segment = segment_image(image, noise_sigma=noise_sigma, seed=seed, table_height=table_height,
                            robot_base_xy=robot_base_xy, config=config)
    estimate = function(segment)
    check_graspable(estimate, grip_width_limit() if max_grip_width is None else max_grip_width)
    return estimate


def true_long_axis_yaw(box: Box, pose: BoxPose) -> float:
    """The yaw of ``box``'s long horizontal side at ``pose`` [rad] (the box's x or y axis)."""
    return pose.yaw if box.size[0] >= box.size[1] else pose.yaw + 0.5 * math.pi


def estimate_error(estimate: BoxEstimate, box: Box, pose: BoxPose) -> dict[str, float]:
    """``{"position_m": xy distance [m], "yaw_deg": long-axis angle error modulo pi [deg], in [0, 90]}``;
    a standing cylinder's estimate has no yaw: its ``yaw_deg`` is NaN."""
    yaw = math.nan if estimate.standing else math.degrees(yaw_error(estimate.yaw, true_long_axis_yaw(box, pose)))
    return {"position_m": float(math.hypot(estimate.x - pose.x, estimate.y - pose.y)), "yaw_deg": yaw}


class Perception(NamedTuple):
    """What :func:`perceive` returns: the estimate, the true pose and the error
    (:func:`estimate_error`)."""

    estimate: BoxEstimate
    truth: BoxPose
    error: dict[str, float]


def perceive(box: Box, pose: BoxPose, *, estimator: str | None = None, noise: float = 0.0, seed: int = 0,
             table_height: float = 0.0, sim_config: SimConfig | None = None, standing: bool = False,
             robot: RobotModel | None = None) -> Perception:
    """Place ``box`` at ``pose`` in a fresh :class:`~flipopt.sim.scene.Scene` with the arm at
    the robot's perception posture (its description's ``perception_rad``), render the overhead camera once and estimate.

    Args:
        box, pose: the box and where it rests [m, rad, world].
        standing: the object stands on its end face (box x up, :meth:`~flipopt.sim.scene.Scene.place_box`)
            instead of lying.
        estimator: a registered estimator's name; None: the default for the box's shape.
        noise: Gaussian depth noise along each ray [m], seeded by ``seed``.
        table_height: the table plane's z [m].
        sim_config: a :class:`~flipopt.sim.scene.SimConfig` (its ``overhead`` camera is used); None: the default.
        robot: the robot in the cell (at its perception posture); None: flipopt's iiwa 14 + WSG-50.
    """
    SegmentationConfig.for_noise(noise, "noise")  # refuse unusable noise before building the scene
    random_seed(seed)
    with Scene(box, robot=robot, config=sim_config or SimConfig(), table_height=table_height) as scene:
        scene.reset_arm(scene.robot.description.perception_q)
        scene.place_box(pose, standing=standing)
        image = scene.render()
        base_xy = tuple(np.asarray(scene.robot.T_world_base)[:2, 3])
    estimate = perceive_box(image, estimator=estimator, noise_sigma=noise, seed=seed, table_height=table_height,
                            robot_base_xy=base_xy, shape=box.shape)
    return Perception(estimate, pose, estimate_error(estimate, box, pose))
