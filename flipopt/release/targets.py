"""The releases of one robot's flips, solved once and kept: :class:`ReleaseTargets`, held by the caller
(every planner holds one; ``auto`` and ``opt`` share theirs with the planners they call).

For a :class:`flipopt.problem.FlipProblem` it gives the programme's best release (solved in the robot's
base frame, kept in the object and on disk, :mod:`flipopt.release.store`, and carried into the world by
the base pose); that release turned about the base axis towards a box (:meth:`ReleaseTargets.for_request`);
a flip no release lands is refused with the envelope's figures
(:func:`flipopt.release.envelope.explain_infeasible`); for a flip to a place, the band of distances from
the base axis the box can rest at and the release landing at one; and :meth:`ReleaseTargets.verdict`,
whether a flip lands within the limits.

Imports run one way: condition <- brake <- programme <- envelope, store <- targets.
"""

from __future__ import annotations

import math
from collections import OrderedDict
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from flipopt.errors import InfeasibleFlipError, InvalidValueError, TargetOutOfReachError
from flipopt.problem import ACCELERATION_MARGIN, VELOCITY_MARGIN, FlipProblem, RobotIdentity
from flipopt.release import store
from flipopt.release.envelope import (
    LargestRotations,
    RotationLimit,
    envelope,
    explain_infeasible,
    flip_rotation,
    known_largest_rotation,
    largest_rotation,
)
from flipopt.release.programme import POSITION_MARGIN_RAD, ReleaseProgramme, ReleaseTarget

if TYPE_CHECKING:
    from flipopt.grasp import Grasp
    from flipopt.physics.landing import FlipSpec
    from flipopt.problem import PlanRequest
    from flipopt.robot.model import RobotModel

REST_RADIUS_STEP_M = 1e-3
"""A flip to a place solves its release at the target's distance from the base axis rounded to this [m]
(the azimuth is exact): nearby targets share a solve, in the process and on disk."""

BAND_STEP_M = 0.05
BAND_BISECTIONS = 3
"""The reachable band of rest radii is found by continuation from the flip's best release in steps of
BAND_STEP_M [m], each edge then closed by BAND_BISECTIONS halvings (to about 6 mm)."""

ENVELOPE_SLACK_RAD = 0.02
"""A flip whose least in-air rotation exceeds the known largest rotation within the limits by more than
this [rad] is refused without solving its programme (the largest rotation comes from seeded starts and
continuation, so a flip just beyond it is still tried)."""

PLACE_PROGRAMMES_KEPT = 8
"""Built release programmes of flips to a place kept per :class:`ReleaseTargets` (each holds a CasADi
graph), the least recently used dropped first."""


