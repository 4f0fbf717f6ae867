"""Non-uniform density (a centre-of-mass offset): inertia against closed forms, free flight of the centre
of mass, conservation with products of inertia, and the landing window of each end and edge."""

from __future__ import annotations

import dataclasses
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
    evaluate_landing,
    rotation_about_axis,
    simulate_flight,
    window_top_for_spin,
    window_top_upright,
)

SIZE = (0.20, 0.05, 0.08)
MASS = 0.2
Y = np.array([0.0, 1.0, 0.0])


def test_contents_settled_in_one_half_have_the_half_boxs_inertia():
    """All the mass in the half x > 0 of the box, uniformly: the centre of mass is L/4 along x and the
    inertia about it is that of a uniform box of half the length (the model is exact here)."""
    length, width, height = SIZE
    box = Box(SIZE, MASS, com_offset=(length / 4, 0.0, 0.0))
    half = Box((length / 2, width, height), MASS)
    assert np.allclose(box.inertia, half.inertia, rtol=1e-12, atol=0)


def test_an_offset_on_two_axes_gives_the_products_of_inertia_of_the_parallel_axis_theorem():
    c = np.array([0.02, 0.0, 0.01])
    box = Box(SIZE, MASS, com_offset=tuple(c))
    uniform = Box(SIZE, MASS).inertia
    assert box.inertia[0, 2] == pytest.approx(MASS * c[0] * c[2])
    assert np.allclose(box.inertia + MASS * (c @ c * np.eye(3) - np.outer(c, c)), uniform, atol=1e-15)
    assert box.inertia[0, 1] == box.inertia[1, 2] == 0.0


def test_no_offset_leaves_the_uniform_box_unchanged():
    box = Box(SIZE, MASS, com_offset=(0.0, -0.0, 0.0))
    assert not box.has_com_offset and box == Box(SIZE, MASS)
    assert np.array_equal(box.inertia, np.diag(np.diag(box.inertia)))
    assert "centre of mass" not in box.describe()
    assert Box(SIZE, MASS, com_offset=(0.015, 0, 0)).describe().endswith("centre of mass at (15, 0, 0) mm")


@pytest.mark.parametrize("offset, match", [
    ((0.11, 0.0, 0.0), "outside the box 200 x 50 x 80 mm"),
    ((0.0, 0.0, -0.04), "outside"),
    ((0.095, 0.0, 0.0), "too far from the centre for flipopt's inertia model"),
    ((0.0, 0.0), "three finite lengths"),
    ((0.0, math.nan, 0.0), "three finite lengths"),
    (("a", 0.0, 0.0), "three finite lengths"),
])
def test_an_offset_outside_the_body_or_with_no_rigid_inertia_is_refused(offset, match):
    with pytest.raises(InvalidValueError, match=match):
        Box(SIZE, MASS, com_offset=offset)


def test_a_cylinders_offset_must_lie_inside_its_round_section():
    Box.cylinder(0.066, 0.101, 0.349, com_offset=(0.015, 0.008, 0.0))
    with pytest.raises(InvalidValueError, match="outside the cylinder 66 mm across"):
        Box.cylinder(0.066, 0.101, 0.349, com_offset=(0.0, 0.025, 0.025))  # inside its box, not the cylinder


def test_the_centre_of_mass_flies_the_parabola_and_the_centre_turns_about_it():
    box = Box(SIZE, MASS, com_offset=(0.02, 0.0, 0.01))
    R = rotation_about_axis([0.3, 1.0, 0.2], 0.7)
    state = BoxState([0.0, 0.0, 1.5], R, [0.1, -0.2, 0.5], [0.5, 4.0, -1.0])
    flight = simulate_flight(box, state)
    com0, v0 = state.com_world(box), state.com_velocity(box)
    uniform = simulate_flight(Box(SIZE, MASS), state)
    for t in np.linspace(0.0, flight.contact_time, 7):
        s = flight.state_at(t)
        assert np.allclose(s.com_world(box), ballistic_position(com0, v0, t), atol=1e-12)
        assert np.allclose(s.com_velocity(box), v0 + np.array([0, 0, -GRAVITY * t]), atol=1e-12)
    later = min(0.3, flight.contact_time)
    assert np.linalg.norm(uniform.state_at(later).position - flight.state_at(later).position) > 5e-3


@settings(max_examples=30, deadline=None)
@given(offset=st.tuples(st.floats(-0.03, 0.03), st.floats(-0.008, 0.008), st.floats(-0.012, 0.012)),
       omega=st.tuples(st.floats(-12, 12), st.floats(-12, 12), st.floats(-12, 12)),
       angle=st.floats(-math.pi, math.pi))
def test_angular_momentum_about_the_centre_of_mass_and_energy_are_conserved(offset, omega, angle):
    box = Box(SIZE, MASS, com_offset=offset)
    R = rotation_about_axis([1.0, 2.0, 3.0], angle)
    state = BoxState([0, 0, 2.0], R, [0.1, 0, 1.0], omega)
    flight = simulate_flight(box, state)
    L0, E0 = state.angular_momentum_world(box), state.rotational_energy(box)
    for t in np.linspace(0, flight.contact_time, 5):
        s = flight.state_at(t)
        assert np.linalg.norm(s.angular_momentum_world(box) - L0) <= 1e-8 * np.linalg.norm(L0) + 1e-15
        assert s.rotational_energy(box) == pytest.approx(E0, rel=1e-7, abs=1e-15)


