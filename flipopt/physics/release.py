"""The inverse problem: the release state that lands a box in the window, and the landing's sensitivity.

Model used to solve (fast, closed form): the centre flies ballistically and the box spins steadily about a
principal axis, ``R(t) = Rot(n, spin t) R0`` (torque-free spin about a principal axis is an exact steady
rotation). The lowest corner's height is then a sum of sinusoids plus a parabola, sampled densely and
refined with Brent's method to find first contact. :func:`flipopt.physics.flight.simulate_flight`
(Euler's equations) checks the result in the tests; :func:`sensitivity` uses that full simulation.

Unknowns: the spin magnitude [rad/s]; the release centre, orientation, horizontal velocity (default zero:
uncancelled horizontal speed topples the landings, docs/notebook/experiments.md) and vertical velocity are given.
:func:`release_solutions` and :func:`best_release` scan the vertical velocity.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike
from flipopt.box import Box
from flipopt.errors import InfeasibleFlipError, InvalidValueError
from flipopt.physics.flight import GRAVITY, BoxState, lowest_corner, rotation_about_axis, simulate_flight
from flipopt.physics.landing import (
    FlipSpec,
    Landing,
    evaluate_landing,
    resolve_spin_axis,
    resolve_upright_axis,
    window_top_for_spin,
    window_top_upright,
)
from flipopt.physics.paper import centre_above_lowest_point

logger = logging.getLogger(__name__)

DEFAULT_MAX_SPIN = 30.0
"""Largest spin the solver considers [rad/s] unless told otherwise."""

DEFAULT_VERTICAL_VELOCITIES = np.linspace(0.0, 3.0, 13)
"""The vertical release velocities :func:`best_release` tries unless told otherwise [m/s] (read-only)."""
DEFAULT_VERTICAL_VELOCITIES.flags.writeable = False

ROTATION_STEP_RAD = 0.02
"""Largest rotation between two samples of the lowest corner's height [rad]."""

TIME_STEP_S = 0.002
"""Largest time between two samples of the lowest corner's height [s]."""


@dataclass(frozen=True, eq=False)
class ReleaseSolution:
    """A release state that lands the box at the aimed tilt, from the steady-spin model.

    Attributes:
        spec: the flip asked for.
        position: release centre, world frame [m], shape (3,).
        R_world_box: release orientation [-], shape (3, 3).
        velocity: release centre velocity, world frame [m/s], shape (3,).
        omega_world: release angular velocity, world frame [rad/s], shape (3,).
        spin_axis: the box axis spun about (0, 1, 2).
        flight_time: release to first contact [s].
        rotation: rotation in the air, release to contact [rad].
        impact_speed: speed of the centre at first contact [m/s].
        predicted_tilt: tilt at first contact [rad] (:class:`Landing` of the model's contact state).
        window_top: atan(W/H) for this flip [rad]; the window is (0, window_top).
        spin_tolerance_low: relative spin error that brings the landing to the window's top [-], <= 0.
        spin_tolerance_high: relative spin error that brings the landing to upright [-], >= 0.
        landing: the model's landing at first contact.
    """

    spec: FlipSpec
    position: np.ndarray
    R_world_box: np.ndarray
    velocity: np.ndarray
    omega_world: np.ndarray
    spin_axis: int
    flight_time: float
    rotation: float
    impact_speed: float
    predicted_tilt: float
    window_top: float
    spin_tolerance_low: float
    spin_tolerance_high: float
    landing: Landing = field(repr=False)

    @property
    def spin(self) -> float:
        """Spin magnitude [rad/s]."""
        return float(np.linalg.norm(self.omega_world))

    @property
    def window(self) -> tuple[float, float]:
        """The standing tilts [rad]: (0, atan(W/H))."""
        return (0.0, self.window_top)

    @property
    def spin_tolerance(self) -> float:
        """The smaller of the two relative spin tolerances [-]."""
        return min(-self.spin_tolerance_low, self.spin_tolerance_high)

    @property
    def release_state(self) -> BoxState:
        """The release as a :class:`BoxState`."""
        return BoxState(self.position, self.R_world_box, self.velocity, self.omega_world)

    def summary(self) -> str:
        """One line with the solution's numbers and units."""
        return (
            f"{self.spec.turn} flip: spin {self.spin:.4g} rad/s, v = {np.round(self.velocity, 4).tolist()} m/s, "
            f"flight {self.flight_time:.4g} s, rotation {self.rotation:.4g} rad, impact {self.impact_speed:.4g} m/s, "
            f"tilt {math.degrees(self.predicted_tilt):.3g} deg in (0, {math.degrees(self.window_top):.3g}) deg, "
            f"spin tolerance {100 * self.spin_tolerance_low:+.2f}/{100 * self.spin_tolerance_high:+.2f} %"
        )


