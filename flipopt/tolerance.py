"""How much error a planned flip survives: the release errors that still land in the standing band.

For a :class:`flipopt.planners.base.FlipPlan`, each error is applied alone to the release, the box is
flown to its first contact (:func:`flipopt.physics.simulate_flight`), and the flip survives while the
contact's tilt lies inside the standing band measured in the cell at the contact's spin and impact
speed (:func:`flipopt.physics.standing.standing_band`) and the box still turns towards upright:

* spin: the release's angular velocity scaled by 1 + e (each way) [%];
* release time: the fingers let go ``dt`` early or late, so the box leaves with the hand's state at
  that instant (the grip carries it until then; forward kinematics of the trajectory) [ms];
* grasp offset: the box held ``d`` off centre along its longest axis (the hand moves as planned) [mm];
* release velocity: the centre's vertical velocity off by ``dv`` (each way) [m/s].

The predictions are a model's: they know the flight and the measured band, not the pads' give or
the arm's tracking. Computing them flies the box about 40 times (0.2-0.4 s), so planners do not:
:func:`with_tolerance` adds them to a plan (``flipopt flip``, the benchmark's rows).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import replace
from typing import TYPE_CHECKING

import numpy as np
from flipopt.errors import FlipoptError
from flipopt.held_box import box_state_at
from flipopt.physics import BoxState, evaluate_landing, simulate_flight
from flipopt.physics.standing import StandingBand, standing_band
from flipopt.records import TOLERANCE_SEARCH_LIMITS, LandingTolerance

if TYPE_CHECKING:
    from flipopt.physics import Landing
    from flipopt.planners.base import FlipPlan
    from flipopt.robot.model import RobotModel

SEARCH_LIMITS = TOLERANCE_SEARCH_LIMITS
"""Largest error searched per kind (spin as a fraction); a flip surviving it is reported at it (defined
beside :class:`~flipopt.records.LandingTolerance`, which says which figures are at it)."""

RESOLUTION = {"spin": 1e-3, "time_s": 2e-4, "offset_m": 2e-4, "velocity_m_s": 2e-3}
"""How finely each tolerance is found (spin as a fraction, seconds, metres, m/s)."""


def first_contact(plan: FlipPlan, state: BoxState) -> tuple[Landing, StandingBand] | None:
    """The landing of the box released in ``state`` and the standing band at its contact's spin and
    impact speed; None if the release is at or below the table."""
    box = plan.request.box
    try:
        contact = simulate_flight(box, state, table_height=plan.request.table_height).contact_state
    except FlipoptError:
        return None
    landing = evaluate_landing(box, contact)
    band = standing_band(float(np.linalg.norm(contact.omega_world)), float(np.linalg.norm(contact.velocity)),
                         landing.window_top)
    return landing, band


def landing_margin(plan: FlipPlan, state: BoxState) -> float:
    """How far inside the standing band the box released in ``state`` first lands [rad]: the distance
    of its contact tilt to the band's nearer edge (negative outside; -inf if it lands turning away
    from upright, the release is below the table, or the band is empty)."""
    found = first_contact(plan, state)
    if found is None or not found[0].turning_to_upright:
        return -math.inf
    landing, band = found
    return band.distance(landing.tilt)


def largest_error(margin: Callable[[float], float], limit: float, resolution: float,
                  nominal: float | None = None) -> float:
    """The largest error e in [0, ``limit``] with ``margin(e) >= 0``, to within ``resolution``, for a
    margin that falls as the error grows (0 if ``margin(0) < 0``; ``nominal``: margin(0) if known).

    Steps out along the margin's secant (the margin is near linear in each error) until it is
    negative, then closes the bracket by false position (Illinois), bisecting where the margin is -inf.
    """
    m_good = margin(0.0) if nominal is None else nominal
    if m_good < 0:
        return 0.0
    good, x = 0.0, min(limit, 8 * resolution)
    while True:
        m = margin(x)
        if m < 0:
            bad, m_bad = x, m
            break
        if x >= limit:
            return limit
        slope = (m - m_good) / (x - good)
        good, m_good = x, m
        ahead = good + 1.05 * m_good / -slope if slope < 0 else 2 * good
        x = min(limit, max(ahead, good + resolution, 1.25 * good))
    side = 0
    while bad - good > resolution:
        if math.isfinite(m_bad):
            x = good + m_good * (bad - good) / (m_good - m_bad)
            x = min(max(x, good + 0.5 * resolution), bad - 0.5 * resolution)
        else:
            x = 0.5 * (good + bad)
        m = margin(x)
        if m >= 0:
            good, m_good = x, m
            if side == +1:
                m_bad *= 0.5
            side = +1
        else:
            bad, m_bad = x, m
            if side == -1:
                m_good *= 0.5
            side = -1
    return good


def _state_at(robot: RobotModel, plan: FlipPlan, t: float, T_link7_box: np.ndarray) -> BoxState:
    return box_state_at(robot, plan.trajectory, T_link7_box, t)


def error_margins(robot: RobotModel, plan: FlipPlan) -> dict[str, Callable[[float], float]]:
    """The landing margin [rad] (:func:`landing_margin`) as a function of each error alone, by name:
    ``spin_low``, ``spin_high`` (a fraction), ``early``, ``late`` [s], ``offset_neg``, ``offset_pos`` [m],
    ``velocity_down``, ``velocity_up`` [m/s] (see the module's docstring)."""
    s0 = plan.box_state
    release = plan.release_time
    traj = plan.trajectory
    T = plan.T_link7_box
    long_axis = T[:3, plan.request.box.longest_axis]

    def spin(sign: float) -> Callable[[float], float]:
        return lambda e: landing_margin(plan, BoxState(s0.position, s0.R_world_box, s0.velocity,
                                                       (1 + sign * e) * s0.omega_world))

    def velocity(sign: float) -> Callable[[float], float]:
        return lambda dv: landing_margin(plan, BoxState(s0.position, s0.R_world_box,
                                                        s0.velocity + sign * dv * np.array([0.0, 0.0, 1.0]),
                                                        s0.omega_world))

    def timing(sign: float) -> Callable[[float], float]:
        def margin(dt: float) -> float:
            t = release + sign * dt
            if not float(traj.t[0]) <= t <= float(traj.t[-1]):
                return -math.inf
            return landing_margin(plan, _state_at(robot, plan, t, T))
        return margin

    def offset(sign: float) -> Callable[[float], float]:
        def margin(d: float) -> float:
            shifted = T.copy()
            shifted[:3, 3] = T[:3, 3] + sign * d * long_axis
            return landing_margin(plan, _state_at(robot, plan, release, shifted))
        return margin

    return {"spin_low": spin(-1.0), "spin_high": spin(+1.0), "early": timing(-1.0), "late": timing(+1.0),
            "offset_neg": offset(-1.0), "offset_pos": offset(+1.0), "velocity_down": velocity(-1.0),
            "velocity_up": velocity(+1.0)}


def predict_tolerance(robot: RobotModel, plan: FlipPlan) -> LandingTolerance:
    """The errors ``plan`` survives, each alone (see the module's docstring)."""
    planned = first_contact(plan, plan.box_state)
    assert planned is not None  # a plan passed the contract: it is released above the table
    landing, band = planned
    nominal = band.distance(landing.tilt) if landing.turning_to_upright else -math.inf
    margins = error_margins(robot, plan)

    def largest(name: str, kind: str) -> float:
        return largest_error(margins[name], SEARCH_LIMITS[kind], RESOLUTION[kind], nominal)

    offset = min(largest("offset_neg", "offset_m"), largest("offset_pos", "offset_m"))
    velocity = min(largest("velocity_down", "velocity_m_s"), largest("velocity_up", "velocity_m_s"))
    return LandingTolerance(
        spin_low_pct=100 * largest("spin_low", "spin"), spin_high_pct=100 * largest("spin_high", "spin"),
        early_ms=1e3 * largest("early", "time_s"), late_ms=1e3 * largest("late", "time_s"), offset_mm=1e3 * offset,
        velocity_m_s=velocity, band_deg=(math.degrees(band.lowest), math.degrees(band.highest)),
    )


CELL_ERRORS = {"early": 0.005, "late": 0.005, "offset_neg": 0.005, "offset_pos": 0.005}
"""The errors a plan should survive, each alone ([s] for the release time, [m] for the grasp offset): the
levels the robustness targets name (issue 10: the release 5 ms early or late, the grasp 5 mm off
centre). ``auto`` takes the first plan that survives all of them (:func:`survives`)."""


def survives(robot: RobotModel, plan: FlipPlan, errors: dict[str, float] | None = None) -> bool:
    """Whether ``plan`` still lands inside the standing band under each of ``errors`` (default
    :data:`CELL_ERRORS`; names of :func:`error_margins`) alone: one flight each."""
    margins = error_margins(robot, plan)
    return all(margins[name](value) >= 0.0 for name, value in (CELL_ERRORS if errors is None else errors).items())


def tolerance_ratio(tolerance: LandingTolerance, errors: dict[str, float] | None = None) -> float:
    """The smallest of ``tolerance``'s release-time and offset tolerances as a multiple of ``errors``
    (default :data:`CELL_ERRORS`) [-]: at least 1 where the plan survives each of them."""
    errors = CELL_ERRORS if errors is None else errors
    have = {"early": tolerance.early_ms * 1e-3, "late": tolerance.late_ms * 1e-3,
            "offset_neg": tolerance.offset_mm * 1e-3, "offset_pos": tolerance.offset_mm * 1e-3}
    return min(have[name] / value for name, value in errors.items())


def with_tolerance(robot: RobotModel, plan: FlipPlan) -> FlipPlan:
    """``plan`` with its predicted landing carrying :func:`predict_tolerance` (unchanged if it has it)."""
    if plan.predicted_landing.tolerance is not None:
        return plan
    landing = replace(plan.predicted_landing, tolerance=predict_tolerance(robot, plan))
    return replace(plan, predicted_landing=landing)
