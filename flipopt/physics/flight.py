"""Free flight of a rigid box: ballistic centre of mass, torque-free rotation, first contact with the table.

World frame: z up, the table plane at ``z = table_height`` [m], gravity ``GRAVITY`` [m/s^2] along -z.
The box frame has its origin at the box's centre and its axes along the box's edges (see
:mod:`flipopt.box`). Rotations are ``R_world_box`` (columns: the box axes in world coordinates).

The centre of mass moves in closed form (no drag); for a box of uniform density it is the centre, and
with a centre-of-mass offset ``c`` (:attr:`flipopt.box.Box.com_offset`) the centre is the centre of mass
less ``R c``. The rotation obeys Euler's equations about the centre of mass in the box frame,

    I w_dot = -(w x I w),     q_dot = q (x) (0, w) / 2,

integrated with scipy's DOP853 at tight tolerances on the unit quaternion ``q`` (w, x, y, z) of
``R_world_box`` (re-normalised when read). First contact is the first instant the lowest of the eight
corners reaches the table plane, found as a terminal event of the integration.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from collections.abc import Callable

import numpy as np
from numpy.typing import ArrayLike
from flipopt.box import Box
from flipopt.validation import finite_array
from flipopt.errors import InvalidValueError

GRAVITY = 9.81
"""Gravitational acceleration [m/s^2], along world -z."""

ORTHONORMAL_TOLERANCE = 1e-6
"""Largest accepted max-abs entry of ``R^T R - I`` for a rotation matrix [-]."""

DEFAULT_RTOL = 1e-10
DEFAULT_ATOL = 1e-12
DEFAULT_MAX_TIME_S = 10.0


@dataclass(frozen=True, eq=False)
class BoxState:
    """The state of a flying box, world frame.

    Attributes:
        position: the box centre [m], shape (3,).
        R_world_box: rotation of the box frame in the world [-], shape (3, 3), orthonormal, det +1.
        velocity: velocity of the centre [m/s], shape (3,).
        omega_world: angular velocity in the world frame [rad/s], shape (3,).
    """

    position: np.ndarray
    R_world_box: np.ndarray
    velocity: np.ndarray = field(default_factory=lambda: np.zeros(3))
    omega_world: np.ndarray = field(default_factory=lambda: np.zeros(3))

    def __post_init__(self) -> None:
        object.__setattr__(self, "position", finite_array(self.position, "BoxState.position", (3,)))
        object.__setattr__(self, "velocity", finite_array(self.velocity, "BoxState.velocity", (3,)))
        object.__setattr__(self, "omega_world", finite_array(self.omega_world, "BoxState.omega_world", (3,)))
        R = finite_array(self.R_world_box, "BoxState.R_world_box", (3, 3))
        error = float(np.max(np.abs(R.T @ R - np.eye(3))))
        if error > ORTHONORMAL_TOLERANCE or np.linalg.det(R) <= 0:
            raise InvalidValueError(
                f"BoxState.R_world_box must be a rotation (orthonormal within {ORTHONORMAL_TOLERANCE}, "
                f"det +1), got max |R^T R - I| = {error:.3g}, det = {np.linalg.det(R):.6g}"
            )
        object.__setattr__(self, "R_world_box", R)

    @property
    def omega_body(self) -> np.ndarray:
        """Angular velocity in the box frame [rad/s], shape (3,)."""
        return self.R_world_box.T @ self.omega_world

    def corners_world(self, box: Box) -> np.ndarray:
        """The eight corners in the world frame [m], shape (8, 3), in :meth:`Box.corners` order."""
        return self.position + box.corners() @ self.R_world_box.T

    def com_world(self, box: Box) -> np.ndarray:
        """The centre of mass, world frame [m], shape (3,): the centre plus ``R c``."""
        return self.position + self.R_world_box @ box.com

    def com_velocity(self, box: Box) -> np.ndarray:
        """The centre of mass's velocity, world frame [m/s], shape (3,): ``v + w x R c``."""
        return self.velocity + np.cross(self.omega_world, self.R_world_box @ box.com)

    @classmethod
    def from_com(cls, box: Box, com: np.ndarray, R_world_box: np.ndarray, com_velocity: np.ndarray,
                 omega_world: np.ndarray) -> BoxState:
        """The state whose centre of mass is at ``com`` [m] moving at ``com_velocity`` [m/s] (world frame)."""
        arm = np.asarray(R_world_box, dtype=float) @ box.com
        omega = np.asarray(omega_world, dtype=float)
        return cls(np.asarray(com, dtype=float) - arm, R_world_box, np.asarray(com_velocity, dtype=float)
                   - np.cross(omega, arm), omega)

    def angular_momentum_world(self, box: Box) -> np.ndarray:
        """Angular momentum about the centre of mass, world frame [kg m^2/s], shape (3,)."""
        return self.R_world_box @ (box.inertia @ self.omega_body)

    def rotational_energy(self, box: Box) -> float:
        """Rotational kinetic energy about the centre of mass [J]."""
        w = self.omega_body
        return 0.5 * float(w @ box.inertia @ w)

    def __repr__(self) -> str:
        return (
            f"BoxState(position={self.position.round(6).tolist()} m, velocity={self.velocity.round(6).tolist()}"
            f" m/s, omega_world={self.omega_world.round(6).tolist()} rad/s)"
        )