def nominal_release_orientation(
    box: Box,
    spec: FlipSpec,
    *,
    upright_axis: int | None = None,
    spin_axis: int | None = None,
    yaw: float = 0.0,
) -> np.ndarray:
    """R_world_box for ``spec``: the spin axis horizontal at ``yaw`` [rad] from world y about z, and the
    upright axis placed so that a positive spin about the spin axis turns it upright after
    ``spec.upright_turn`` [rad] (horizontal for quarter/three-quarter, vertical for half)."""
    u = resolve_upright_axis(box, upright_axis)
    s = resolve_spin_axis(box, spin_axis, u)
    n = np.array([-math.sin(yaw), math.cos(yaw), 0.0])
    a0 = rotation_about_axis(n, -spec.upright_turn) @ np.array([0.0, 0.0, 1.0])
    R = np.zeros((3, 3))
    R[:, u] = a0
    R[:, s] = n
    third = 3 - u - s
    R[:, third] = np.cross(R[:, (third + 1) % 3], R[:, (third + 2) % 3])
    return R


# --- the steady-spin model -----------------------------------------------------------------------------


@dataclass(frozen=True)
class _SteadyFlight:
    """Ballistic centre of mass plus steady spin about unit world axis ``n`` at ``spin`` [rad/s]; ``position``
    and ``velocity`` are the centre's at release."""

    box: Box
    position: np.ndarray
    R0: np.ndarray
    velocity: np.ndarray
    n: np.ndarray
    spin: float
    table_height: float
    g: float

    @property
    def _arm(self) -> np.ndarray:
        """The centre of mass from the centre at release, world [m]."""
        return self.R0 @ self.box.com

    @property
    def com(self) -> np.ndarray:
        """The centre of mass at release, world [m]."""
        return self.position + self._arm

    @property
    def com_velocity(self) -> np.ndarray:
        """The centre of mass's velocity at release, world [m/s] (the centre's plus the spin's share)."""
        return self.velocity + self.spin * np.cross(self.n, self._arm)

    def _corner_coefficients(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        v = (self.box.corners() - self.box.com) @ self.R0.T  # corners relative to the centre of mass, world
        n = self.n
        along = v @ n
        a = v[:, 2] - n[2] * along
        b = np.cross(n, v)[:, 2]
        c = n[2] * along
        return a, b, c

    def lowest_height(self, t: np.ndarray) -> np.ndarray:
        """Lowest corner's height above the table [m] at times ``t`` [s]."""
        t = np.atleast_1d(np.asarray(t, dtype=float))
        a, b, c = self._corner_coefficients()
        angle = self.spin * t
        z = np.cos(angle)[:, None] * a + np.sin(angle)[:, None] * b + c
        com = self.com[2] + self.com_velocity[2] * t - 0.5 * self.g * t * t
        return com + z.min(axis=1) - self.table_height

    def time_bound(self) -> float:
        reach = max(float(np.min(self.box.half_extents)) - float(np.linalg.norm(self.box.com)), 0.0)
        drop = self.com[2] - self.table_height - reach
        vz = self.com_velocity[2]
        return (vz + math.sqrt(vz * vz + 2.0 * self.g * max(drop, 0.0))) / self.g * 1.001 + 1e-6

    def contact_time(self) -> float:
        """First instant the lowest corner reaches the table [s]."""
        from scipy.optimize import brentq  # here: flipopt.physics imports without SciPy

        t_end = self.time_bound()
        count = int(min(20000, max(64, math.ceil(t_end * max(self.spin / ROTATION_STEP_RAD, 1.0 / TIME_STEP_S)))))
        times = np.linspace(0.0, t_end, count + 1)
        heights = self.lowest_height(times)
        below = np.nonzero(heights <= 0.0)[0]
        if len(below) == 0 or below[0] == 0:
            raise InvalidValueError("steady-spin model: no first contact found (release touches the table?)")
        i = int(below[0])
        return float(brentq(lambda t: self.lowest_height(t)[0], times[i - 1], times[i], xtol=1e-13, rtol=1e-13))

    def state_at(self, t: float) -> BoxState:
        R = rotation_about_axis(self.n, self.spin * t) @ self.R0
        com = self.com + self.com_velocity * t + np.array([0.0, 0.0, -0.5 * self.g * t * t])
        velocity = self.com_velocity + np.array([0.0, 0.0, -self.g * t])
        if not self.box.has_com_offset:
            return BoxState(com, R, velocity, self.spin * self.n)
        return BoxState.from_com(self.box, com, R, velocity, self.spin * self.n)


@dataclass(frozen=True)
class _Outcome:
    spin: float
    time: float
    rotation: float
    landing: Landing
    state: BoxState


def _fly(base: _SteadyFlight, spin: float, upright_axis: int) -> _Outcome:
    flight = _SteadyFlight(base.box, base.position, base.R0, base.velocity, base.n, spin, base.table_height, base.g)
    t = flight.contact_time()
    state = flight.state_at(t)
    return _Outcome(spin, t, spin * t, evaluate_landing(base.box, state, upright_axis), state)


def _angle_to_upright(R0: np.ndarray, n: np.ndarray, u: int, nominal: float) -> tuple[float, float]:
    """Rotation about ``n`` [rad] nearest ``nominal`` that brings box axis ``u`` nearest vertical, and the
    tilt left there [rad] (zero when ``n`` is horizontal)."""
    a0 = R0[:, u]
    along = a0 @ n
    coef_a, coef_b, coef_c = a0[2] - n[2] * along, np.cross(n, a0)[2], n[2] * along
    amplitude = math.hypot(coef_a, coef_b)
    phase = math.atan2(coef_b, coef_a)  # z(alpha) = amplitude cos(alpha - phase) + c: extremes at phase + k pi
    k = round((nominal - phase) / math.pi)
    alpha = phase + k * math.pi
    z = abs(amplitude * math.cos(alpha - phase) + coef_c)
    return alpha, math.acos(min(1.0, z))


def _spin_direction(R0: np.ndarray, s: int, u: int, spec: FlipSpec) -> tuple[np.ndarray, float, float]:
    """Pick the sign of the spin about box axis ``s``: the one whose angle to upright is nearest the spec's."""
    best = None
    for sign in (1.0, -1.0):
        n = sign * R0[:, s]
        alpha, residual = _angle_to_upright(R0, n, u, spec.upright_turn)
        mismatch = abs(alpha - spec.upright_turn)
        if best is None or mismatch < best[3] - 1e-9:
            best = (n, alpha, residual, mismatch)
    assert best is not None  # the first sign always sets it
    return best[0], best[1], best[2]


def _check_orientation(alpha: float, residual: float, spec: FlipSpec, target: float) -> None:
    if alpha - spec.upright_turn > math.pi / 4 or spec.upright_turn - alpha > math.pi / 4:
        raise InvalidValueError(
            f"release orientation needs {alpha:.4g} rad to upright, far from the {spec.turn!r} flip's "
            f"{spec.upright_turn:.4g} rad: release with the upright axis tilted {spec.release_tilt:.4g} rad "
            "from vertical (see nominal_release_orientation)"
        )
    if residual > 0.5 * target:
        raise InvalidValueError(
            f"spin axis is {residual:.4g} rad off horizontal: the upright axis never comes within "
            f"{residual:.4g} rad of vertical, more than half the aimed tilt {target:.4g} rad"
        )
    if alpha <= target:
        raise InvalidValueError(
            f"release is only {alpha:.4g} rad from upright, less than the aimed impact tilt {target:.4g} rad"
        )


def _in_band(outcome: _Outcome, alpha_target: float) -> bool:
    return abs(outcome.rotation - alpha_target) < math.pi / 4


def _find_aimed_spin(base: _SteadyFlight, u: int, guess: float, target: float,
                     alpha_target: float) -> _Outcome | None:
    """Root of signed tilt - target in spin near ``guess`` [rad/s], or None."""
    from scipy.optimize import brentq  # here: flipopt.physics imports without SciPy

    def residual(spin: float) -> float:
        return _fly(base, spin, u).landing.signed_tilt - target

    lo, hi = guess, guess
    for factor in (1.02, 1.05, 1.1, 1.2, 1.4, 1.7, 2.0):
        lo, hi = guess / factor, guess * factor
        r_lo, r_hi = residual(lo), residual(hi)
        if r_lo > 0 > r_hi:
            spin = brentq(residual, lo, hi, xtol=1e-12, rtol=1e-12)
            outcome = _fly(base, spin, u)
            if abs(outcome.landing.signed_tilt - target) < 1e-7 and _in_band(outcome, alpha_target):
                return outcome
            return None
    return None


def _scan_aimed_spin(base: _SteadyFlight, u: int, max_spin: float, target: float,
                     alpha_target: float) -> _Outcome | None:
    """Smallest spin up to ``max_spin`` landing at ``target`` in the right band, by a grid and Brent."""
    from scipy.optimize import brentq  # here: flipopt.physics imports without SciPy

    t_bound = base.time_bound()
    count = int(min(2000, max(64, math.ceil(max_spin * t_bound / 0.05))))
    spins = np.linspace(max_spin / count, max_spin, count)
    previous = None
    for spin in spins:
        outcome = _fly(base, float(spin), u)
        if previous is not None and _in_band(outcome, alpha_target):
            r0, r1 = previous.landing.signed_tilt - target, outcome.landing.signed_tilt - target
            if r0 > 0 >= r1:
                root = brentq(lambda w: _fly(base, w, u).landing.signed_tilt - target, previous.spin, spin,
                              xtol=1e-12, rtol=1e-12)
                found = _fly(base, root, u)
                if abs(found.landing.signed_tilt - target) < 1e-7:
                    return found
        previous = outcome
    return None


def _edge_spin(base: _SteadyFlight, u: int, aimed: _Outcome, direction: float) -> float:
    """Spin [rad/s] at which the landing reaches a window edge, going from ``aimed`` in ``direction``:
    -1 (less spin, more tilt left) to the window's top, +1 (more spin) to upright."""
    from scipy.optimize import brentq  # here: flipopt.physics imports without SciPy

    def distance_to_edge(spin: float) -> float:
        landing = _fly(base, spin, u).landing
        return landing.window_top - landing.signed_tilt if direction < 0 else landing.signed_tilt

    inside = aimed.spin
    if distance_to_edge(inside) <= 0.0:
        return inside
    step = 0.002
    while step < 1.0:
        trial = aimed.spin * (1.0 + direction * step)
        if distance_to_edge(trial) <= 0.0:
            return float(brentq(distance_to_edge, inside, trial, xtol=1e-12, rtol=1e-12))
        inside = trial
        step *= 1.5
    return inside  # still inside at the search's end: report the range searched


def _guess_spin(box: Box, u: int, s: int, position_z: float, vz: float, table_height: float, g: float,
                alpha_target: float, target: float) -> float | None:
    w_axis = 3 - u - s
    landing_height = centre_above_lowest_point(box.size[w_axis], box.size[u], target)
    drop = position_z - table_height - landing_height
    disc = vz * vz + 2.0 * g * drop
    if disc < 0 or (drop <= 0 and vz <= 0):
        return None
    return alpha_target / ((vz + math.sqrt(disc)) / g)


def solve_release(
    box: Box,
    spec: FlipSpec,
    release_height: float,
    R_world_box: np.ndarray,
    *,
    spin_axis: int | None = None,
    upright_axis: int | None = None,
    horizontal_velocity: tuple[float, float] = (0.0, 0.0),
    vertical_velocity: float = 0.0,
    release_xy: tuple[float, float] = (0.0, 0.0),
    max_spin: float = DEFAULT_MAX_SPIN,
    table_height: float = 0.0,
    g: float = GRAVITY,
) -> ReleaseSolution:
    """The spin that lands ``box`` at ``spec.aim * atan(W/H)`` from a given release.

    Args:
        box: the box.
        spec: the flip asked for.
        release_height: height of the centre at release above the world origin [m] (same frame as the table).
        R_world_box: release orientation [-], (3, 3).
        spin_axis: box axis spun about; None: the largest-inertia axis perpendicular to the upright one.
        upright_axis: the box axis that should stand; None: the longest.
        horizontal_velocity: world x, y velocity of the centre at release [m/s].
        vertical_velocity: world z velocity of the centre at release [m/s], up positive.
        release_xy: world x, y of the centre at release [m].
        max_spin: largest spin considered [rad/s].
        table_height: the table plane's height [m].
        g: gravitational acceleration [m/s^2].

    Raises:
        InvalidValueError: bad arguments, spin axis parallel to the upright axis, release orientation
            inconsistent with the spec, or a corner at or below the table at release.
        InfeasibleFlipError: no spin up to ``max_spin`` lands in the window; the message says why.
    """
    if not (math.isfinite(max_spin) and max_spin > 0):
        raise InvalidValueError(f"max_spin must be positive and finite [rad/s], got {max_spin!r}")
    u = resolve_upright_axis(box, upright_axis)
    s = resolve_spin_axis(box, spin_axis, u)
    velocity = np.array([*horizontal_velocity, vertical_velocity], dtype=float)
    position = np.array([*release_xy, release_height], dtype=float)
    at_rest = BoxState(position, R_world_box, velocity, np.zeros(3))
    height, corner = lowest_corner(box, at_rest, table_height)
    if height <= 0:
        raise InvalidValueError(
            f"release_height {release_height!r} m puts corner {corner} {height:.4g} m relative to the table "
            f"(z = {table_height} m); every corner must be above it"
        )
    R0 = at_rest.R_world_box
    n, alpha_up, residual = _spin_direction(R0, s, u, spec)
    top = window_top_for_spin(box, s, u)
    if box.has_com_offset:  # the window of the end and edge this release lands on
        top = window_top_upright(box, rotation_about_axis(n, alpha_up) @ R0, n, u)
    target = spec.aimed_tilt(top)
    _check_orientation(alpha_up, residual, spec, target)
    alpha_target = alpha_up - target
    base = _SteadyFlight(box, position, R0, velocity, n, 1.0, float(table_height), float(g))

    guess = _guess_spin(box, u, s, release_height, vertical_velocity, table_height, g, alpha_target, target)
    outcome = _find_aimed_spin(base, u, guess, target, alpha_target) if guess else None
    if outcome is None and guess is not None:
        outcome = _scan_aimed_spin(base, u, max_spin, target, alpha_target)
    if outcome is None:
        raise InfeasibleFlipError(_infeasible_reason(base, u, spec, max_spin, guess, alpha_target, release_height),
                                  asked_rotation_rad=float(alpha_target))
    if outcome.spin > max_spin:
        raise InfeasibleFlipError(
            f"{spec.turn!r} flip from a centre {release_height:.4g} m high with vertical velocity "
            f"{vertical_velocity:.4g} m/s needs {outcome.spin:.4g} rad/s, more than max_spin {max_spin:.4g} rad/s; "
            "release higher or throw upward for more flight time",
            asked_rotation_rad=float(alpha_target), quantity="spin", value=float(outcome.spin), limit=float(max_spin),
        )
    low = _edge_spin(base, u, outcome, -1.0)
    high = _edge_spin(base, u, outcome, +1.0)
    contact = outcome.state
    return ReleaseSolution(
        spec=spec, position=position, R_world_box=R0, velocity=velocity, omega_world=outcome.spin * n,
        spin_axis=s, flight_time=outcome.time, rotation=outcome.rotation,
        impact_speed=float(np.linalg.norm(contact.velocity)), predicted_tilt=outcome.landing.tilt,
        window_top=top, spin_tolerance_low=low / outcome.spin - 1.0, spin_tolerance_high=high / outcome.spin - 1.0,
        landing=outcome.landing,
    )


def _infeasible_reason(base: _SteadyFlight, u: int, spec: FlipSpec, max_spin: float, guess: float | None,
                       alpha_target: float, release_height: float) -> str:
    where = (f"{spec.turn!r} flip from a centre {release_height:.4g} m high, "
             f"vertical velocity {base.velocity[2]:.4g} m/s")
    if guess is None:
        vz = max(float(base.velocity[2]), 0.0)
        apex = release_height + vz * vz / (2.0 * base.g)
        return (f"{where}: the centre never rises above {apex:.4g} m, below its height at the aimed impact "
                f"({base.table_height:.4g} m table + the box's half extent at the aimed tilt); "
                "release higher or throw upward")
    at_max = _fly(base, max_spin, u)
    if at_max.rotation < alpha_target:
        return (f"{where}: even {max_spin:.4g} rad/s turns only {at_max.rotation:.4g} rad of the "
                f"{alpha_target:.4g} rad needed before first contact (released too low for the rotation at any "
                f"spin up to max_spin; about {guess:.4g} rad/s would be needed)")
    return (f"{where}: no spin up to {max_spin:.4g} rad/s lands in the window; first contact comes at the wrong "
            f"attitude (at {max_spin:.4g} rad/s: tilt {at_max.landing.tilt:.4g} rad after {at_max.rotation:.4g} rad); "
            "release higher")


def release_solutions(
    box: Box,
    spec: FlipSpec,
    release_height: float,
    R_world_box: np.ndarray,
    vertical_velocities: ArrayLike,
    **kwargs: Any,
) -> tuple[ReleaseSolution, ...]:
    """:func:`solve_release` for each vertical velocity [m/s] in ``vertical_velocities``; infeasible ones are
    left out. ``kwargs`` pass on to :func:`solve_release` (not ``vertical_velocity``)."""
    solutions = []
    for vz in np.asarray(vertical_velocities, dtype=float).ravel():
        try:
            solutions.append(solve_release(box, spec, release_height, R_world_box, vertical_velocity=float(vz),
                                           **kwargs))
        except InfeasibleFlipError as error:
            logger.debug("vertical velocity %.4g m/s infeasible: %s", vz, error)
    return tuple(solutions)


def best_release(
    box: Box,
    spec: FlipSpec,
    release_height: float,
    R_world_box: np.ndarray,
    vertical_velocities: ArrayLike = DEFAULT_VERTICAL_VELOCITIES,
    **kwargs: Any,
) -> ReleaseSolution:
    """The solution of :func:`release_solutions` with the largest :attr:`ReleaseSolution.spin_tolerance`
    (ties within 1e-4 broken by lower impact speed).

    Raises:
        InfeasibleFlipError: no vertical velocity in ``vertical_velocities`` [m/s] gives a solution.
    """
    solutions = release_solutions(box, spec, release_height, R_world_box, vertical_velocities, **kwargs)
    if not solutions:
        velocities = np.asarray(vertical_velocities, dtype=float).ravel()
        raise InfeasibleFlipError(
            f"{spec.turn!r} flip from a centre {release_height:.4g} m high: no vertical velocity in "
            f"[{velocities.min():.4g}, {velocities.max():.4g}] m/s lands in the window within the spin limit "
            f"({kwargs.get('max_spin', DEFAULT_MAX_SPIN):.4g} rad/s)",
            quantity="spin", limit=float(kwargs.get('max_spin', DEFAULT_MAX_SPIN)),
        )
    return max(solutions, key=lambda sol: (round(sol.spin_tolerance, 4), -sol.impact_speed))


# --- sensitivity ---------------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class TiltSensitivity:
    """Change of the landing's signed tilt (:attr:`Landing.signed_tilt`) per unit release error.

    Attributes:
        signed_tilt: the nominal landing's signed tilt [rad].
        per_spin: [rad per rad/s], spin magnitude along the nominal spin direction.
        per_release_time: [rad per s], a release late by dt (see :func:`sensitivity`).
        per_velocity: [rad per m/s] for each world velocity component x, y, z, shape (3,).
    """

    signed_tilt: float
    per_spin: float
    per_release_time: float
    per_velocity: np.ndarray


def late_release_state(state: BoxState, dt: float) -> BoxState:
    """The release state ``dt`` [s] later (earlier if negative): the hand carries the box on at the
    release velocity and spin, so the centre moves by ``v dt``, the box turns by ``omega dt``, and
    velocity and spin are unchanged (the held box feels no gravity)."""
    speed = float(np.linalg.norm(state.omega_world))
    R = state.R_world_box if speed == 0 else rotation_about_axis(state.omega_world, speed * dt) @ state.R_world_box
    return BoxState(state.position + state.velocity * dt, R, state.velocity, state.omega_world)


def _signed_tilt(box: Box, state: BoxState, upright_axis: int | None, table_height: float, g: float) -> float:
    flight = simulate_flight(box, state, table_height=table_height, g=g)
    return evaluate_landing(box, flight.contact_state, upright_axis).signed_tilt


def sensitivity(
    box: Box,
    state: BoxState,
    *,
    upright_axis: int | None = None,
    table_height: float = 0.0,
    g: float = GRAVITY,
    spin_step: float = 1e-3,
    time_step: float = 1e-4,
    velocity_step: float = 1e-3,
) -> TiltSensitivity:
    """Central finite differences of the landing's signed tilt over the full flight simulation.

    Args:
        box: the box.
        state: the nominal release state (nonzero spin).
        upright_axis: the box axis that should stand; None: the longest.
        table_height: the table plane's height [m].
        g: gravitational acceleration [m/s^2].
        spin_step: step of the spin magnitude [rad/s].
        time_step: step of the release time [s] (:func:`late_release_state`).
        velocity_step: step of each velocity component [m/s].
    """
    for name, step in (("spin_step", spin_step), ("time_step", time_step), ("velocity_step", velocity_step)):
        if not (math.isfinite(step) and step > 0):
            raise InvalidValueError(f"sensitivity: {name} must be positive and finite, got {step!r}")
    speed = float(np.linalg.norm(state.omega_world))
    if speed <= spin_step:
        raise InvalidValueError(f"sensitivity: spin {speed:.4g} rad/s must exceed spin_step {spin_step:.4g} rad/s")

    def tilt_of(s: BoxState) -> float:
        return _signed_tilt(box, s, upright_axis, table_height, g)

    def with_spin(delta: float) -> BoxState:
        return BoxState(state.position, state.R_world_box, state.velocity, state.omega_world * (1 + delta / speed))

    def with_velocity(i: int, delta: float) -> BoxState:
        v = state.velocity.copy()
        v[i] += delta
        return BoxState(state.position, state.R_world_box, v, state.omega_world)

    per_spin = (tilt_of(with_spin(spin_step)) - tilt_of(with_spin(-spin_step))) / (2 * spin_step)
    per_time = (tilt_of(late_release_state(state, time_step)) - tilt_of(late_release_state(state, -time_step))) / (
        2 * time_step
    )
    per_velocity = np.array(
        [(tilt_of(with_velocity(i, velocity_step)) - tilt_of(with_velocity(i, -velocity_step))) / (2 * velocity_step)
         for i in range(3)]
    )
    return TiltSensitivity(tilt_of(state), float(per_spin), float(per_time), per_velocity)