def test_from_com_inverts_com_world_and_com_velocity():
    box = Box(SIZE, MASS, com_offset=(0.02, 0.005, -0.01))
    R = rotation_about_axis([0.2, -1.0, 0.5], 1.1)
    state = BoxState([0.4, 0.1, 0.9], R, [0.3, 0.0, -1.0], [1.0, 2.0, 3.0])
    back = BoxState.from_com(box, state.com_world(box), R, state.com_velocity(box), state.omega_world)
    assert np.allclose(back.position, state.position, atol=1e-15)
    assert np.allclose(back.velocity, state.velocity, atol=1e-15)


def _standing(up: int) -> np.ndarray:
    """Box x along world +z (up = +1) or -z (up = -1), box y along world y."""
    return rotation_about_axis(Y, -up * math.pi / 2)


@pytest.mark.parametrize("up", [1, -1])
@pytest.mark.parametrize("offset", [(0.02, 0.0, 0.01), (-0.03, 0.0, 0.015), (0.0, 0.0, -0.012)])
def test_at_the_window_top_the_centre_of_mass_is_over_the_landing_edge(up, offset):
    """Tilt the standing box back about world y by its window's top: its centre of mass lies straight
    above the bottom edge it stands on, and a hair less tilt keeps it over the face."""
    box = Box(SIZE, MASS, com_offset=offset)
    R_up = _standing(up)
    top = window_top_upright(box, R_up, Y)
    R = rotation_about_axis(Y, -top) @ R_up
    state = BoxState([0, 0, 1.0], R, omega_world=Y * 3.0)
    corners = state.corners_world(box)
    edge = corners[np.isclose(corners[:, 2], corners[:, 2].min(), atol=1e-12)]  # the bottom edge's two corners
    assert len(edge) == 2
    assert state.com_world(box)[0] == pytest.approx(edge[0, 0], abs=1e-12)
    landing = evaluate_landing(box, state)
    assert landing.turning_to_upright and landing.tilt == pytest.approx(top, abs=1e-12)
    assert landing.window_top == pytest.approx(top, abs=1e-12)
    # spinning about +y the box leans to world -x, which is box +z standing on box -x (up = +1), box -z
    # standing on +x: the centre of mass lies up * c_x above the face's middle, up * c_z towards the edge
    expected = math.atan2(0.5 * SIZE[2] - up * offset[2], 0.5 * SIZE[0] + up * offset[0])
    assert top == pytest.approx(expected, abs=1e-12)


def test_the_heavy_end_down_has_the_wider_window_and_window_top_for_spin_the_narrowest():
    box = Box(SIZE, MASS, com_offset=(0.03, 0.0, 0.0))  # heavy towards box +x
    heavy_down, heavy_up = window_top_upright(box, _standing(-1), Y), window_top_upright(box, _standing(1), Y)
    uniform = math.atan2(SIZE[2], SIZE[0])
    assert heavy_down == pytest.approx(math.atan2(0.04, 0.07)) and heavy_up == pytest.approx(math.atan2(0.04, 0.13))
    assert heavy_down > uniform > heavy_up
    assert window_top_for_spin(box, 1, 0) == pytest.approx(heavy_up)
    assert window_top_for_spin(Box(SIZE, MASS), 1, 0) == uniform


def test_replace_keeps_the_offset_validated():
    with pytest.raises(InvalidValueError, match="outside"):
        dataclasses.replace(Box(SIZE, MASS), com_offset=(0.2, 0.0, 0.0))


def test_seen_from_above_the_ends_of_a_lying_box_look_alike():
    """A half turn about the vertical turns an offset along box x or y end for end; along z it stays."""
    box = Box(SIZE, MASS, com_offset=(0.02, 0.004, -0.01))
    assert box.seen_from_above().com_offset == (0.0, 0.0, -0.01)
    assert Box(SIZE, MASS, com_offset=(0.0, 0.0, 0.01)).seen_from_above().com_offset == (0.0, 0.0, 0.01)
    uniform = Box(SIZE, MASS)
    assert uniform.seen_from_above() is uniform


@pytest.mark.parametrize("up", [1, -1])
def test_the_point_at_rest_is_where_the_centre_stands_after_turning_about_the_landing_edge(up):
    """A box heavy at one end touching down tilted 25 deg (past the shape's 21.8 deg, inside the heavy end's
    window) and turning about the edge to stand: its centre ends over the face's middle."""
    from flipopt.physics.edge_impact import rest_point

    box = Box(SIZE, MASS, com_offset=(0.03 * -up, 0.0, 0.0))  # heavy at the end that lands
    R_up = _standing(up)
    standing = np.array([0.6, 0.2, 0.5 * SIZE[0]])
    edge = standing + np.array([-0.5 * SIZE[2], 0.0, -0.5 * SIZE[0]])  # the leading edge, world -x side
    tilt = math.radians(25.0)
    turn = rotation_about_axis(Y, -tilt)
    contact = BoxState(edge + turn @ (standing - edge), turn @ R_up, omega_world=Y * 3.0)
    assert evaluate_landing(box, contact).inside
    assert rest_point(box, contact, 1) == pytest.approx(standing[:2], abs=1e-12)