class ReleaseTargets:
    """The releases of ``robot``'s flips: solved in its base frame once, kept in this object and on disk
    (:mod:`flipopt.release.store`), returned in the world of ``robot``'s base.

    Args:
        robot: the robot model (its base anywhere on the floor, turned about z).
    """

    def __init__(self, robot: RobotModel):
        self.robot = robot
        self._base_robot: RobotModel | None = None
        self._best: dict[str, ReleaseTarget] = {}
        self._place: dict[tuple[str, int], ReleaseTarget | None] = {}
        self._bands: dict[str, tuple[float, float]] = {}
        self._place_programmes: OrderedDict[str, ReleaseProgramme] = OrderedDict()
        self._largest: LargestRotations = {}
        self._identity: RobotIdentity | None = None

    # --- frames ------------------------------------------------------------------------------------------
    @property
    def identity(self) -> RobotIdentity:
        """The robot's identity (:class:`flipopt.problem.RobotIdentity`), read once."""
        if self._identity is None:
            self._identity = RobotIdentity.of(self.robot)
        return self._identity

    def problem(self, request: PlanRequest, grasp: Grasp) -> FlipProblem:
        """The flip problem of ``request`` with ``grasp`` for this robot."""
        return FlipProblem.of(self.robot, request, grasp, identity=self.identity)

    def problem_for(self, grasp: Grasp, flip: FlipSpec, *, velocity_margin: float = VELOCITY_MARGIN,
                    acceleration_margin: float = ACCELERATION_MARGIN) -> FlipProblem:
        """The flip problem of ``grasp``'s box flipped by ``flip`` for this robot, at these margins [-]."""
        return FlipProblem.of_grasp(self.identity, grasp, flip, velocity_margin=velocity_margin,
                                    acceleration_margin=acceleration_margin)

    @property
    def base_robot(self) -> RobotModel:
        """The robot with its base at the origin, unturned: the model every release is solved with."""
        if self._base_robot is None:
            moved = not np.array_equal(self.robot.T_world_base, np.eye(4))
            self._base_robot = self.robot.at_base(np.eye(4)) if moved else self.robot
        return self._base_robot

    def _to_world(self, target: ReleaseTarget) -> ReleaseTarget:
        if self.base_robot is self.robot:
            return target
        return target.in_world(self.robot.T_world_base)

    def _limit_in_world(self, limit: RotationLimit) -> RotationLimit:
        from dataclasses import replace

        return replace(limit, target=self._to_world(limit.target))

    def _base_problem(self, problem: FlipProblem) -> FlipProblem:
        if problem.robot != self.identity:
            raise InvalidValueError(
                f"this problem is posed for robot {problem.robot.name!r} at another base or with other limits "
                f"than the ReleaseTargets' robot {self.robot.name!r}: make the problem with "
                "ReleaseTargets.problem(request, grasp)")
        return problem.in_base_frame()

    # --- the best release ----------------------------------------------------------------------------------
    def best(self, problem: FlipProblem) -> ReleaseTarget:
        """The best release that lands ``problem``'s flip on either end (world frame).

        Raises:
            InfeasibleFlipError: no release within the limits lands it; the message gives the largest
                rotation within the limits and the binding limits.
        """
        return self._to_world(self._best_in_base(self._base_problem(problem)))

    def _best_in_base(self, problem: FlipProblem) -> ReleaseTarget:
        key = problem.key()
        if key not in self._best:
            entry = store.entry_key(problem)
            target = store.load(entry)
            if target is None:
                self._refuse_beyond_the_envelope(problem)
                target = self._solve_best(problem)
                store.save(entry, target)
            self._best[key] = target
        return self._best[key]

    def _refuse_beyond_the_envelope(self, problem: FlipProblem) -> None:
        """Refuse at once a flip that needs more rotation than the largest within the limits, where that is
        known already (kept here or on disk: no solve); the refusal names the largest rotation."""
        limit = known_largest_rotation(self.base_robot, problem, self._largest)
        least = flip_rotation(problem.box, problem.flip, problem.spin_axis)[1]
        if limit is not None and least > limit.rotation + ENVELOPE_SLACK_RAD:
            raise explain_infeasible(self.base_robot, problem, self._largest)

    def _solve_best(self, problem: FlipProblem) -> ReleaseTarget:
        robot = self.base_robot
        programme = ReleaseProgramme(robot, problem)
        try:
            return programme.solve()
        except InfeasibleFlipError:
            pass
        # near the edge of the envelope random starts miss: start from the release of the largest rotation
        try:
            limit = largest_rotation(robot, problem, memo=self._largest)
            return programme.solve_from(limit.target)
        except InfeasibleFlipError as exc:
            raise explain_infeasible(robot, problem, self._largest) from exc

    def for_request(self, request: PlanRequest, grasp: Grasp, q_pick: np.ndarray) -> ReleaseTarget:
        """The release for ``request`` with ``grasp`` (world frame), turned about the base axis: for a flip to a place
        (``request.land_at``), the release whose box comes to rest at the target's distance from the base
        axis turned to the target's azimuth; otherwise the flip's best release turned so that joint 1
        stays as close as its limits allow to its value at the pick ``q_pick`` [rad].

        Raises:
            InfeasibleFlipError: no release within the limits lands the flip.
            TargetOutOfReachError: the target lies beyond the throw's reach or joint 1's range (with the
                reachable region).
        """
        base_problem = self._base_problem(self.problem(request, grasp))
        if request.land_at is not None:
            return self._to_world(self._release_to_place(base_problem, request.land_at, q_pick))
        target = self._best_in_base(base_problem)
        lo, hi = _joint1_range(self.robot, target)
        q1 = float(np.clip(q_pick[0], lo, hi))
        return self._to_world(target.turned(q1 - target.q[0]))

    def verdict(self, problem: FlipProblem) -> FlipVerdict:
        """Solve the flip's release programme (:meth:`best`) and say whether it lands."""
        nominal, least = flip_rotation(problem.box, problem.flip, problem.spin_axis)
        try:
            target = self.best(problem)
        except InfeasibleFlipError:
            return FlipVerdict(problem.flip.turn, nominal, least, False, None)
        return FlipVerdict(problem.flip.turn, nominal, least, True, target)

    # --- the envelope --------------------------------------------------------------------------------------
    def largest_rotation(self, problem: FlipProblem, continue_from: float | None = 1.0) -> RotationLimit:
        """The largest in-air rotation within ``problem``'s margins, whatever its flip
        (:func:`flipopt.release.envelope.largest_rotation`; its release in the world frame)."""
        limit = largest_rotation(self.base_robot, self._base_problem(problem), continue_from=continue_from,
                                 memo=self._largest)
        return self._limit_in_world(limit)

    def envelope(self, problem: FlipProblem, margins: tuple[float, ...] = (1.0, 0.9)) -> list[RotationLimit]:
        """The largest rotation at each velocity margin (:func:`flipopt.release.envelope.envelope`)."""
        limits = envelope(self.base_robot, self._base_problem(problem), margins, memo=self._largest)
        return [self._limit_in_world(limit) for limit in limits]

    # --- a flip to a place ---------------------------------------------------------------------------------
    def rest_radius_band(self, problem: FlipProblem) -> tuple[float, float]:
        """The least and largest distance from the base axis [m] at which a release within the limits
        brings ``problem``'s box to rest standing (to about 6 mm: :data:`BAND_STEP_M`,
        :data:`BAND_BISECTIONS`; kept here and on disk). The azimuth is joint 1's to choose."""
        return self._band(self._base_problem(problem))

    def landing_at(self, problem: FlipProblem, radius_m: float) -> ReleaseTarget | None:
        """The best release (world frame) that brings ``problem``'s box to rest standing ``radius_m`` [m] from
        the base axis (rounded to :data:`REST_RADIUS_STEP_M`), continued from the flip's best release;
        None where IPOPT finds none (see :meth:`rest_radius_band`)."""
        target = self._place_target(self._base_problem(problem), round(radius_m / REST_RADIUS_STEP_M))
        return None if target is None else self._to_world(target)

    def rest_azimuths(self, target: ReleaseTarget) -> tuple[float, float]:
        """The least and largest azimuth about the base axis [rad], world frame, at which ``target``'s box
        (world frame) comes to rest when the release is turned within joint 1's range; their difference is
        under 2 pi."""
        base = self.robot.T_world_base[:2, 3]
        rest = target.rest_xy - base
        lo, hi = _joint1_range(self.robot, target)
        rest_azimuth = math.atan2(rest[1], rest[0])
        return rest_azimuth + lo - target.q[0], rest_azimuth + hi - target.q[0]

    def _programme_to_place(self, problem: FlipProblem) -> ReleaseProgramme:
        key = problem.key()
        if key in self._place_programmes:
            self._place_programmes.move_to_end(key)
        else:
            self._place_programmes[key] = ReleaseProgramme(self.base_robot, problem, rest_radius=True)
            while len(self._place_programmes) > PLACE_PROGRAMMES_KEPT:
                self._place_programmes.popitem(last=False)
        return self._place_programmes[key]

    def _solve_at(self, problem: FlipProblem, radius_m: float, start: ReleaseTarget) -> ReleaseTarget | None:
        """The release whose box rests ``radius_m`` [m] from the base axis, continued from ``start``; None if
        IPOPT does not converge (base frame)."""
        programme = self._programme_to_place(problem)
        programme.set_rest_radius(radius_m)
        try:
            return programme.solve_from(start)
        except InfeasibleFlipError:
            return None

    def _place_target(self, problem: FlipProblem, radius_mm: int) -> ReleaseTarget | None:
        cached = (problem.key(), radius_mm)
        if cached in self._place:
            return self._place[cached]
        entry = store.entry_key(problem, rest=f"radius {radius_mm} mm")
        target = store.load(entry)
        if target is None:
            best = self._best_in_base(problem)
            radius = radius_mm * REST_RADIUS_STEP_M
            target = self._solve_at(problem, radius, best)
            if target is None:  # far from the best release: continue through the radius half way
                middle_mm = round(0.5 * (radius_mm + _radius_of(best) / REST_RADIUS_STEP_M))
                if abs(middle_mm - radius_mm) * REST_RADIUS_STEP_M >= BAND_STEP_M:
                    middle = self._place_target(problem, middle_mm)
                    target = None if middle is None else self._solve_at(problem, radius, middle)
            if target is not None:
                store.save(entry, target)
        self._place[cached] = target
        return target

    def _band(self, problem: FlipProblem) -> tuple[float, float]:
        key = problem.key()
        if key not in self._bands:
            self._bands[key] = self._stored_band(problem)
        return self._bands[key]

    def _stored_band(self, problem: FlipProblem) -> tuple[float, float]:
        entries = [store.entry_key(problem, rest=f"band {side}") for side in ("least", "largest")]
        stored = [store.load(k) for k in entries]
        if stored[0] is not None and stored[1] is not None:
            return _radius_of(stored[0]), _radius_of(stored[1])
        best = self._best_in_base(problem)
        edges = []
        for sign in (-1.0, 1.0):
            inside, radius = best, _radius_of(best)
            outside = None
            while outside is None:
                found = self._solve_at(problem, radius + sign * BAND_STEP_M, inside)
                if found is None:
                    outside = radius + sign * BAND_STEP_M
                else:
                    inside, radius = found, radius + sign * BAND_STEP_M
            for _ in range(BAND_BISECTIONS):
                middle = 0.5 * (radius + outside)
                found = self._solve_at(problem, middle, inside)
                if found is None:
                    outside = middle
                else:
                    inside, radius = found, middle
            edges.append(inside)
        for entry, edge in zip(entries, edges, strict=True):
            store.save(entry, edge)
        return _radius_of(edges[0]), _radius_of(edges[1])

    def prepare(self, request: PlanRequest, grasp: Grasp) -> None:
        """Solve (or read) what :meth:`for_request` needs for ``request``, before any IK: the flip's best
        release and, for a flip to a place, the release at the target's distance from the base axis.

        Raises:
            InfeasibleFlipError, TargetOutOfReachError: as :meth:`for_request` would.
        """
        problem = self._base_problem(self.problem(request, grasp))
        self._best_in_base(problem)
        if request.land_at is not None:
            self._place_target_at(problem, request.land_at)

    def _in_base_plane(self, land_at: tuple[float, float]) -> tuple[float, float]:
        """(distance from the base axis [m], azimuth about it from the base's x axis [rad]) of a world point."""
        xb, yb = (np.linalg.inv(self.robot.T_world_base) @ np.array([land_at[0], land_at[1], 0.0, 1.0]))[:2]
        return math.hypot(xb, yb), math.atan2(yb, xb)

    def _place_target_at(self, problem: FlipProblem, land_at: tuple[float, float]) -> ReleaseTarget:
        """The release (base frame, not yet turned) whose box rests at ``land_at``'s distance from the base
        axis; raises TargetOutOfReachError (with the band) where none does."""
        x, y = land_at
        radius, _ = self._in_base_plane(land_at)
        known = self._bands.get(problem.key())
        target = None
        if known is None or known[0] <= radius <= known[1]:
            target = self._place_target(problem, round(radius / REST_RADIUS_STEP_M))
        if target is None:
            band = self._band(problem)
            raise TargetOutOfReachError(
                f"the target ({x:.3f}, {y:.3f}) m is beyond the throw's reach: it lies {radius:.3f} m from the base "
                f"axis, and within the limits the box comes to rest standing {band[0]:.3f}-{band[1]:.3f} m from it "
                f"(the {problem.flip.turn} flip, this grasp)", target_xy=(x, y), reason="beyond the throw's reach",
                quantity="distance from the base axis", value=radius, limit=band[0] if radius < band[0] else band[1],
                reachable_radius_m=band)
        return target

    def _release_to_place(self, problem: FlipProblem, land_at: tuple[float, float], q_pick: np.ndarray
                          ) -> ReleaseTarget:
        """The release (base frame) landing at ``land_at`` (world x, y [m]): at the target's distance from
        the base axis, turned to its azimuth (joint 1 nearest its pick value)."""
        x, y = land_at
        _, azimuth = self._in_base_plane(land_at)
        world_azimuth = azimuth + math.atan2(self.robot.T_world_base[1, 0], self.robot.T_world_base[0, 0])
        target = self._place_target_at(problem, land_at)
        lo, hi = _joint1_range(self.robot, target)
        rest_azimuth = math.atan2(target.rest_xy[1], target.rest_xy[0])
        reach = (rest_azimuth + lo - target.q[0], rest_azimuth + hi - target.q[0])
        turns = [azimuth - rest_azimuth + 2.0 * math.pi * k for k in (-1, 0, 1)]
        allowed = [d for d in turns if reach[0] <= rest_azimuth + d <= reach[1]]
        if not allowed:
            yaw = world_azimuth - azimuth
            raise TargetOutOfReachError(
                f"the target ({x:.3f}, {y:.3f}) m lies at azimuth {math.degrees(world_azimuth):.1f} deg, beyond "
                f"joint 1's range: this release lands the box at azimuths {math.degrees(reach[0] + yaw):.1f} to "
                f"{math.degrees(reach[1] + yaw):.1f} deg about the base axis", target_xy=(x, y),
                reason="joint 1's range", quantity="azimuth", value=world_azimuth,
                limit=(reach[0] if azimuth < reach[0] else reach[1]) + yaw,
                reachable_azimuth_rad=(reach[0] + yaw, reach[1] + yaw))
        delta = min(allowed, key=lambda d: abs(target.q[0] + d - q_pick[0]))
        return target.turned(delta)


