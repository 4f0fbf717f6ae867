"""The predicted tolerances: the search against closed forms, and each tolerance is what it says."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from flipopt.box import Box, BoxPose
from flipopt.physics import BoxState, FlipSpec, simulate_flight
from flipopt.physics.standing import BAND_IMPACTS_M_S, BAND_SPINS_RAD_S, standing_band
from flipopt.held_box import box_state_at
from flipopt.problem import PlanRequest
from flipopt.planners.registry import get_planner
from flipopt.tolerance import (
    CELL_ERRORS,
    RESOLUTION,
    SEARCH_LIMITS,
    landing_margin,
    largest_error,
    predict_tolerance,
    survives,
    tolerance_ratio,
    with_tolerance,
)


@settings(max_examples=60, deadline=None)
@given(edge=st.floats(1e-3, 0.9), resolution=st.floats(1e-5, 1e-3))
def test_the_search_finds_the_edge_of_a_linear_margin(edge, resolution):
    found = largest_error(lambda x: 1.0 - x / edge, 1.0, resolution)
    assert edge - resolution <= found <= edge


def test_the_search_bisects_where_the_margin_falls_off_a_cliff():
    """-inf beyond 0.2 (a box that lands turning away): still found to the resolution."""
    found = largest_error(lambda x: 1.0 if x <= 0.2 else -math.inf, 1.0, 1e-4)
    assert 0.2 - 1e-4 <= found <= 0.2


def test_the_search_reports_zero_and_the_limit():
    assert largest_error(lambda x: -1.0, 1.0, 1e-3) == 0.0
    assert largest_error(lambda x: 1.0 + x, 0.05, 1e-4) == 0.05


def test_the_band_is_the_measured_grid_at_its_points_and_between_them():
    from flipopt.physics.standing import _BAND_DEG

    for (spin, impact), (lo, hi) in _BAND_DEG.items():
        band = standing_band(spin, impact)
        assert math.degrees(band.lowest) == pytest.approx(lo) and math.degrees(band.highest) == pytest.approx(hi)
    mid = standing_band(0.5 * (BAND_SPINS_RAD_S[0] + BAND_SPINS_RAD_S[1]), BAND_IMPACTS_M_S[0])
    a = standing_band(BAND_SPINS_RAD_S[0], BAND_IMPACTS_M_S[0])
    b = standing_band(BAND_SPINS_RAD_S[1], BAND_IMPACTS_M_S[0])
    assert mid.lowest == pytest.approx(0.5 * (a.lowest + b.lowest)) and not mid.extrapolated
    assert standing_band(10.0, 1.0).extrapolated


@pytest.fixture(scope="module")
def plan(robot):
    return get_planner("ik")(robot).plan(PlanRequest(Box(), BoxPose(0.6, 0.1, 0.3), flip=FlipSpec("quarter")))


@pytest.fixture(scope="module")
def tolerance(robot, plan):
    return predict_tolerance(robot, plan)


def test_each_tolerance_is_what_it_says(robot, plan, tolerance):
    """An error just inside each tolerance still lands in the band; one just beyond it does not."""
    s0 = plan.box_state
    T = plan.T_link7_box
    axis = T[:3, plan.request.box.longest_axis]

    def shifted(d):
        T2 = T.copy()
        T2[:3, 3] += d * axis
        return box_state_at(robot, plan.trajectory, T2, plan.release_time)

    cases = {
        "spin_low": (tolerance.spin_low_pct / 100, RESOLUTION["spin"], SEARCH_LIMITS["spin"],
                     lambda e: BoxState(s0.position, s0.R_world_box, s0.velocity, (1 - e) * s0.omega_world)),
        "spin_high": (tolerance.spin_high_pct / 100, RESOLUTION["spin"], SEARCH_LIMITS["spin"],
                      lambda e: BoxState(s0.position, s0.R_world_box, s0.velocity, (1 + e) * s0.omega_world)),
        "early": (tolerance.early_ms / 1e3, RESOLUTION["time_s"], SEARCH_LIMITS["time_s"],
                  lambda dt: box_state_at(robot, plan.trajectory, T, plan.release_time - dt)),
        "late": (tolerance.late_ms / 1e3, RESOLUTION["time_s"], SEARCH_LIMITS["time_s"],
                 lambda dt: box_state_at(robot, plan.trajectory, T, plan.release_time + dt)),
    }
    for name, (value, resolution, limit, state) in cases.items():
        assert value > 0, name
        assert landing_margin(plan, state(0.9 * value)) >= 0, name
        if value < limit:
            assert landing_margin(plan, state(value + 2 * resolution)) < 0, name
    offset = tolerance.offset_mm / 1e3
    assert landing_margin(plan, shifted(0.9 * offset)) >= 0 and landing_margin(plan, shifted(-0.9 * offset)) >= 0
    beyond = offset + 2 * RESOLUTION["offset_m"]
    assert min(landing_margin(plan, shifted(beyond)), landing_margin(plan, shifted(-beyond))) < 0


def test_the_spin_tolerance_matches_the_small_angle_closed_form(plan, tolerance):
    """A spin off by e turns the box e * spin * t_f more or less before it lands: the tolerance is the
    band's room in tilt over spin * t_f (the impact speed, and with it the band, barely moves)."""
    flight = simulate_flight(plan.request.box, plan.box_state)
    turn = float(np.linalg.norm(plan.box_state.omega_world)) * flight.contact_time
    tilt = math.radians(plan.predicted_landing.tilt_deg)
    lo, hi = (math.radians(v) for v in tolerance.band_deg)
    # more spin: the box turns further towards upright, its contact tilt falls towards the band's bottom
    assert tolerance.spin_high_pct / 100 == pytest.approx((tilt - lo) / turn, rel=0.15)
    assert tolerance.spin_low_pct / 100 == pytest.approx((hi - tilt) / turn, rel=0.15)


