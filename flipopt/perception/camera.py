"""From PyBullet's depth buffer to a metric point cloud in the world frame.

PyBullet renders with OpenGL's conventions: a view matrix ``V`` (world to eye, the eye looking down
its -z axis) and a perspective projection ``P`` (eye to clip); :class:`flipopt.sim.scene.CameraImage`
stores both as ordinary row-major 4x4 matrices, so ``clip = P @ V @ [x_world, 1]``. The depth buffer
holds the normalised device depth mapped to [0, 1], which is non-linear in the metric depth::

    z_eye = far * near / (far - (far - near) * d)        [m, along the optical axis]

Pixel convention (measured against rendered geometry, see ``tests/perception/test_camera.py``):
PyBullet's tiny renderer samples pixel ``(row, col)`` of the returned image at normalised device
coordinates ``x = 2 col / W - 1``, ``y = 1 - 2 (row + 1) / H`` (the image's rows are stored top-down,
the renderer samples the lower-left corner of each pixel). Unprojecting ``[x, y, 2 d - 1, 1]``
through ``inv(P @ V)`` and dividing by ``w`` gives the world point the pixel saw.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from flipopt.errors import InvalidValueError
from flipopt.validation import random_seed

if TYPE_CHECKING:
    from flipopt.sim.scene import CameraImage

FAR_PLANE_BUFFER = 1.0 - 1e-7
"""Depth-buffer values at or above this saw nothing (the far plane) and are dropped [-]."""


@dataclass(frozen=True, eq=False)
class PointCloud:
    """Points one depth image saw, in the world frame.

    Attributes:
        points: (N, 3) positions [m, world frame].
        pixels: (N, 2) int ``(row, col)`` of the pixel each point came from.
        image_shape: ``(height, width)`` of the image [px].
        camera_position: (3,) the camera's optical centre [m, world frame].
        colors: (N, 3) uint8 RGB of each point, or None.
    """

    points: np.ndarray
    pixels: np.ndarray
    image_shape: tuple[int, int]
    camera_position: np.ndarray
    colors: np.ndarray | None = None

    def __post_init__(self) -> None:
        points = np.array(self.points, dtype=float).reshape(-1, 3)
        pixels = np.array(self.pixels, dtype=np.int64).reshape(-1, 2)
        if len(points) != len(pixels):
            raise InvalidValueError(
                f"PointCloud: {len(points)} points but {len(pixels)} pixels; give one pixel a point")
        if not np.all(np.isfinite(points)):
            raise InvalidValueError("PointCloud.points must be finite [m]")
        colors = None
        if self.colors is not None:
            colors = np.array(self.colors, dtype=np.uint8).reshape(-1, 3)
            if len(colors) != len(points):
                raise InvalidValueError(f"PointCloud: {len(points)} points but {len(colors)} colours")
            colors.flags.writeable = False
        position = np.array(self.camera_position, dtype=float).reshape(3)
        for array in (points, pixels, position):
            array.flags.writeable = False
        object.__setattr__(self, "points", points)
        object.__setattr__(self, "pixels", pixels)
        object.__setattr__(self, "colors", colors)
        object.__setattr__(self, "camera_position", position)
        object.__setattr__(self, "image_shape", (int(self.image_shape[0]), int(self.image_shape[1])))

    def __len__(self) -> int:
        return len(self.points)

    def select(self, mask: np.ndarray) -> PointCloud:
        """The points where the boolean ``mask`` (N,) is true (or at the given indices)."""
        return PointCloud(self.points[mask], self.pixels[mask], self.image_shape, self.camera_position,
                          None if self.colors is None else self.colors[mask])

    def pixel_mask(self) -> np.ndarray:
        """A boolean image (H, W), true at the pixels that produced a point."""
        mask = np.zeros(self.image_shape, dtype=bool)
        mask[self.pixels[:, 0], self.pixels[:, 1]] = True
        return mask


def metric_depth(depth_buffer: np.ndarray, near: float, far: float) -> np.ndarray:
    """Eye depth along the optical axis [m] from PyBullet's non-linear depth buffer in [0, 1]."""
    d = np.asarray(depth_buffer, dtype=float)
    return far * near / (far - (far - near) * d)


def depth_buffer_from_metric(z_eye: np.ndarray, near: float, far: float) -> np.ndarray:
    """The inverse of :func:`metric_depth`: the depth-buffer value [0, 1] of eye depth ``z_eye`` [m]."""
    z = np.asarray(z_eye, dtype=float)
    return (far - far * near / z) / (far - near)


def pixel_ndc(rows: np.ndarray, cols: np.ndarray, width: int, height: int) -> tuple[np.ndarray, np.ndarray]:
    """Normalised device coordinates (x, y) in [-1, 1] at which PyBullet sampled pixel (row, col)."""
    x = 2.0 * np.asarray(cols, dtype=float) / width - 1.0
    y = 1.0 - 2.0 * (np.asarray(rows, dtype=float) + 1.0) / height
    return x, y


def camera_position(image: CameraImage) -> np.ndarray:
    """The optical centre (3,) of a :class:`~flipopt.sim.scene.CameraImage` [m, world frame]."""
    return np.linalg.inv(np.asarray(image.view, dtype=float))[:3, 3]