def _joint1_range(robot: RobotModel, target: ReleaseTarget) -> tuple[float, float]:
    """The values joint 1 may take at ``target``'s release when it is turned about the base axis [rad]: its
    limits (less the programme's margin), less its excursion from the release back along the release window
    and the run-up, and over the brake."""
    lo, hi = robot.limits.lower[0] + POSITION_MARGIN_RAD, robot.limits.upper[0] - POSITION_MARGIN_RAD
    qd_in = target.qd if target.window is None else target.window.start[1]
    q_in = target.q if target.window is None else target.window.start[0]
    below, above = q_in[0] - target.q[0] - 0.5 * target.run_up_time * qd_in[0], 0.0
    below, above = min(below, 0.0), max(below, 0.0)
    if target.brake is not None:
        q_brake = target.brake.state(np.linspace(0.0, target.brake.total_s, 60))[0][:, 0] - target.q[0]
        below, above = min(below, float(q_brake.min())), max(above, float(q_brake.max()))
    return lo - below, hi - above


def _radius_of(target: ReleaseTarget) -> float:
    return float(np.hypot(*target.rest_xy))


@dataclass(frozen=True)
class FlipVerdict:
    """Whether a flip lands within the limits.

    Attributes:
        turn: the flip asked for (name or rotation to upright [rad]).
        rotation: its nominal in-air rotation, release to the aimed contact [rad] (``turn - aim``).
        least_rotation: the least in-air rotation that lands it, with the release turned by the
            programme's release-angle band towards upright [rad].
        feasible: a release within the limits lands it (the release programme solved).
        target: that release, or None.
    """

    turn: object
    rotation: float
    least_rotation: float
    feasible: bool
    target: ReleaseTarget | None

    def as_dict(self) -> dict:
        out = {"rotation_rad": self.rotation, "least_rotation_rad": self.least_rotation, "feasible": self.feasible}
        if self.target is not None:
            t = self.target
            out.update(spin_rad_s=t.spin, flight_s=t.flight_time, impact_speed_m_s=t.impact_speed,
                       solved_rotation_rad=t.rotation, landing_end=t.end)
        return out


