"""The estimators on noise-free and noisy renderings at several yaws, and on synthetic pixel grids."""

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from flipopt.box import Box, BoxPose
from flipopt.errors import InvalidValueError, PerceptionError, StandingObjectError
from flipopt.perception import (
    BoxEstimate, get_estimator, min_area_rectangle, perceive_box, segment_image, wrap_half_turn, yaw_error,
)
from flipopt.perception.estimators import register_estimator, sampling_bias
from flipopt.perception.pipeline import estimate_error, true_long_axis_yaw
from flipopt.sim.scene import Scene

YAWS = [0.0, 0.3, math.pi / 4, 1.2, math.pi / 2, -0.7, 2.5, math.pi]


@pytest.mark.parametrize("yaw", YAWS)
def test_min_area_rect_noise_free(scene, yaw):
    pose = BoxPose(0.62, -0.18, yaw)
    scene.place_box(pose)
    estimate = perceive_box(scene.render())
    error = estimate_error(estimate, scene.box, pose)
    assert error["position_m"] < 2.5e-3
    assert error["yaw_deg"] < 0.6
    assert estimate.top_height == pytest.approx(0.08, abs=2e-4)
    # sizes are good to about a pixel (4.2 mm) on axis-aligned sides, where the grid's phase decides
    assert estimate.length == pytest.approx(0.20, abs=5e-3) and estimate.width == pytest.approx(0.05, abs=5e-3)
    assert estimate.estimator == "min-area-rect" and estimate.n_points > 500


@pytest.mark.parametrize("yaw", [0.3, math.pi / 4, 1.2, -0.7, 2.5])
def test_corners_works_on_turned_boxes(scene, yaw):
    pose = BoxPose(0.55, 0.25, yaw)
    scene.place_box(pose)
    estimate = perceive_box(scene.render(), estimator="corners")
    error = estimate_error(estimate, scene.box, pose)
    assert error["position_m"] < 5e-3 and error["yaw_deg"] < 1.5


def test_corners_fails_on_axis_aligned_boxes_as_the_paper_says(scene):
    """Paper Sec. VI.A: along an axis a whole edge ties for the extreme; with noise the 'corners' are
    arbitrary points of the edges and the long side is lost; the default is unaffected."""
    pose = BoxPose(0.55, 0.25, 0.0)
    scene.place_box(pose)
    segment = segment_image(scene.render(), noise_sigma=0.001, seed=5)
    corners = estimate_error(get_estimator("corners")(segment), scene.box, pose)
    default = estimate_error(get_estimator("min-area-rect")(segment), scene.box, pose)
    assert corners["yaw_deg"] > 5 or corners["position_m"] > 0.01
    assert default["yaw_deg"] < 0.5 and default["position_m"] < 3e-3


def test_box_with_y_as_long_side(scene):
    box = Box(size=(0.05, 0.18, 0.08))
    pose = BoxPose(0.5, 0.3, 0.4)
    from flipopt.perception import perceive

    result = perceive(box, pose, noise=0.001, seed=2)
    assert result.error["position_m"] < 3e-3 and result.error["yaw_deg"] < 1
    assert true_long_axis_yaw(box, pose) == pytest.approx(0.4 + math.pi / 2)
    back = result.estimate.pose_for(box)
    assert yaw_error(back.yaw, pose.yaw) < math.radians(1)


def lattice_rectangle(cx, cy, yaw, length, width, pitch, phase):
    """The grid points (pitch [m], offset phase) inside a rectangle: what the camera samples of a top face."""
    r = 0.5 * math.hypot(length, width) + 2 * pitch
    g = np.arange(-r, r, pitch)
    gx, gy = np.meshgrid(cx + g + phase[0], cy + g + phase[1])
    pts = np.column_stack([gx.ravel(), gy.ravel()])
    d = pts - [cx, cy]
    c, s = math.cos(yaw), math.sin(yaw)
    inside = (np.abs(d @ [c, s]) <= length / 2) & (np.abs(d @ [-s, c]) <= width / 2)
    return pts[inside]


