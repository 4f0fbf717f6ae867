"""Segmentation: the robot and table are removed; no box, two objects, a box out of view or too
large for the gripper raise PerceptionError saying so."""

import math

import numpy as np
import pytest

from flipopt.box import Box, BoxPose
from flipopt.errors import InvalidValueError, UnknownNameError
from flipopt.perception import (
    PerceptionError, SegmentationConfig, grip_width_limit, perceive, perceive_box, segment_image,
)
from flipopt.sim.scene import Scene


def test_robot_and_table_are_removed(scene):
    scene.place_box(BoxPose(0.6, 0.2, 0.7))
    segment = segment_image(scene.render(), noise_sigma=0.001, seed=1)
    p = segment.cloud.points
    assert np.all(np.hypot(p[:, 0], p[:, 1]) > 0.2)
    assert np.all((p[:, 2] > 0.004) & (p[:, 2] < 0.2))
    assert segment.top_height == pytest.approx(0.08, abs=5e-4)
    assert len(segment.top) > 500 and len(segment.cloud) > len(segment.top)  # sides seen too


def test_empty_table_has_no_box(scene):
    scene.place_box(BoxPose(0.6, 0.0, 0.0))
    scene.pb.resetBasePositionAndOrientation(scene.box_id, (0, 0, -5), (0, 0, 0, 1), physicsClientId=scene.client)
    with pytest.raises(PerceptionError, match="no box in view"):
        perceive_box(scene.render(), noise_sigma=0.001)


def test_two_objects_are_refused(scene):
    scene.place_box(BoxPose(0.6, 0.3, 0.2))
    pb, c = scene.pb, scene.client
    shape = pb.createCollisionShape(pb.GEOM_BOX, halfExtents=(0.04, 0.04, 0.03), physicsClientId=c)
    other = pb.createMultiBody(0, shape, basePosition=(0.5, -0.4, 0.03), physicsClientId=c)
    try:
        with pytest.raises(PerceptionError, match="two objects") as info:
            perceive_box(scene.render())
        assert "remove the others" in str(info.value)
    finally:
        pb.removeBody(other, physicsClientId=c)


def test_box_too_large_for_the_gripper():
    with pytest.raises(PerceptionError, match=r"300 x 200 mm.*90 mm") as info:
        perceive(Box(size=(0.3, 0.2, 0.08)), BoxPose(0.6, 0.0, 0.3))
    assert "gripper" in str(info.value)
    assert grip_width_limit() == pytest.approx(0.09)


def test_box_partly_out_of_view():
    with Scene(Box()) as s:
        s.reset_arm(s.robot.description.perception_q)
        s.place_box(BoxPose(1.04, 0.0, 0.3))  # the image ends at x = 1.75 tan(31 deg) = 1.05 m
        with pytest.raises(PerceptionError, match="out of view"):
            perceive_box(s.render())


def test_unknown_estimator_lists_the_known(scene):
    scene.place_box(BoxPose(0.6, 0.0, 0.3))
    with pytest.raises(UnknownNameError, match="corners, cylinder, min-area-rect"):
        perceive_box(scene.render(), estimator="ransac")


def test_config_validation_and_noise_widening():
    with pytest.raises(InvalidValueError, match="table_tolerance_m"):
        SegmentationConfig(table_tolerance_m=-1.0)
    with pytest.raises(InvalidValueError, match="min_pixels"):
        SegmentationConfig(min_pixels=0)
    widened = SegmentationConfig.for_noise(0.003)
    assert widened.table_tolerance_m == pytest.approx(0.015) and widened.top_band_m == pytest.approx(0.009)
    assert SegmentationConfig.for_noise(0.0) == SegmentationConfig()
    assert math.isclose(SegmentationConfig.for_noise(0.001).table_tolerance_m, 0.005)
