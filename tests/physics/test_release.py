"""The inverse problem, checked against the full flight simulation, and the landing's sensitivity."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from flipopt.box import Box
from flipopt.errors import InfeasibleFlipError, InvalidValueError
from flipopt.physics import (
    DEFAULT_AIM,
    TURNS_TO_UPRIGHT,
    BoxState,
    FlipSpec,
    best_release,
    evaluate_landing,
    general_required_spin,
    late_release_state,
    nominal_release_orientation,
    release_solutions,
    rotation_about_axis,
    sensitivity,
    simulate_flight,
    solve_release,
    window_top_for_spin,
)
from flipopt.physics.paper import (
    paper_delta_h,
    paper_delta_theta,
    paper_required_omega,
    paper_t_fall_from_height,
    paper_theta0,
)

BOX = Box()
TOP = math.atan2(0.08, 0.20)


def _simulated_landing(box, solution, **kwargs):
    flight = simulate_flight(box, solution.release_state, **kwargs)
    return flight, evaluate_landing(box, flight.contact_state)


@pytest.mark.parametrize("turn", ["quarter", "half", "three-quarter"])
@pytest.mark.parametrize("vz", [0.0, 1.5])
def test_solution_lands_at_the_aim_in_the_full_simulation(turn, vz):
    spec = FlipSpec(turn)
    R = nominal_release_orientation(BOX, spec)
    solution = solve_release(BOX, spec, 0.5, R, vertical_velocity=vz)
    flight, landing = _simulated_landing(BOX, solution)
    assert landing.inside
    assert landing.tilt == pytest.approx(spec.aim * TOP, abs=1e-7)
    assert solution.predicted_tilt == pytest.approx(spec.aim * TOP, abs=1e-9)
    assert flight.contact_time == pytest.approx(solution.flight_time, abs=1e-9)
    assert solution.rotation == pytest.approx(spec.aimed_rotation(TOP), abs=1e-9)
    assert solution.impact_speed == pytest.approx(np.linalg.norm(flight.contact_state.velocity), rel=1e-9)
    assert solution.velocity.tolist() == [0.0, 0.0, vz]
    assert solution.spin_tolerance_low < 0 < solution.spin_tolerance_high


def test_solution_matches_the_planar_closed_form():
    spec = FlipSpec("quarter")
    solution = solve_release(BOX, spec, 0.4, nominal_release_orientation(BOX, spec), vertical_velocity=0.7)
    expected = general_required_spin(0.4, 0.08, 0.20, spec.aimed_rotation(TOP), DEFAULT_AIM * TOP,
                                     vertical_velocity=0.7)
    assert solution.spin == pytest.approx(expected, rel=1e-9)


@pytest.mark.parametrize("edge, tilt", [("low", TOP), ("high", 0.0)])
def test_spin_tolerances_take_the_landing_to_the_window_edges(edge, tilt):
    spec = FlipSpec("quarter")
    solution = solve_release(BOX, spec, 0.5, nominal_release_orientation(BOX, spec))
    tolerance = solution.spin_tolerance_low if edge == "low" else solution.spin_tolerance_high
    omega = solution.omega_world * (1 + tolerance)
    state = BoxState(solution.position, solution.R_world_box, solution.velocity, omega)
    landing = evaluate_landing(BOX, simulate_flight(BOX, state).contact_state)
    assert landing.tilt == pytest.approx(tilt, abs=1e-6)
    # the relative tolerance is about the tilt distance to the edge over the rotation
    assert abs(tolerance) == pytest.approx(abs(DEFAULT_AIM * TOP - tilt) / solution.rotation, rel=0.1)
    # just beyond the edge: out of the window
    state = BoxState(solution.position, solution.R_world_box, solution.velocity,
                     omega * (1 + 0.01 * np.sign(tolerance)))
    assert not evaluate_landing(BOX, simulate_flight(BOX, state).contact_state).inside


def test_more_flight_time_needs_less_spin():
    spec = FlipSpec("three-quarter")
    R = nominal_release_orientation(BOX, spec)
    spins = [s.spin for s in release_solutions(BOX, spec, 0.5, R, [0.0, 1.0, 2.0])]
    assert len(spins) == 3 and spins[0] > spins[1] > spins[2]


def test_best_release_has_the_largest_spin_tolerance():
    spec = FlipSpec("quarter")
    R = nominal_release_orientation(BOX, spec)
    velocities = [0.0, 1.0, 2.0]
    best = best_release(BOX, spec, 0.4, R, velocities)
    for other in release_solutions(BOX, spec, 0.4, R, velocities):
        assert best.spin_tolerance >= other.spin_tolerance - 1e-4  # ties go to the lower impact speed


def test_too_little_spin_allowed_is_infeasible_with_the_spin_needed():
    spec = FlipSpec("three-quarter")
    with pytest.raises(InfeasibleFlipError) as refused:
        solve_release(BOX, spec, 0.5, nominal_release_orientation(BOX, spec), max_spin=5.0)
    needed = solve_release(BOX, spec, 0.5, nominal_release_orientation(BOX, spec)).spin
    assert refused.value.quantity == "spin" and refused.value.limit == 5.0
    assert refused.value.value == pytest.approx(needed, rel=1e-6)
    assert refused.value.asked_rotation_rad == pytest.approx(spec.aimed_rotation(TOP))
    with pytest.raises(InfeasibleFlipError) as refused:
        best_release(BOX, spec, 0.5, nominal_release_orientation(BOX, spec), [0.0, 0.5], max_spin=5.0)
    assert refused.value.quantity == "spin" and refused.value.limit == 5.0


def test_release_too_low_for_the_landing_is_infeasible():
    spec = FlipSpec("quarter")
    R = nominal_release_orientation(BOX, spec)  # horizontal: centre 0.04 above its lowest point
    with pytest.raises(InfeasibleFlipError, match="release higher or throw upward"):
        solve_release(BOX, spec, 0.06, R)
    # thrown upward from the same height it works
    solution = solve_release(BOX, spec, 0.06, R, vertical_velocity=1.5)
    assert _simulated_landing(BOX, solution)[1].inside


def test_inconsistent_orientation_and_bad_arguments_are_refused():
    R_horizontal = nominal_release_orientation(BOX, FlipSpec("quarter"))
    with pytest.raises(InvalidValueError, match="far from the 'half' flip"):
        solve_release(BOX, FlipSpec("half"), 0.5, R_horizontal)
    with pytest.raises(InvalidValueError, match="spin_axis 0 is the upright axis"):
        solve_release(BOX, FlipSpec("quarter"), 0.5, R_horizontal, spin_axis=0)
    with pytest.raises(InvalidValueError, match="every corner must be above"):
        solve_release(BOX, FlipSpec("quarter"), 0.03, R_horizontal)
    tilted_axis = rotation_about_axis([1.0, 0, 0], 0.3) @ R_horizontal
    with pytest.raises(InvalidValueError, match="off horizontal"):
        solve_release(BOX, FlipSpec("quarter"), 0.5, tilted_axis)
    with pytest.raises(InvalidValueError, match="max_spin"):
        solve_release(BOX, FlipSpec("quarter"), 0.5, R_horizontal, max_spin=-1.0)


def test_spin_direction_follows_the_release_orientation():
    spec = FlipSpec("quarter")
    # release tilted 10 deg short of horizontal on the other side: the solver spins the other way
    R = rotation_about_axis([0, 1.0, 0], math.pi) @ nominal_release_orientation(BOX, spec)
    R = rotation_about_axis([0, 1.0, 0], math.radians(10)) @ R
    solution = solve_release(BOX, spec, 0.5, R)
    landing = _simulated_landing(BOX, solution)[1]
    assert landing.inside and landing.tilt == pytest.approx(DEFAULT_AIM * TOP, abs=1e-7)
    assert abs(solution.rotation - spec.aimed_rotation(TOP)) == pytest.approx(math.radians(10), abs=1e-6)


def test_sensitivity_matches_a_direct_perturbation():
    spec = FlipSpec("quarter")
    solution = solve_release(BOX, spec, 0.5, nominal_release_orientation(BOX, spec), horizontal_velocity=(0.05, 0.0))
    state = solution.release_state
    sens = sensitivity(BOX, state)
    assert sens.signed_tilt == pytest.approx(DEFAULT_AIM * TOP, abs=1e-6)
    # more spin: less tilt left, about the flight time per rad/s
    assert sens.per_spin == pytest.approx(-solution.flight_time, rel=0.1)

    def tilt(s):
        return evaluate_landing(BOX, simulate_flight(BOX, s).contact_state).signed_tilt

    delta = 0.01
    spun = BoxState(state.position, state.R_world_box, state.velocity, state.omega_world * (1 + delta / solution.spin))
    assert tilt(spun) - sens.signed_tilt == pytest.approx(sens.per_spin * delta, rel=0.02)
    late = late_release_state(state, 0.002)
    assert tilt(late) - sens.signed_tilt == pytest.approx(sens.per_release_time * 0.002, rel=0.02)
    assert sens.per_release_time == pytest.approx(-solution.spin, rel=0.05)  # late: turned on by omega dt
    for i in range(3):
        v = state.velocity.copy()
        v[i] += delta
        pushed = BoxState(state.position, state.R_world_box, v, state.omega_world)
        assert tilt(pushed) - sens.signed_tilt == pytest.approx(sens.per_velocity[i] * delta, rel=0.05, abs=1e-6)
    assert sens.per_velocity[2] < 0  # thrown faster upward: longer flight, more rotation
    assert abs(sens.per_velocity[1]) < 1e-6  # along the spin axis: no effect


def test_sensitivity_refuses_a_state_without_spin():
    with pytest.raises(InvalidValueError, match="spin"):
        sensitivity(BOX, BoxState([0, 0, 0.5], np.eye(3)))


@settings(max_examples=25, deadline=None)
@given(
    size=st.tuples(st.floats(0.02, 0.3), st.floats(0.02, 0.3), st.floats(0.02, 0.3)),
    turn=st.sampled_from(["quarter", "half", "three-quarter"]),
    aim=st.floats(0.3, 0.95),
    lift=st.floats(0.2, 0.8),
    vz=st.floats(0.0, 2.0),
    yaw=st.floats(-math.pi, math.pi),
)
def test_solutions_for_random_boxes_land_in_the_window_in_the_full_simulation(size, turn, aim, lift, vz, yaw):
    box = Box(size=size)
    spec = FlipSpec(turn, aim=aim)
    R = nominal_release_orientation(box, spec, yaw=yaw)
    height = max(box.size) / 2 + lift
    try:
        solution = solve_release(box, spec, height, R, vertical_velocity=vz, max_spin=60.0)
    except InfeasibleFlipError:
        # e.g. a near-cubic box released low: refused, which is right; the property is about what is returned
        assume(False)
    assert solution.window_top == pytest.approx(window_top_for_spin(box))
    landing = _simulated_landing(box, solution)[1]
    assert landing.inside
    assert landing.tilt == pytest.approx(aim * solution.window_top, abs=1e-6)


def test_grid_scan_finds_the_same_spin_as_the_guided_search():
    from flipopt.physics import release as rel

    spec = FlipSpec("three-quarter", aim=DEFAULT_AIM)
    R = nominal_release_orientation(BOX, spec)
    solution = solve_release(BOX, spec, 0.5, R, vertical_velocity=0.5)
    n = solution.omega_world / solution.spin
    base = rel._SteadyFlight(BOX, solution.position, R, solution.velocity, n, 1.0, 0.0, 9.81)
    target = DEFAULT_AIM * TOP
    found = rel._scan_aimed_spin(base, 0, 30.0, target, spec.aimed_rotation(TOP))
    assert found is not None and found.spin == pytest.approx(solution.spin, rel=1e-9)
    assert rel._scan_aimed_spin(base, 0, 0.9 * solution.spin, target, spec.aimed_rotation(TOP)) is None


def test_aiming_at_the_window_top_leaves_no_low_tolerance_but_the_whole_window_above():
    spec = FlipSpec("quarter", aim=1.0)
    solution = solve_release(BOX, spec, 0.5, nominal_release_orientation(BOX, spec))
    assert solution.spin_tolerance_low == pytest.approx(0.0, abs=1e-9)
    assert solution.spin_tolerance_high == pytest.approx(TOP / solution.rotation, rel=0.1)


@pytest.mark.parametrize("turn", ["quarter", "half", "three-quarter"])
def test_released_at_rest_and_aimed_at_the_window_top_the_solver_is_the_papers_closed_form(turn):
    """The paper's section III: landing at theta0 = atan(W/H), the centre falls dh = h_c - sqrt(W^2+H^2)/2
    in t_fall = sqrt(2 dh / g) while the box turns Delta theta = turn - theta0 at omega = Delta theta / t_fall
    (for the three-quarter turn the paper's 3 pi/2 - theta0)."""
    box = Box(size=(0.20, 0.06, 0.06))
    width, height, centre = 0.06, 0.20, 0.5
    spec = FlipSpec(turn, aim=1.0)
    solution = solve_release(box, spec, centre, nominal_release_orientation(box, spec))
    theta0 = paper_theta0(width, height)
    t_fall = paper_t_fall_from_height(paper_delta_h(centre - height / 2, width, height))
    assert solution.window_top == pytest.approx(theta0, rel=1e-12)
    landing = _simulated_landing(box, solution)[1]
    assert 0 < landing.tilt <= math.atan(width / height) + 1e-9  # in the window, at its top (the edge)
    assert landing.tilt == pytest.approx(theta0, abs=1e-7)
    assert solution.flight_time == pytest.approx(t_fall, rel=1e-7)
    assert solution.rotation == pytest.approx(TURNS_TO_UPRIGHT[turn] - theta0, rel=1e-7)
    assert solution.spin == pytest.approx((TURNS_TO_UPRIGHT[turn] - theta0) / t_fall, rel=1e-6)
    if turn == "three-quarter":
        assert solution.rotation == pytest.approx(paper_delta_theta(width, height), rel=1e-7)
        assert solution.spin == pytest.approx(paper_required_omega(centre - height / 2, width, height), rel=1e-6)
