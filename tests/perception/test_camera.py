"""Unprojection against known geometry: table plane, box top, the pixel convention, noise."""

import math

import numpy as np
import pytest

from flipopt.box import Box, BoxPose
from flipopt.errors import InvalidValueError
from flipopt.perception import PointCloud, metric_depth, pixel_pitch_at, project, unproject
from flipopt.perception.camera import _apply, depth_buffer_from_metric, pixel_ndc
from flipopt.sim.scene import Scene

TABLE = 0.05
POSE = BoxPose(0.55, -0.2, 0.4)


@pytest.fixture(scope="module")
def raised_table_image():
    """The default box on a table 5 cm up, arm out of view."""
    with Scene(Box(), table_height=TABLE) as s:
        s.reset_arm(s.robot.description.perception_q)
        s.place_box(POSE)
        yield s.render()


def test_depth_model_round_trip():
    z = np.linspace(0.1, 2.5, 50)
    assert np.allclose(metric_depth(depth_buffer_from_metric(z, 0.1, 2.5), 0.1, 2.5), z, rtol=0, atol=1e-12)
    assert metric_depth(0.0, 0.1, 2.5) == pytest.approx(0.1) and metric_depth(1.0, 0.1, 2.5) == pytest.approx(2.5)


def test_table_and_box_top_at_their_heights(raised_table_image):
    cloud = unproject(raised_table_image)
    z = cloud.points[:, 2]
    xy = cloud.points[:, :2]
    away = (np.hypot(*(xy - [POSE.x, POSE.y]).T) > 0.15) & (np.hypot(*xy.T) > 0.3)  # from the box and the robot
    table = away & (np.abs(z - TABLE) < 2e-3)
    assert table.sum() == away.sum()  # away from box and robot everything is table
    assert np.max(np.abs(z[table] - TABLE)) < 1e-4
    pitch = pixel_pitch_at(raised_table_image, TABLE + 0.08)
    c, s = math.cos(POSE.yaw), math.sin(POSE.yaw)
    d = xy - [POSE.x, POSE.y]
    along, across = d @ [c, s], d @ [-s, c]
    inner = (np.abs(along) < 0.1 - pitch) & (np.abs(across) < 0.025 - pitch)  # a pixel inside the top's edges
    assert inner.sum() > 300
    assert np.max(np.abs(z[inner] - (TABLE + 0.08))) < 1e-4
    # the top face's points lie within the box's footprint and fill it (~ area / pitch^2)
    top = np.abs(z - (TABLE + 0.08)) < 1e-3
    assert np.all(np.abs(along[top]) <= 0.1 + 1e-6) and np.all(np.abs(across[top]) <= 0.025 + 1e-6)
    assert top.sum() == pytest.approx(0.2 * 0.05 / pitch**2, rel=0.05)


def test_pixel_convention_predicts_the_rendered_top_face(raised_table_image):
    """Intersect each pixel's ray (by the documented convention) with the top plane: the pixels whose
    intersection falls inside the top face are the pixels that rendered it (up to raster ties)."""
    image = raised_table_image
    h, w = image.depth_buffer.shape
    rows, cols = np.mgrid[0:h, 0:w]
    x, y = pixel_ndc(rows.ravel(), cols.ravel(), w, h)
    M = np.linalg.inv(image.projection @ image.view)
    a, b = np.array(_apply(M, x, y, -1.0)), np.array(_apply(M, x, y, 1.0))
    t = (TABLE + 0.08 - a[2]) / (b[2] - a[2])
    p = a + t * (b - a)
    c, s = math.cos(POSE.yaw), math.sin(POSE.yaw)
    along = (p[0] - POSE.x) * c + (p[1] - POSE.y) * s
    across = -(p[0] - POSE.x) * s + (p[1] - POSE.y) * c
    predicted = (np.abs(along) < 0.1) & (np.abs(across) < 0.025)
    cloud = unproject(image)
    rendered = np.zeros(h * w, dtype=bool)
    on_top = np.abs(cloud.points[:, 2] - (TABLE + 0.08)) < 1e-3
    rendered[cloud.pixels[on_top, 0] * w + cloud.pixels[on_top, 1]] = True
    assert predicted.sum() > 500
    assert np.sum(predicted != rendered) <= 4


def test_project_inverts_unproject(raised_table_image):
    cloud = unproject(raised_table_image)
    pick = np.random.default_rng(0).choice(len(cloud), 2000, replace=False)
    rows, cols = project(raised_table_image, cloud.points[pick])
    assert np.allclose(rows, cloud.pixels[pick, 0], atol=1e-6)
    assert np.allclose(cols, cloud.pixels[pick, 1], atol=1e-6)
    # a known world point: the box's top centre falls in the pixel that sees the top there
    r, c = project(raised_table_image, [[POSE.x, POSE.y, TABLE + 0.08]])
    seen = cloud.points[(cloud.pixels[:, 0] == round(r[0])) & (cloud.pixels[:, 1] == round(c[0]))][0]
    assert seen[2] == pytest.approx(TABLE + 0.08, abs=1e-4)
    assert math.hypot(seen[0] - POSE.x, seen[1] - POSE.y) < pixel_pitch_at(raised_table_image, TABLE + 0.08)


def test_noise_is_gaussian_along_the_ray_and_seeded(raised_table_image):
    clean = unproject(raised_table_image)
    noisy = unproject(raised_table_image, noise_sigma=0.002, seed=3)
    again = unproject(raised_table_image, noise_sigma=0.002, seed=3)
    assert np.array_equal(noisy.points, again.points)
    assert np.array_equal(noisy.pixels, clean.pixels)
    delta = noisy.points - clean.points
    ray = clean.points - clean.camera_position
    ray /= np.linalg.norm(ray, axis=1, keepdims=True)
    along = np.sum(delta * ray, axis=1)
    assert np.std(along) == pytest.approx(0.002, rel=0.02)
    assert abs(np.mean(along)) < 5e-5
    assert np.max(np.linalg.norm(delta - along[:, None] * ray, axis=1)) < 1e-6  # only along the ray


def test_camera_position_is_the_overhead_camera(raised_table_image):
    assert np.allclose(unproject(raised_table_image).camera_position, raised_table_image.camera.position, atol=1e-9)


def test_bad_inputs_raise(raised_table_image):
    with pytest.raises(InvalidValueError, match="noise_sigma"):
        unproject(raised_table_image, noise_sigma=-1e-3)
    with pytest.raises(InvalidValueError, match="pixels"):
        PointCloud(np.zeros((3, 3)), np.zeros((2, 2)), (4, 4), np.zeros(3))


def test_point_cloud_is_read_only(raised_table_image):
    cloud = unproject(raised_table_image)
    with pytest.raises(ValueError):
        cloud.points[0, 0] = 1.0
    assert len(cloud.select(cloud.points[:, 2] > TABLE + 0.01)) < len(cloud)