def test_with_tolerance_fills_the_predicted_landing_once(robot, plan, tolerance):
    filled = with_tolerance(robot, plan)
    assert plan.predicted_landing.tolerance is None and filled.predicted_landing.tolerance == tolerance
    assert with_tolerance(robot, filled) is filled
    assert filled.record().predicted_landing.tolerance == tolerance


def test_the_band_in_the_code_is_the_measured_one():
    """``flipopt/physics/standing.py`` holds what ``python tools/standing_band.py`` wrote."""
    import csv
    from pathlib import Path

    from flipopt.physics.standing import _BAND_DEG

    rows = list(csv.DictReader((Path(__file__).parents[1] / "docs/results/standing/band.csv").open()))
    measured = {(float(r["spin_rad_s"]), float(r["impact_m_s"])): (float(r["lowest_tilt_deg"]),
                                                                      float(r["highest_tilt_deg"])) for r in rows}
    assert measured == _BAND_DEG
    assert set(measured) == {(s, v) for s in BAND_SPINS_RAD_S for v in BAND_IMPACTS_M_S}


def test_survives_agrees_with_the_predicted_tolerances(robot, plan, tolerance):
    """The one-flight check and the search agree on either side of each tolerance."""
    assert survives(robot, plan)  # the default quarter flip survives the cell's errors
    for name, value in (("early", tolerance.early_ms / 1e3), ("offset_pos", tolerance.offset_mm / 1e3)):
        assert survives(robot, plan, {name: 0.9 * value}), name
        assert not survives(robot, plan, {name: value + 2 * RESOLUTION["time_s" if name == "early" else "offset_m"]})
    assert tolerance_ratio(tolerance) == pytest.approx(
        min(tolerance.early_ms, tolerance.late_ms, tolerance.offset_mm) / 5.0)
    assert tolerance_ratio(tolerance) >= 1.0 and set(CELL_ERRORS) == {"early", "late", "offset_neg", "offset_pos"}
