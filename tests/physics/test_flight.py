"""Free flight: closed forms, conservation laws, axis stability, first contact."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from flipopt.box import Box
from flipopt.errors import InvalidValueError
from flipopt.physics import (
    GRAVITY,
    BoxState,
    ballistic_position,
    centre_above_lowest_point,
    evaluate_landing,
    lowest_corner,
    matrix_from_quaternion,
    quaternion_from_matrix,
    rotation_about_axis,
    simulate_flight,
)

BOX = Box()
Y = np.array([0.0, 1.0, 0.0])
UPRIGHT = rotation_about_axis(Y, -math.pi / 2)  # box x along world +z
HORIZONTAL = np.eye(3)  # box x along world x


def test_drop_without_spin_takes_sqrt_2dh_over_g():
    state = BoxState([0.1, -0.2, 0.6], UPRIGHT)
    flight = simulate_flight(BOX, state)
    dh = 0.6 - BOX.size[0] / 2
    assert flight.contact_time == pytest.approx(math.sqrt(2 * dh / GRAVITY), rel=1e-10)


def test_box_dropped_flat_lands_with_tilt_zero_at_the_right_time_on_its_end_face():
    flight = simulate_flight(BOX, BoxState([0, 0, 0.4], UPRIGHT), table_height=0.1)
    assert flight.contact_time == pytest.approx(math.sqrt(2 * (0.3 - 0.1) / GRAVITY), rel=1e-10)
    corners = flight.contact_state.corners_world(BOX)
    assert np.sum(np.abs(corners[:, 2] - 0.1) < 1e-9) == 4  # the whole end face touches
    landing = evaluate_landing(BOX, flight.contact_state)
    assert landing.tilt == pytest.approx(0.0, abs=1e-7)
    assert not landing.turning_to_upright and not landing.inside


def test_box_dropped_tilted_touches_corner_first():
    R = rotation_about_axis([1.0, 0.0, 0.0], 0.1) @ rotation_about_axis(Y, 0.2) @ UPRIGHT
    flight = simulate_flight(BOX, BoxState([0, 0, 0.5], R))
    corners = flight.contact_state.corners_world(BOX)
    heights = np.sort(corners[:, 2])
    assert heights[0] == pytest.approx(0.0, abs=1e-10)
    assert heights[1] > 1e-3  # a single corner, not an edge
    assert np.argmin(corners[:, 2]) == flight.contact_corner
    expected = 0.5 + (BOX.corners() @ R.T)[:, 2].min()  # centre height minus the lowest corner depth
    assert flight.contact_time == pytest.approx(math.sqrt(2 * expected / GRAVITY), rel=1e-9)


def test_tilted_in_plane_drop_matches_centre_above_lowest_point():
    tilt = 0.3
    R = rotation_about_axis(Y, tilt) @ UPRIGHT
    flight = simulate_flight(BOX, BoxState([0, 0, 0.5], R))
    drop = 0.5 - centre_above_lowest_point(BOX.size[2], BOX.size[0], tilt)
    assert flight.contact_time == pytest.approx(math.sqrt(2 * drop / GRAVITY), rel=1e-10)


def test_apex_time_is_vz_over_g_and_centre_is_ballistic():
    v0 = np.array([0.3, -0.1, 2.0])
    state = BoxState([0, 0, 0.5], HORIZONTAL, v0, [0.0, 6.0, 0.0])
    flight = simulate_flight(BOX, state)
    apex = v0[2] / GRAVITY
    assert flight.state_at(apex).velocity[2] == pytest.approx(0.0, abs=1e-12)
    times = np.linspace(0, flight.contact_time, 7)
    for t in times:
        expected = np.array([0.3 * t, -0.1 * t, 0.5 + 2.0 * t - 0.5 * GRAVITY * t * t])
        assert np.allclose(flight.state_at(t).position, expected, atol=1e-12)
    assert np.allclose(ballistic_position(state.position, v0, times)[:, 2], 0.5 + 2 * times - 4.905 * times**2)


def test_principal_axis_spin_is_a_steady_rotation():
    state = BoxState([0, 0, 1.0], HORIZONTAL, omega_world=[0.0, 9.0, 0.0])
    flight = simulate_flight(BOX, state)
    t = 0.8 * flight.contact_time
    assert np.allclose(flight.state_at(t).R_world_box, rotation_about_axis(Y, 9.0 * t), atol=1e-9)


@pytest.mark.parametrize("omega_body", [(3.0, 7.0, -2.0), (0.5, -0.2, 12.0), (10.0, 0.1, 0.1)])
def test_angular_momentum_and_energy_are_conserved(omega_body):
    R = rotation_about_axis([1.0, 2.0, 3.0], 0.7)
    state = BoxState([0, 0, 2.0], R, [0.1, 0, 1.0], R @ np.array(omega_body))
    flight = simulate_flight(BOX, state)
    L0, E0 = state.angular_momentum_world(BOX), state.rotational_energy(BOX)
    for t in np.linspace(0, flight.contact_time, 9):
        s = flight.state_at(t)
        assert np.linalg.norm(s.angular_momentum_world(BOX) - L0) <= 1e-8 * np.linalg.norm(L0)
        assert s.rotational_energy(BOX) == pytest.approx(E0, rel=1e-8)


def _off_axis_growth(axis: int) -> float:
    omega = np.full(3, 1e-3)
    omega[axis] = 10.0
    state = BoxState([0, 0, 2.2], np.eye(3), omega_world=omega)  # R = I: body and world rates coincide at t=0
    flight = simulate_flight(BOX, state)
    off = [np.delete(flight.state_at(t).omega_body, axis) for t in np.linspace(0, flight.contact_time, 200)]
    return max(np.linalg.norm(w) for w in off) / np.linalg.norm(np.delete(omega, axis))


def test_intermediate_axis_spin_is_unstable_and_major_minor_stable():
    inertia = np.diag(BOX.inertia)
    major, intermediate, minor = np.argmax(inertia), 3 - np.argmax(inertia) - np.argmin(inertia), np.argmin(inertia)
    assert (major, intermediate, minor) == (1, 2, 0)
    assert _off_axis_growth(intermediate) > 10.0
    assert _off_axis_growth(major) < 2.0
    assert _off_axis_growth(minor) < 2.0


def test_release_touching_or_below_the_table_is_refused():
    with pytest.raises(InvalidValueError, match="strictly above the table"):
        simulate_flight(BOX, BoxState([0, 0, BOX.size[2] / 2], HORIZONTAL))
    with pytest.raises(InvalidValueError, match="corner"):
        simulate_flight(BOX, BoxState([0, 0, 0.3], HORIZONTAL), table_height=0.5)


def test_state_at_outside_the_flight_is_refused():
    flight = simulate_flight(BOX, BoxState([0, 0, 0.5], HORIZONTAL))
    with pytest.raises(InvalidValueError, match="state_at"):
        flight.state_at(flight.contact_time + 0.01)
    with pytest.raises(InvalidValueError):
        flight.state_at(-0.001)


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"position": [0, 0, np.nan]}, "position must be finite"),
        ({"position": [0, 0]}, "position must have shape"),
        ({"R_world_box": np.diag([1.0, 1.0, 1.1])}, "orthonormal"),
        ({"R_world_box": np.diag([1.0, 1.0, -1.0])}, "det"),
        ({"omega_world": [0, np.inf, 0]}, "omega_world must be finite"),
    ],
)
def test_box_state_validation(kwargs, match):
    args = {"position": [0, 0, 1.0], "R_world_box": np.eye(3)} | kwargs
    with pytest.raises(InvalidValueError, match=match):
        BoxState(**args)


def test_quaternion_round_trip():
    rng = np.random.default_rng(3)
    for _ in range(50):
        R = rotation_about_axis(rng.normal(size=3), rng.uniform(-math.pi, math.pi))
        assert np.allclose(matrix_from_quaternion(quaternion_from_matrix(R)), R, atol=1e-12)


def test_the_default_tolerances_are_converged():
    """A tumbling flight at the default tolerances lands where a 100x tighter integration does (speed is
    the benchmark's business, accuracy this test's)."""
    state = BoxState([0, 0, 0.6], HORIZONTAL, [0, 0, 1.5], [0.2, 8.0, 0.1])
    default = simulate_flight(BOX, state)
    tight = simulate_flight(BOX, state, rtol=1e-12, atol=1e-14)
    assert default.contact_time == pytest.approx(tight.contact_time, abs=1e-9)
    assert default.contact_corner == tight.contact_corner
    assert np.allclose(default.contact_state.R_world_box, tight.contact_state.R_world_box, atol=1e-8)
    assert np.allclose(default.contact_state.omega_world, tight.contact_state.omega_world, atol=1e-7)
    R = default.contact_state.R_world_box
    assert np.allclose(R.T @ R, np.eye(3), atol=1e-12) and np.linalg.det(R) == pytest.approx(1.0, abs=1e-12)


sizes = st.floats(0.02, 0.3)
rates = st.floats(-15.0, 15.0)


@settings(max_examples=50, deadline=None)
@given(
    size=st.tuples(sizes, sizes, sizes),
    axis=st.tuples(st.floats(-1, 1), st.floats(-1, 1), st.floats(0.1, 1)),
    angle=st.floats(-math.pi, math.pi),
    omega=st.tuples(rates, rates, rates),
    vz=st.floats(-1.0, 3.0),
    lift=st.floats(0.01, 0.8),
)
def test_first_contact_is_the_first_time_a_corner_reaches_the_table(size, axis, angle, omega, vz, lift):
    box = Box(size=size)
    R = rotation_about_axis(axis, angle)
    z0 = -(box.corners() @ R.T)[:, 2].min() + lift
    state = BoxState([0, 0, z0], R, [0.2, -0.1, vz], omega)
    flight = simulate_flight(box, state)
    height, corner = lowest_corner(box, flight.contact_state)
    assert abs(height) < 1e-9 and corner == flight.contact_corner
    for t in np.linspace(0, flight.contact_time, 60)[:-1]:
        assert lowest_corner(box, flight.state_at(t))[0] > -1e-9
    L0 = state.angular_momentum_world(box)
    assert np.allclose(flight.contact_state.angular_momentum_world(box), L0,
                       rtol=0, atol=1e-8 * np.linalg.norm(L0) + 1e-15)
