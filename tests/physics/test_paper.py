"""The paper's equations and numbers, and the general model that drops its H/2 assumption."""

from __future__ import annotations

import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from flipopt.errors import InfeasibleFlipError, InvalidValueError
from flipopt.physics import (
    GRAVITY,
    centre_above_lowest_point,
    fall_time,
    general_delta_h,
    general_required_spin,
    paper_delta_h,
    paper_delta_theta,
    paper_follow_through_angle,
    paper_required_omega,
    paper_t_fall_from_height,
    paper_t_fall_from_spin,
    paper_theta0,
    paper_throw_duration,
)

W, H = 0.06, 0.20  # docs/physics.md's case: a 0.06 x 0.06 x 0.20 m box, centre 0.5 m above the table, from rest
CENTRE = 0.5


def test_paper_equations_as_printed():
    theta0 = paper_theta0(W, H)
    assert theta0 == pytest.approx(math.atan(0.3))
    assert paper_delta_theta(W, H) == pytest.approx(1.5 * math.pi - theta0)
    assert paper_delta_theta(W, H, theta=0.0) == pytest.approx(2 * math.pi - theta0)
    assert paper_t_fall_from_spin(3.0, 6.0) == 0.5
    assert paper_delta_h(0.3, W, H) == pytest.approx(0.3 + 0.1 - math.hypot(W, H) / 2)
    assert paper_t_fall_from_height(0.5) == pytest.approx(math.sqrt(1.0 / GRAVITY))
    assert paper_throw_duration(math.pi / 2, 10.0) == pytest.approx(math.pi / 10)
    assert paper_follow_through_angle(0.2, 10.0, 0.0) == pytest.approx(1.0)  # uniform acceleration: w t / 2
    assert paper_follow_through_angle(0.2, 10.0, 0.02) == pytest.approx(0.5 * 0.22 * 11.0)


def test_two_fall_times_agree_at_the_required_omega():
    h_i = 0.4
    omega = paper_required_omega(h_i, W, H)
    assert paper_t_fall_from_spin(paper_delta_theta(W, H), omega) == pytest.approx(
        paper_t_fall_from_height(paper_delta_h(h_i, W, H))
    )


@pytest.mark.parametrize("turn, expected", [(0.5 * math.pi, 4.5), (math.pi, 10.0), (1.5 * math.pi, 15.6)])
def test_notes_numbers_come_from_the_paper_formula_with_the_bottom_h_over_2_below_the_centre(turn, expected):
    theta0 = paper_theta0(W, H)
    h_i = CENTRE - H / 2  # the paper's assumption: centre H/2 above the bottom
    omega = paper_required_omega(h_i, W, H, delta_theta=turn - theta0)
    assert round(omega, 1) == expected
    # the general model given the centre height agrees at any release orientation
    assert general_required_spin(CENTRE, W, H, turn - theta0, theta0) == pytest.approx(omega, rel=1e-12)


def test_paper_formula_with_the_bottom_of_a_horizontal_box_gives_less_spin():
    theta0 = paper_theta0(W, H)
    h_i = CENTRE - W / 2  # the bottom of the box actually held horizontal
    omega = paper_required_omega(h_i, W, H)
    assert omega == pytest.approx(14.35, abs=0.01)  # the paper's formula believes the centre is 0.07 m higher
    assert general_required_spin(CENTRE, W, H, 1.5 * math.pi - theta0, theta0) == pytest.approx(15.57, abs=0.01)


@settings(max_examples=50, deadline=None)
@given(w=st.floats(0.02, 0.3), h=st.floats(0.02, 0.3), h_i=st.floats(0.2, 1.5))
def test_general_delta_h_is_the_papers_for_an_upright_box_and_differs_by_h_minus_w_over_2_horizontal(w, h, h_i):
    assert general_delta_h(h_i, w, h, release_tilt=0.0) == pytest.approx(paper_delta_h(h_i, w, h), abs=1e-12)
    assert paper_delta_h(h_i, w, h) - general_delta_h(h_i, w, h, release_tilt=math.pi / 2) == pytest.approx(
        (h - w) / 2, abs=1e-12
    )


@settings(max_examples=50, deadline=None)
@given(w=st.floats(0.02, 0.3), h=st.floats(0.02, 0.3))
def test_centre_above_lowest_point_limits(w, h):
    assert centre_above_lowest_point(w, h, 0.0) == pytest.approx(h / 2)
    assert centre_above_lowest_point(w, h, math.pi / 2) == pytest.approx(w / 2)
    assert centre_above_lowest_point(w, h, math.atan(w / h)) == pytest.approx(math.hypot(w, h) / 2)
    # the window's top is where the centre is highest above the support corner
    for tilt in (0.3 * math.atan(w / h), 1.3 * math.atan(w / h)):
        assert centre_above_lowest_point(w, h, tilt) <= math.hypot(w, h) / 2 + 1e-15


def test_fall_time_closed_forms():
    assert fall_time(0.3) == pytest.approx(math.sqrt(2 * 0.3 / GRAVITY))
    v = 2.0
    t = fall_time(0.3, v)
    assert 0.3 + v * t - 0.5 * GRAVITY * t * t == pytest.approx(0.0, abs=1e-12)
    assert t > 2 * v / GRAVITY  # goes up first, apex at v/g
    assert fall_time(-0.1, 2.0) > 0  # below the landing height but thrown up
    with pytest.raises(InfeasibleFlipError) as refused:
        fall_time(-0.1, 0.0)
    assert (refused.value.quantity, refused.value.value, refused.value.limit) == ("fall height", -0.1, 0.0)


def test_invalid_inputs_are_refused():
    with pytest.raises(InvalidValueError, match="width"):
        paper_theta0(0.0, 0.2)
    with pytest.raises(InvalidValueError, match="omega_i"):
        paper_t_fall_from_spin(1.0, -2.0)
    with pytest.raises(InfeasibleFlipError) as refused:
        paper_t_fall_from_height(-0.1)
    assert (refused.value.quantity, refused.value.value, refused.value.limit) == ("fall height", -0.1, 0.0)