def lowest_corner(box: Box, state: BoxState, table_height: float = 0.0) -> tuple[float, int]:
    """Height of the object's lowest point above the table plane [m] and the index in
    :meth:`Box.corners` of its lowest corner (a box's lowest point is that corner; a cylinder's is on
    the rim at that corner's end, :meth:`Box.lowest_offset`)."""
    heights = state.corners_world(box)[:, 2] - table_height
    index = int(np.argmin(heights))
    if box.is_cylinder:
        return float(state.position[2] + box.lowest_offset(state.R_world_box) - table_height), index
    return float(heights[index]), index


def ballistic_position(position: np.ndarray, velocity: np.ndarray, t: ArrayLike, g: float = GRAVITY) -> np.ndarray:
    """Centre position at time(s) ``t`` [s] after release [m], shape (3,) or (N, 3) for array ``t``."""
    t = np.asarray(t, dtype=float)
    gravity = np.array([0.0, 0.0, -g])
    return position + np.multiply.outer(t, velocity) + 0.5 * np.multiply.outer(t**2, gravity)


def ballistic_velocity(velocity: np.ndarray, t: ArrayLike, g: float = GRAVITY) -> np.ndarray:
    """Centre velocity at time(s) ``t`` [s] after release [m/s], shape (3,) or (N, 3)."""
    t = np.asarray(t, dtype=float)
    return velocity + np.multiply.outer(t, np.array([0.0, 0.0, -g]))


def quaternion_from_matrix(R: np.ndarray) -> np.ndarray:
    """Unit quaternion (w, x, y, z) of a rotation matrix (Shepperd's method), with w >= 0."""
    m = np.asarray(R, dtype=float)
    trace = m[0, 0] + m[1, 1] + m[2, 2]
    candidates = [trace, m[0, 0], m[1, 1], m[2, 2]]
    k = int(np.argmax(candidates))
    if k == 0:
        s = 2.0 * math.sqrt(1.0 + trace)
        q = [0.25 * s, (m[2, 1] - m[1, 2]) / s, (m[0, 2] - m[2, 0]) / s, (m[1, 0] - m[0, 1]) / s]
    elif k == 1:
        s = 2.0 * math.sqrt(1.0 + m[0, 0] - m[1, 1] - m[2, 2])
        q = [(m[2, 1] - m[1, 2]) / s, 0.25 * s, (m[0, 1] + m[1, 0]) / s, (m[0, 2] + m[2, 0]) / s]
    elif k == 2:
        s = 2.0 * math.sqrt(1.0 + m[1, 1] - m[0, 0] - m[2, 2])
        q = [(m[0, 2] - m[2, 0]) / s, (m[0, 1] + m[1, 0]) / s, 0.25 * s, (m[1, 2] + m[2, 1]) / s]
    else:
        s = 2.0 * math.sqrt(1.0 + m[2, 2] - m[0, 0] - m[1, 1])
        q = [(m[1, 0] - m[0, 1]) / s, (m[0, 2] + m[2, 0]) / s, (m[1, 2] + m[2, 1]) / s, 0.25 * s]
    quat = np.array(q)
    quat /= np.linalg.norm(quat)
    return quat if quat[0] >= 0 else -quat


