"""Cylinders (issue 13): inertia, reach and free flight against closed forms, first contact on the rim,
the landing window atan(D/L)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.optimize import brentq

from flipopt.box import Box
from flipopt.errors import InvalidValueError
from flipopt.physics import GRAVITY, BoxState, evaluate_landing, lowest_corner, rotation_about_axis, simulate_flight

CAN = Box.cylinder(0.066, 0.101, 0.349)  # the YCB tomato soup can
Y = np.array([0.0, 1.0, 0.0])
UPRIGHT = rotation_about_axis(Y, -math.pi / 2)  # the can's axis (box x) along world +z


def test_a_cylinder_is_the_one_inscribed_in_its_box_along_x():
    assert CAN.size == (0.101, 0.066, 0.066) and CAN.is_cylinder and CAN.longest_axis == 0
    assert "cylinder 66 mm across, 101 mm long, 349 g" == CAN.describe()


def test_bad_cylinders_are_refused_saying_why():
    with pytest.raises(InvalidValueError, match="no longer than it is wide"):
        Box.cylinder(0.1, 0.08, 0.3)
    with pytest.raises(InvalidValueError, match="equal diameters"):
        Box((0.1, 0.05, 0.06), 0.3, shape="cylinder")
    with pytest.raises(InvalidValueError, match="box, cylinder"):
        Box(shape="sphere")


def test_the_inertia_is_the_volume_integral():
    # a midpoint-rule integral of r^2 dm over the cylinder's volume, against the closed forms
    n = 240
    r, length = 0.033, 0.101
    u = (np.arange(n) + 0.5) / n
    y, z = np.meshgrid((2 * u - 1) * r, (2 * u - 1) * r)
    inside = y**2 + z**2 <= r * r
    y, z = y[inside], z[inside]
    x = (2 * u - 1) * 0.5 * length
    dm = CAN.mass / (len(y) * n)
    about_axis = dm * n * float(np.sum(y**2 + z**2))
    transverse = dm * (n * float(np.sum(z**2)) + len(y) * float(np.sum(x**2)))
    assert np.diag(CAN.inertia) == pytest.approx([about_axis, transverse, transverse], rel=2e-3)
    assert CAN.inertia[0, 0] == pytest.approx(0.5 * 0.349 * r * r)


@settings(max_examples=60)
@given(st.floats(-math.pi, math.pi), st.floats(-math.pi, math.pi), st.floats(-math.pi, math.pi))
def test_the_reach_along_a_direction_is_the_farthest_rim_point(a, b, c):
    R = rotation_about_axis([0, 0, 1.0], a) @ rotation_about_axis([0, 1.0, 0], b) @ rotation_about_axis([1.0, 0, 0], c)
    d = np.array([math.cos(b) * math.cos(a), math.sin(a), math.sin(b + c)])
    d /= np.linalg.norm(d)
    phi = np.linspace(0, 2 * math.pi, 20001)
    rims = [np.column_stack([np.full_like(phi, x), 0.033 * np.cos(phi), 0.033 * np.sin(phi)])
            for x in (-0.0505, 0.0505)]
    farthest = max(float(np.max(rim @ R.T @ d)) for rim in rims)
    assert CAN.extent_along(R, d) == pytest.approx(farthest, abs=1e-7)
    assert CAN.extent_along(R, d) <= Box(CAN.size).extent_along(R, d) + 1e-12  # the box bounds it


def test_a_spinning_cylinder_keeps_its_axial_rate_and_turns_its_transverse_one():
    # a symmetric top (I_y = I_z): w_x stays, (w_y, w_z) turns at -(I_y - I_x) / I_y w_x in the body frame
    w0 = np.array([1.5, 4.0, 0.0])
    state = BoxState([0, 0, 2.0], np.eye(3), omega_world=w0)
    flight = simulate_flight(CAN, state)
    t = 0.5 * flight.contact_time
    w = flight.state_at(t).omega_body
    ix, iy, _ = np.diag(CAN.inertia)
    rate = (iy - ix) / iy * w0[0]
    assert w == pytest.approx([w0[0], 4.0 * math.cos(rate * t), -4.0 * math.sin(rate * t)], abs=1e-6)


def test_a_cylinder_spinning_in_its_tipping_plane_touches_on_its_rim_when_the_closed_form_says():
    # spin about the transverse y axis from upside-down-tilted: the lowest point is a rim point, at
    # z = c(t) - (L/2)|cos th(t)| - r|sin th(t)|, th the angle of the axis from vertical
    spin, h, v = 3.5, 0.35, 0.4
    th0 = 1.2
    R0 = rotation_about_axis(Y, th0) @ UPRIGHT
    state = BoxState([0.5, 0.1, h], R0, [0, 0, v], spin * Y)
    flight = simulate_flight(CAN, state)

    def height(t: float) -> float:
        th = th0 + spin * t
        return h + v * t - 0.5 * GRAVITY * t * t - 0.0505 * abs(math.cos(th)) - 0.033 * abs(math.sin(th))

    expected = brentq(height, 0.05, 0.6)
    assert flight.contact_time == pytest.approx(expected, abs=1e-7)
    height_at_contact, _ = lowest_corner(CAN, flight.contact_state)
    assert height_at_contact == pytest.approx(0.0, abs=1e-9)


def test_the_landing_window_is_atan_of_diameter_over_length():
    R = rotation_about_axis(Y, 0.3) @ UPRIGHT
    state = BoxState([0, 0, 0.06], R, [0, 0, -1.0], -2.0 * Y)
    landing = evaluate_landing(CAN, state)
    assert landing.window_top == pytest.approx(math.atan2(0.066, 0.101))
    assert landing.width == pytest.approx(0.066) and landing.height == pytest.approx(0.101)
    # whatever way it tips, the base is the disc: its width is the diameter, never the box's diagonal
    tipped = rotation_about_axis([1.0, 1.0, 0.0], 0.3) @ UPRIGHT
    assert evaluate_landing(CAN, BoxState([0, 0, 0.06], tipped)).width == pytest.approx(0.066)
