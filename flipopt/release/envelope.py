"""What flips the arm can do: the largest in-air rotation within the limits, per margin, and why a flip
is refused.

:func:`largest_rotation` solves the release-state programme of :mod:`flipopt.release.programme` with the
release angle about the spin axis free and the in-air rotation maximised, on both landing ends, from
seeded starts and by continuation from the next larger margin (the optimum at 1.00 of the limits,
followed down in small steps, beats random starts at 0.9: docs/notebook/experiments.md). The joints on their (scaled)
velocity limits at the optimum are the binding limits. :func:`explain_infeasible` says why a flip is refused.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from flipopt.errors import InfeasibleFlipError, InvalidValueError
from flipopt.physics import DEFAULT_AIM, FlipSpec, window_top_for_spin
from flipopt.release import store
from flipopt.release.condition import RELEASE_ANGLE_BAND_RAD
from flipopt.release.programme import ReleaseObjective, ReleaseProgramme, ReleaseTarget

if TYPE_CHECKING:
    from flipopt.box import Box
    from flipopt.physics.landing import FlipSpec
    from flipopt.problem import FlipProblem
    from flipopt.robot.model import RobotModel

POSITION_BINDING_RAD = 0.035
"""A joint (with its run-up) this close to a position limit counts as binding [rad] (the programme keeps 0.03)."""

VELOCITY_BINDING_RATIO = 0.995
"""A joint at this fraction of its scaled velocity limit or more counts as binding."""

CONTINUATION_STEP = 0.02
"""Largest change of the velocity margin between two continuation solves [-]."""

ENVELOPE_STARTS = 8
"""Seeded starts per landing end of the largest-rotation programme at each margin."""



@dataclass(frozen=True, eq=False)
class RotationLimit:
    """The largest in-air rotation within the limits.

    Attributes:
        rotation: release to first contact [rad]; spin [rad/s]; flight_time [s]; impact_speed [m/s].
        binding: the limits active there, e.g. ``iiwa_joint_2 velocity`` (at the scaled velocity limit) or
            ``iiwa_joint_6 position`` (the joint or its run-up at its position limit).
        velocity_margin, acceleration_margin: the fractions of the limits it was computed for.
        target: the release that reaches it (a warm start for the flips near the edge).
    """

    rotation: float
    spin: float
    flight_time: float
    impact_speed: float
    binding: tuple[str, ...]
    velocity_margin: float
    acceleration_margin: float
    target: ReleaseTarget

    def summary(self) -> str:
        return (f"largest rotation {self.rotation:.3f} rad ({math.degrees(self.rotation):.0f} deg) at "
                f"{self.spin:.2f} rad/s, {self.flight_time:.3f} s of flight, {self.impact_speed:.2f} m/s impact; "
                f"binding: {', '.join(self.binding) or 'none'} (at {self.velocity_margin:.2f} of the velocity limits)")

    def as_dict(self) -> dict:
        """The JSON form (``flipopt feasibility --json``): SI units in the key names."""
        return {"margin": self.velocity_margin, "acceleration_margin": self.acceleration_margin,
                "largest_rotation_rad": self.rotation, "spin_rad_s": self.spin, "flight_s": self.flight_time,
                "impact_speed_m_s": self.impact_speed, "binding": list(self.binding),
                "release_height_m": float(self.target.centre[2]),
                "release_vertical_speed_m_s": float(self.target.centre_velocity[2])}


def _binding(robot: RobotModel, target: ReleaseTarget, velocity_margin: float) -> tuple[str, ...]:
    lim = robot.limits
    ratios = np.abs(target.qd) / (lim.velocity * velocity_margin)
    binding = [f"{lim.names[i]} velocity" for i in np.flatnonzero(ratios > VELOCITY_BINDING_RATIO)]
    room = np.minimum(target.q - lim.lower, lim.upper - target.q) - 0.5 * target.run_up_time * np.abs(target.qd)
    binding += [f"{lim.names[i]} position" for i in np.flatnonzero(room < POSITION_BINDING_RAD)]
    return tuple(binding)


def _max_problem(problem: FlipProblem) -> FlipProblem:
    """The problem whose programme finds the largest rotation: the flip's own is free, so every flip of the
    problem shares it (it lands at the quarter flip's aim, 0.9 of the window top)."""
    return problem.with_flip(FlipSpec("half", DEFAULT_AIM))


def _acceleration_margin(velocity_margin: float) -> float:
    """The acceleration margin the envelope pairs with a velocity margin: ``min(1, velocity_margin)``."""
    return min(1.0, velocity_margin)


LargestRotations = dict[tuple["FlipProblem", float | None], "RotationLimit"]
"""Largest rotations already found, by the largest-rotation problem and the continuation's margin (the
memo a caller holds: :class:`flipopt.release.targets.ReleaseTargets`)."""


def _stored_name(continue_from: float | None) -> str:
    """How the release store names a largest rotation's release (beside the problem's key)."""
    return "largest rotation" + ("" if continue_from is None else f", continued from {continue_from:.6g}")


def known_largest_rotation(robot: RobotModel, problem: FlipProblem, memo: LargestRotations,
                           continue_from: float | None = 1.0) -> RotationLimit | None:
    """:func:`largest_rotation`, if it is in ``memo`` or the release store already (no solve); else None."""
    problem = _max_problem(problem)
    entry = (problem, None if continue_from is None else float(continue_from))
    if entry not in memo:
        target = store.load(store.entry_key(problem, rest=_stored_name(entry[1])))
        if target is None:
            return None
        memo[entry] = _limit_of(robot, problem, target)
    return memo[entry]


def _limit_of(robot: RobotModel, problem: FlipProblem, target: ReleaseTarget) -> RotationLimit:
    return RotationLimit(target.rotation, target.spin, target.flight_time, target.impact_speed,
                         _binding(robot, target, problem.velocity_margin), problem.velocity_margin,
                         problem.acceleration_margin, target)


def largest_rotation(robot: RobotModel, problem: FlipProblem, *, continue_from: float | None = 1.0,
                     memo: LargestRotations | None = None) -> RotationLimit:
    """The largest in-air rotation [rad] of ``problem``'s box in its grasp within its margins of the
    limits, whatever its flip.

    Args:
        robot: the robot model ``problem`` is posed for.
        continue_from: also follow the optimum from this larger velocity margin down (None: seeded
            starts only); the better of the two is kept.
        memo: where solved largest rotations are kept in the process (None: nowhere); they are kept in the
            release store on disk too (:mod:`flipopt.release.store`), so a later process reads them.

    Raises:
        InfeasibleFlipError: no release lands any flip within these limits.
    """
    memo = {} if memo is None else memo
    known = known_largest_rotation(robot, problem, memo, continue_from)
    if known is not None:
        return known
    problem = _max_problem(problem)
    entry = (problem, None if continue_from is None else float(continue_from))
    memo[entry] = _largest_rotation(robot, problem, entry[1], memo)
    store.save(store.entry_key(problem, rest=_stored_name(entry[1])), memo[entry].target)
    return memo[entry]


def _largest_rotation(robot: RobotModel, problem: FlipProblem, continue_from: float | None,
                      memo: LargestRotations) -> RotationLimit:
    velocity_margin = problem.velocity_margin
    candidates: list[ReleaseTarget] = []
    if continue_from is None:
        try:
            candidates.append(ReleaseProgramme(robot, problem, objective=ReleaseObjective.LARGEST_ROTATION)
                              .solve(n_starts=ENVELOPE_STARTS))
        except InfeasibleFlipError:
            pass
    else:  # the seeded starts' optimum at this margin (kept), beside the continuation below
        try:
            candidates.append(largest_rotation(robot, problem, continue_from=None, memo=memo).target)
        except InfeasibleFlipError:
            pass
    # continuation: from the optimum at a larger margin, down in steps of CONTINUATION_STEP
    if continue_from is not None and continue_from > velocity_margin:
        top = problem.with_margins(continue_from, _acceleration_margin(continue_from))
        previous = largest_rotation(robot, top, continue_from=None, memo=memo).target
        steps = max(1, math.ceil((continue_from - velocity_margin) / CONTINUATION_STEP - 1e-9))
        for m in np.linspace(continue_from, velocity_margin, steps + 1)[1:]:
            am = problem.acceleration_margin if m == velocity_margin else _acceleration_margin(float(m))
            step = problem.with_margins(float(m), am)
            try:
                previous = ReleaseProgramme(robot, step, objective=ReleaseObjective.LARGEST_ROTATION
                                            ).solve_from(previous)
            except InfeasibleFlipError:
                break
        else:
            candidates.append(previous)
    if not candidates:
        raise InfeasibleFlipError(f"no release within {velocity_margin:.2f} of the velocity limits lands any flip "
                                  "of this box on either end", velocity_margin=velocity_margin)
    return _limit_of(robot, problem, max(candidates, key=lambda t: t.rotation))


def envelope(robot: RobotModel, problem: FlipProblem, margins: tuple[float, ...] = (1.0, 0.9), *,
             memo: LargestRotations | None = None) -> list[RotationLimit]:
    """The largest rotation at each velocity margin (acceleration margin ``min(1, margin)``), every margin
    below the largest followed down from it by continuation. Returned in the order of ``margins``."""
    for m in margins:
        if not 0.0 < m <= 1.0:
            raise InvalidValueError(f"a velocity margin must lie in (0, 1], got {m!r}")
    memo = {} if memo is None else memo
    top = max(margins)
    return [largest_rotation(robot, problem.with_margins(m, _acceleration_margin(m)),
                             continue_from=top if m < top else None, memo=memo) for m in margins]


def flip_rotation(box: Box, spec: FlipSpec, spin_axis: int) -> tuple[float, float]:
    """(nominal, least) in-air rotation of ``spec`` [rad]: ``turn - aim * atan(W/H)``, and that less the
    release-angle band."""
    nominal = spec.aimed_rotation(window_top_for_spin(box, spin_axis, box.longest_axis))
    return nominal, max(0.0, nominal - RELEASE_ANGLE_BAND_RAD)


def explain_infeasible(robot: RobotModel, problem: FlipProblem, memo: LargestRotations | None = None
                       ) -> InfeasibleFlipError:
    """An InfeasibleFlipError for ``problem``'s flip that names the binding limits and the largest feasible
    rotation (from ``memo`` where it holds it)."""
    box, spec, velocity_margin = problem.box, problem.flip, problem.velocity_margin
    nominal, least = flip_rotation(box, spec, problem.spin_axis)
    asked = (f"the {spec.turn} flip needs {nominal:.3f} rad ({math.degrees(nominal):.0f} deg) of rotation in "
             f"the air (at least {least:.3f} rad with the release turned {math.degrees(RELEASE_ANGLE_BAND_RAD):.0f} "
             "deg towards upright)")
    try:
        limit = largest_rotation(robot, problem, memo=memo)
    except InfeasibleFlipError:
        return InfeasibleFlipError(
            f"{asked}, and no release within {velocity_margin:.2f} of the velocity limits lands any flip of this box",
            asked_rotation_rad=nominal, velocity_margin=velocity_margin)
    turn = largest_turn(limit, spec.upright_turn - nominal)
    return InfeasibleFlipError(
        f"{asked}; within {velocity_margin:.2f} of the joint velocity limits the {limit.summary()}; flips up to "
        f"about {math.floor(100 * turn) / 100:.2f} rad to upright are within reach",
        asked_rotation_rad=nominal, largest_rotation_rad=limit.rotation, velocity_margin=velocity_margin,
        binding_limits=limit.binding, largest_turn_rad=turn,
    )


def largest_turn(limit: RotationLimit, aimed_tilt: float) -> float:
    """The largest turn to upright [rad] whose release programme can land within ``limit``: the largest
    rotation, plus the release-angle band, plus the aimed tilt at contact."""
    return limit.rotation + RELEASE_ANGLE_BAND_RAD + aimed_tilt