@given(st.floats(-math.pi, math.pi), st.floats(0.08, 0.3), st.floats(0.03, 0.06),
       st.tuples(st.floats(0, 0.004), st.floats(0, 0.004)))
def test_min_area_rectangle_on_pixel_grids(yaw, length, width, phase):
    pitch = 0.004
    xy = lattice_rectangle(0.3, -0.2, yaw, length, width, pitch, phase)
    centre, angle, a, b = min_area_rectangle(xy)
    assert np.hypot(*(centre - [0.3, -0.2])) < pitch
    long_angle = angle if a >= b else angle + math.pi / 2
    # the hull's edges are off the true ones by at most a pitch over the side
    assert yaw_error(long_angle, yaw) < math.atan(2 * pitch / length) + 1e-9
    assert length - 2 * pitch <= max(a, b) <= length + pitch
    assert width - 2 * pitch <= min(a, b) <= width + pitch


def test_min_area_rectangle_on_a_fine_grid():
    centre, angle, a, b = min_area_rectangle(lattice_rectangle(0, 0, 0.5, 0.2, 0.05, 0.0005, (0.0, 0.0)))
    assert max(a, b) == pytest.approx(0.2, abs=1e-3) and min(a, b) == pytest.approx(0.05, abs=1e-3)
    assert np.allclose(centre, 0, atol=5e-4)
    assert yaw_error(angle if a >= b else angle + math.pi / 2, 0.5) < math.radians(0.3)


def test_sampling_bias_is_half_a_pitch_along_the_grid_and_vanishes_when_slanted():
    assert sampling_bias(0.004, 0.2, 0.0) == pytest.approx(0.002)
    assert sampling_bias(0.004, 0.2, math.pi / 2) == pytest.approx(0.002)
    assert sampling_bias(0.004, 0.2, 0.3) == 0.0
    assert 0 < sampling_bias(0.004, 0.05, 0.02) < 0.002


@given(st.floats(-20, 20))
def test_wrap_half_turn(angle):
    w = wrap_half_turn(angle)
    assert -math.pi / 2 <= w < math.pi / 2
    assert math.isclose(math.sin(2 * w), math.sin(2 * angle), abs_tol=1e-9)


def test_box_estimate_validation_and_registry():
    with pytest.raises(InvalidValueError, match="long side"):
        BoxEstimate(0, 0, 0, 0.08, 0.05, 0.2, 10, "x")
    with pytest.raises(InvalidValueError, match="finite"):
        BoxEstimate(float("nan"), 0, 0, 0.08, 0.2, 0.05, 10, "x")
    assert BoxEstimate(0, 0, math.pi, 0.08, 0.2, 0.05, 10, "x").yaw == pytest.approx(0.0)
    with pytest.raises(InvalidValueError, match="registered already"):
        register_estimator("corners")(lambda segment: None)


CAN = Box.cylinder(0.066, 0.101, 0.349)  # the can of the can_scene fixture (tests/conftest.py)


def poses_across_the_reach(seed: int, n: int, max_azimuth: float) -> list[BoxPose]:
    """``n`` seeded poses 0.4-0.8 m from the base, azimuth within +-``max_azimuth`` [rad], any yaw."""
    rng = np.random.default_rng(seed)
    poses = []
    for _ in range(n):
        r, a = rng.uniform(0.4, 0.8), rng.uniform(-max_azimuth, max_azimuth)
        poses.append(BoxPose(r * math.cos(a), r * math.sin(a), rng.uniform(-math.pi, math.pi)))
    return poses