def matrix_from_quaternion(q: np.ndarray) -> np.ndarray:
    """Rotation matrix of a quaternion (w, x, y, z); the quaternion is normalised first."""
    w, x, y, z = np.asarray(q, dtype=float) / np.linalg.norm(q)
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )


def rotation_about_axis(axis: np.ndarray, angle: float) -> np.ndarray:
    """Rotation matrix turning by ``angle`` [rad] about the unit vector ``axis`` (Rodrigues)."""
    n = np.asarray(axis, dtype=float) / np.linalg.norm(axis)
    K = np.array([[0.0, -n[2], n[1]], [n[2], 0.0, -n[0]], [-n[1], n[0], 0.0]])
    return np.eye(3) + math.sin(angle) * K + (1.0 - math.cos(angle)) * (K @ K)


def _euler_rhs_full(inertia: np.ndarray) -> Callable:
    """:func:`_euler_rhs` for an inertia with products (a centre of mass off two axes), body frame."""
    tensor = np.asarray(inertia, dtype=float)
    tensor_inv = np.linalg.inv(tensor)

    def rhs(_t: float, y: np.ndarray) -> list[float]:
        w = np.asarray(y[4:])
        return [*_quaternion_rate(y), *(tensor_inv @ -np.cross(w, tensor @ w)).tolist()]

    return rhs


def _quaternion_rate(y: np.ndarray) -> list[float]:
    """q_dot = q (x) (0, w) / 2 for the state (q_w, q_x, q_y, q_z, w_x, w_y, w_z), body rates."""
    qw, qx, qy, qz, wx, wy, wz = y
    return [
        0.5 * (-qx * wx - qy * wy - qz * wz),
        0.5 * (qw * wx + qy * wz - qz * wy),
        0.5 * (qw * wy + qz * wx - qx * wz),
        0.5 * (qw * wz + qx * wy - qy * wx),
    ]


def _euler_rhs(principal_inertia: tuple[float, float, float]) -> Callable:
    """Right-hand side of the torque-free rotation, state (q_w, q_x, q_y, q_z, w_x, w_y, w_z), body frame."""
    Ix, Iy, Iz = principal_inertia

    def rhs(_t: float, y: np.ndarray) -> list[float]:
        wx, wy, wz = y[4:]
        return [
            *_quaternion_rate(y),
            (Iy - Iz) * wy * wz / Ix,
            (Iz - Ix) * wz * wx / Iy,
            (Ix - Iy) * wx * wy / Iz,
        ]

    return rhs


@dataclass(frozen=True, eq=False)
class Flight:
    """A box's free flight from release to its first contact with the table.

    Attributes:
        box: the box flown.
        release_state: the state at release, time 0 [s].
        contact_time: time of first contact after release [s].
        contact_state: the state at first contact.
        contact_corner: index (into :meth:`Box.corners`) of the corner that touches first.
        table_height: the table plane's height [m].
        g: gravitational acceleration [m/s^2].
    """

    box: Box
    release_state: BoxState
    contact_time: float
    contact_state: BoxState
    contact_corner: int
    table_height: float
    g: float
    _rotation: Callable = field(repr=False)

    def state_at(self, t: float) -> BoxState:
        """The state at time ``t`` [s] after release, for 0 <= t <= contact_time."""
        if not (0.0 <= t <= self.contact_time * (1 + 1e-12)):
            raise InvalidValueError(
                f"Flight.state_at: t must lie in [0, {self.contact_time:.6g}] s (release to first contact), got {t!r}"
            )
        return _state(self.box, self.release_state, self._rotation(t), t, self.g)

    def sample(self, times: ArrayLike) -> list[BoxState]:
        """States at each of ``times`` [s] (each in [0, contact_time])."""
        return [self.state_at(float(t)) for t in np.asarray(times, dtype=float).ravel()]


def _state(box: Box, release: BoxState, y: np.ndarray, t: float, g: float) -> BoxState:
    """The state ``t`` [s] after ``release``, turned to the rotation state ``y`` (quaternion, body rates)."""
    R = matrix_from_quaternion(y[:4])
    omega = R @ y[4:]
    if not box.has_com_offset:
        return BoxState(ballistic_position(release.position, release.velocity, t, g), R,
                        ballistic_velocity(release.velocity, t, g), omega)
    com = ballistic_position(release.com_world(box), release.com_velocity(box), t, g)
    return BoxState.from_com(box, com, R, ballistic_velocity(release.com_velocity(box), t, g), omega)