def unproject(image: CameraImage, *, noise_sigma: float = 0.0, seed: int = 0) -> PointCloud:
    """Every pixel of a :class:`~flipopt.sim.scene.CameraImage` as a world point; far-plane pixels dropped.

    Args:
        image: the rendering (depth buffer, view and projection matrices, camera with near/far [m]).
        noise_sigma: standard deviation of Gaussian depth noise along each pixel's ray [m]; applied to
            the metric depth before unprojection (0: the exact rendering).
        seed: seed of ``np.random.default_rng`` for the noise.

    Returns:
        The :class:`PointCloud` [m, world frame], with the image's colours.

    Raises:
        InvalidValueError: a negative or non-finite ``noise_sigma``, a negative ``seed``, or a depth buffer
            whose shape is not the camera's.
    """
    if not (np.isfinite(noise_sigma) and noise_sigma >= 0):
        raise InvalidValueError(f"noise_sigma must be a non-negative depth noise [m], got {noise_sigma!r}")
    seed = random_seed(seed)
    cam = image.camera
    depth = np.asarray(image.depth_buffer, dtype=float)
    if depth.shape != (cam.height, cam.width):
        raise InvalidValueError(
            f"depth buffer is {depth.shape} but the camera is {cam.height}x{cam.width} px; pass the image the "
            "camera rendered")
    rows, cols = np.nonzero(depth < FAR_PLANE_BUFFER)
    d = depth[rows, cols]
    x_ndc, y_ndc = pixel_ndc(rows, cols, cam.width, cam.height)
    if noise_sigma > 0:
        # each pixel's ray in the eye frame, through a point on the near plane (z_eye = -near)
        ray = _apply(np.linalg.inv(np.asarray(image.projection, dtype=float)), x_ndc, y_ndc, -1.0)
        cos_ray = np.abs(ray[2]) / np.sqrt(ray[0] ** 2 + ray[1] ** 2 + ray[2] ** 2)  # axis depth per unit range
        z_eye = metric_depth(d, cam.near, cam.far)
        z_eye += np.random.default_rng(seed).normal(0.0, noise_sigma, size=z_eye.shape) * cos_ray
        keep = (z_eye > cam.near) & (z_eye < cam.far)
        rows, cols, x_ndc, y_ndc = rows[keep], cols[keep], x_ndc[keep], y_ndc[keep]
        d = depth_buffer_from_metric(z_eye[keep], cam.near, cam.far)
    M = np.linalg.inv(np.asarray(image.projection, dtype=float) @ np.asarray(image.view, dtype=float))
    points = np.column_stack(_apply(M, x_ndc, y_ndc, 2.0 * d - 1.0))
    colors = None if image.rgb is None else np.asarray(image.rgb)[rows, cols, :3]
    return PointCloud(points, np.stack([rows, cols], axis=1), (cam.height, cam.width), camera_position(image),
                      colors)


def _apply(M: np.ndarray, x: np.ndarray, y: np.ndarray,
           z: np.ndarray | float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``M @ [x, y, z, 1]`` divided by its w, for arrays of coordinates (one array a row: fast)."""
    out = [M[i, 0] * x + M[i, 1] * y + M[i, 2] * z + M[i, 3] for i in range(4)]
    return out[0] / out[3], out[1] / out[3], out[2] / out[3]


def project(image: CameraImage, points_world: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Where world points (N, 3) [m] fall in the image: continuous ``(row, col)`` [px], each (N,).

    The inverse of :func:`unproject`'s pixel convention: the pixel that saw a point is
    ``(round(row), round(col))``; a point in front of the camera only.
    """
    p = np.asarray(points_world, dtype=float).reshape(-1, 3)
    clip = np.column_stack([p, np.ones(len(p))]) @ (np.asarray(image.projection) @ np.asarray(image.view)).T
    ndc = clip[:, :3] / clip[:, 3:]
    cam = image.camera
    cols = (ndc[:, 0] + 1.0) * cam.width / 2.0
    rows = (1.0 - ndc[:, 1]) * cam.height / 2.0 - 1.0
    return rows, cols


def pixel_pitch_at(image: CameraImage, z_world: float) -> float:
    """The side of one pixel's footprint on the horizontal plane at height ``z_world`` [m], for a camera
    looking straight down (the overhead camera): the spacing of neighbouring pixels' rays there."""
    cam = image.camera
    rows = np.array([cam.height // 2, cam.height // 2, cam.height // 2 + 1])
    cols = np.array([cam.width // 2, cam.width // 2 + 1, cam.width // 2])
    x, y = pixel_ndc(rows, cols, cam.width, cam.height)
    M = np.linalg.inv(np.asarray(image.projection) @ np.asarray(image.view))
    a = np.stack([x, y, -np.ones(3), np.ones(3)], axis=-1) @ M.T
    b = np.stack([x, y, np.ones(3), np.ones(3)], axis=-1) @ M.T
    a, b = a[:, :3] / a[:, 3:], b[:, :3] / b[:, 3:]
    t = (z_world - a[:, 2]) / (b[:, 2] - a[:, 2])
    on_plane = a + t[:, None] * (b - a)
    return float(0.5 * (np.linalg.norm(on_plane[1] - on_plane[0]) + np.linalg.norm(on_plane[2] - on_plane[0])))