def test_a_lying_cylinder_is_seen_within_the_targets_with_depth_noise(can_scene):
    # issue 13: the same p95 targets as boxes, 3 mm and 1 deg, over poses across the reach, 1 mm noise
    errors = []
    for i, pose in enumerate(poses_across_the_reach(7, 12, 1.2)):
        can_scene.place_box(pose)
        estimate = perceive_box(can_scene.render(), noise_sigma=0.001, seed=i, shape="cylinder")
        assert estimate.estimator == "cylinder"
        assert estimate.width == pytest.approx(0.066, abs=2e-3) and 0.099 < estimate.length < 0.110
        errors.append(estimate_error(estimate, CAN, pose))
    assert np.percentile([e["position_m"] for e in errors], 95) <= 3e-3
    assert np.percentile([e["yaw_deg"] for e in errors], 95) <= 1.0


def test_the_cylinder_fit_beats_the_silhouette_alone_on_the_yaw(can_scene):
    # the fit uses every point of the curved side; the box estimator, on the ridge alone, is worse
    rng = np.random.default_rng(8)
    fit, ridge = [], []
    for i in range(8):
        pose = BoxPose(rng.uniform(0.45, 0.7), rng.uniform(-0.3, 0.3), rng.uniform(-math.pi, math.pi))
        can_scene.place_box(pose)
        image = can_scene.render()
        for estimator, errors in (("cylinder", fit), ("min-area-rect", ridge)):
            estimate = perceive_box(image, estimator=estimator, noise_sigma=0.001, seed=i)
            errors.append(estimate_error(estimate, CAN, pose)["yaw_deg"])
    assert max(fit) < 1.0 and np.mean(fit) < np.mean(ridge)


def test_a_box_is_not_taken_for_a_lying_cylinder(scene):
    # the fit of a box's flat top and straight sides to a cylinder on the table is refused, not believed
    scene.place_box(BoxPose(0.6, 0.1, 0.4))
    with pytest.raises(PerceptionError, match="neither a cylinder lying on its curved side nor one standing"):
        perceive_box(scene.render(), shape="cylinder")


def test_a_standing_cylinder_is_seen_within_the_targets_and_has_nothing_to_flip(can_scene):
    # issue 13: a can standing on an end is a flat round top: its axis within the 3 mm p95 target (1 mm noise),
    # its diameter and height measured; it has no yaw, and planning a flip of it is refused, naming why
    errors = []
    for i, pose in enumerate(poses_across_the_reach(9, 10, 2.3)):
        can_scene.place_box(pose, standing=True)
        estimate = perceive_box(can_scene.render(), noise_sigma=0.001, seed=i, shape="cylinder")
        assert estimate.standing and estimate.estimator == "standing-cylinder"
        assert estimate.length == estimate.width == pytest.approx(0.066, abs=3e-3)  # the pixels are 4.1 mm
        assert estimate.top_height == pytest.approx(0.101, abs=2e-3)
        error = estimate_error(estimate, CAN, pose)
        assert math.isnan(error["yaw_deg"])
        errors.append(error["position_m"])
    assert np.percentile(errors, 95) <= 3e-3
    with pytest.raises(StandingObjectError, match="stands on an end already") as caught:
        estimate.pose_for(CAN)
    assert (caught.value.x, caught.value.y) == (estimate.x, estimate.y)
    assert "standing on an end" in estimate.summary()


def test_a_square_top_is_not_taken_for_a_standing_cylinder():
    # a box standing on its 50 x 50 mm end has a round-looking footprint; its corners give it away
    with Scene(Box((0.1, 0.05, 0.05), 0.2)) as s:
        s.reset_arm(s.robot.description.perception_q)
        for yaw in (0.0, 0.4, 1.1):
            s.place_box(BoxPose(0.6, 0.1, yaw), standing=True)
            image = s.render()
            for estimator in ("cylinder", "standing-cylinder"):
                with pytest.raises(PerceptionError, match="not round"):
                    perceive_box(image, estimator=estimator, noise_sigma=0.001, seed=1, shape="cylinder")


def test_an_unknown_shape_is_refused(scene):
    scene.place_box(BoxPose(0.6, 0.1, 0.4))
    with pytest.raises(InvalidValueError, match="shape must be one of box, cylinder"):
        perceive_box(scene.render(), shape="cone")