def _check_release_above_table(box: Box, state: BoxState, table_height: float) -> None:
    height, index = lowest_corner(box, state, table_height)
    if height <= 0.0:
        raise InvalidValueError(
            f"release state has corner {index} at {height:.6g} m relative to the table plane z = {table_height} m; "
            "the box must be released with every corner strictly above the table"
        )


def _contact_time_bound(box: Box, state: BoxState, table_height: float, g: float) -> float:
    """Time by which the centre of mass is within the smallest half extent (less its offset) of the table
    [s]: contact happened."""
    reach = max(float(np.min(box.half_extents)) - float(np.linalg.norm(box.com)), 0.0)
    drop = state.com_world(box)[2] - table_height - reach
    vz = state.com_velocity(box)[2]
    return (vz + math.sqrt(vz * vz + 2.0 * g * max(drop, 0.0))) / g


def simulate_flight(
    box: Box,
    state: BoxState,
    *,
    table_height: float = 0.0,
    g: float = GRAVITY,
    rtol: float = DEFAULT_RTOL,
    atol: float = DEFAULT_ATOL,
) -> Flight:
    """Fly ``box`` from ``state`` until its first corner touches the table plane.

    Args:
        box: the box.
        state: release state (every corner strictly above the table).
        table_height: height of the table plane [m].
        g: gravitational acceleration [m/s^2], > 0.
        rtol, atol: tolerances of the rotation integration [-] (quaternion and body rates).

    Returns:
        The :class:`Flight`, with the contact time [s], state and corner.

    Raises:
        InvalidValueError: a corner at or below the table at release, or g not positive.
    """
    from scipy.integrate import solve_ivp  # here: flipopt.physics imports without SciPy (docs/planners.md)

    if not (math.isfinite(g) and g > 0):
        raise InvalidValueError(f"simulate_flight: g must be positive and finite [m/s^2], got {g!r}")
    _check_release_above_table(box, state, table_height)
    inertia = box.inertia
    ix, iy, iz = (float(v) for v in np.diag(inertia))
    rhs = _euler_rhs_full(inertia) if box.has_products_of_inertia else _euler_rhs((ix, iy, iz))
    p0, v0 = state.com_world(box), state.com_velocity(box)
    c = box.com

    def lowest_height(t: float, y: np.ndarray) -> float:
        R = matrix_from_quaternion(y[:4])
        centre_z = p0[2] + v0[2] * t - 0.5 * g * t * t - float(R[2] @ c)
        return centre_z + box.lowest_offset(R) - table_height

    lowest_height.terminal = True  # type: ignore[attr-defined]  # solve_ivp reads events' options as attributes
    lowest_height.direction = -1.0  # type: ignore[attr-defined]  # (scipy's API)

    t_bound = _contact_time_bound(box, state, table_height, g) * 1.001 + 1e-6
    y0 = np.concatenate([quaternion_from_matrix(state.R_world_box), state.omega_body])
    # the lowest corner height changes at most at |v| + |w| * max half diagonal; keep steps short enough
    # that no brief dip of a corner below the table can hide between two steps.
    max_step = max(t_bound / 20.0, 1e-4)
    solution = solve_ivp(
        rhs, (0.0, t_bound), y0, method="DOP853", rtol=rtol, atol=atol,
        events=lowest_height, dense_output=True, max_step=max_step,
    )
    if solution.status != 1 or len(solution.t_events[0]) == 0:
        raise InvalidValueError(
            f"simulate_flight: no contact found within {t_bound:.6g} s (integrator status {solution.status}: "
            f"{solution.message})"
        )
    contact_time = float(solution.t_events[0][0])
    contact_state = _state(box, state, solution.y_events[0][0], contact_time, g)
    _, corner = lowest_corner(box, contact_state, table_height)
    return Flight(
        box=box, release_state=state, contact_time=contact_time, contact_state=contact_state,
        contact_corner=corner, table_height=float(table_height), g=float(g), _rotation=solution.sol,
    )
