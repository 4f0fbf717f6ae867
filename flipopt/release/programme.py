"""The release-state programme: a release configuration and joint velocity within the limits that give
the held box a release state landing in the window, on either end.

A small CasADi/IPOPT programme over the release state alone (q, qd, flight time) with the launch
condition of :mod:`flipopt.release.condition`, velocity limits scaled by the planning margin, a release
window about it (:mod:`flipopt.release.window`: one constant joint acceleration that carries the box as
close to its free flight as the limits allow, so that an early or late opening changes little), room
before the window for a straight joint-space run-up from rest at the acceleration limits, along which
the box stays above the table, and a brake after it
(:class:`Brake`: a short coast at the release velocity, a straight-line deceleration while the fingers
open, then a cubic Hermite to rest at a configuration the programme chooses) that keeps the hand clear of the
box in flight. Costs:
impact speed (the landing tolerates more tilt error at low impact speed), the horizontal speed (it
topples landings), then spin (a slower spin tolerates more timing error), and the window's free-flight
mismatch; or, for the envelope
(:mod:`flipopt.release.envelope`), the largest
rotation in the air.

Both landing ends (:data:`flipopt.release.condition.LANDING_ENDS`) are one built programme with the end
as a parameter; :meth:`ReleaseProgramme.solve` solves both and keeps the better.

The release state does not depend on where the box lay: the sequential planners (``ik``, ``ruckig``,
``drake-kto``) take it through :meth:`flipopt.release.targets.ReleaseTargets.for_request`, which turns it about
the base axis (joint 1) towards the box, and ``opt`` starts its whole-trajectory programme on its end.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from enum import Enum
from typing import TYPE_CHECKING, Any, Protocol

import numpy as np

from flipopt.errors import InfeasibleFlipError, InvalidValueError
from flipopt.release.brake import (
    Brake, BrakeLimits, SymbolicBrake, add_brake, add_table_clearance, release_coast_s,
)
from flipopt.release.condition import LANDING_ENDS, LaunchGeometry, add_launch_constraints, com_frame, rest_point
from flipopt.release.window import ReleaseWindow, add_release_window
from flipopt.robot.model import SHOULDER_MIRROR_SIGNS
from flipopt.robot.symbolic import SymbolicKinematics
from flipopt.runtime.interrupts import raise_if_interrupted
from flipopt.runtime.solver_threads import limit_solver_threads

if TYPE_CHECKING:
    from flipopt.problem import FlipProblem
    from flipopt.robot.model import RobotModel


class ReleaseConstraint(Protocol):
    """One family of the release programme's constraints: :meth:`add_to` adds its rows to the programme
    being built (and the expressions later constraints read, e.g. the launch or the window)."""

    def add_to(self, build: ReleaseBuild) -> None: ...

RUN_UP_SLACK = 1.15
"""Run-up and follow-through are this much longer than uniform acceleration at the limit needs."""

POSITION_MARGIN_RAD = 0.03
"""Release configuration and its run-up stay this far inside the position limits [rad]."""

N_STARTS = 8
"""Seeded starting points of the release programme per landing end, at most (the best solution is kept)."""

CANDIDATES = 6
"""Best distinct optima of the core programme (per end) that start the full programme."""

STOP_AFTER_REPEATS = 3
"""An end's starts stop once this many of them have reached its best cost (within SAME_COST): quarter
flips' starts all reach one optimum, half flips' spread over several."""

SAME_COST = 1e-3
"""Relative difference of two costs taken as the same optimum."""

HORIZONTAL_SPEED_WEIGHT = 1e3
"""Weight of the box centre's horizontal speed^2 at release in the cost [s^2/m^2], beside impact speed^2
(weight 1): it drives the speed well inside its bound per axis (docs/notebook/experiments.md)."""

POSTURE_WEIGHT = 1e-3
"""Weight of the release posture's distance from the home configuration (joints 2-7) in the cost
[1/rad^2]: of postures that give the box the same release, the one near home (docs/notebook/experiments.md)."""

RUN_UP_SAMPLES = (0.25, 0.5, 0.75, 1.0)
"""Fractions of the straight run-up at which the table clearance is imposed."""

VELOCITY_ROUND_OFF = 1e-6
"""The release velocity (and the release window's acceleration) stays this fraction inside the scaled
limits, so that a retiming that holds it exactly (TOPP-RA, Ruckig) does not step over a limit by
round-off."""

@dataclass(frozen=True, eq=False)
class ReleaseTarget:
    """A release the arm can make within its limits.

    Attributes:
        q, qd: release configuration [rad] and joint velocity [rad/s], (7,).
        rotation: the box's rotation in the air, release to contact [rad].
        run_up_time: time to reach the release window's start velocity from rest at the scaled
            acceleration limits along a straight joint-space line [s].
        centre, centre_velocity, omega: the box at release (world frame) [m, m/s, rad/s].
        flight_time: release to the aimed contact [s]; impact_speed [m/s]; spin [rad/s].
        velocity_ratio: largest |qd_i| / published limit_i [-].
        iterations, status: the solver's.
        end: the landing end (+1 or -1, :data:`flipopt.release.condition.LANDING_ENDS`).
        cost: the programme's objective at the solution [-].
        half_turns: k of the programme that found it (upright at ``phi = k pi``); with ``end`` it names the
            end that lands (programmes of k and k + 1 land the same end with opposite ``end``).
        brake: the motion after the release window, to rest (:class:`Brake`).
        window: the release window about the release (:class:`flipopt.release.window.ReleaseWindow`).
        rest_offset: how far the centre moves along the lean direction from the aimed contact to rest
            [m] (:attr:`flipopt.release.condition.LaunchGeometry.rest_offset`).
        rest_shift, rest_along_n: with a centre-of-mass offset, the centre's offset from the centre of mass
            (which :attr:`centre` is then) at the aimed contact, along ``n x z`` and along ``n`` [m]
            (:meth:`flipopt.release.condition.LaunchGeometry.rest_at_end`); 0 for uniform density.
    """

    q: np.ndarray
    qd: np.ndarray
    rotation: float
    run_up_time: float
    centre: np.ndarray
    centre_velocity: np.ndarray
    omega: np.ndarray
    flight_time: float
    impact_speed: float
    spin: float
    velocity_ratio: float
    iterations: int
    status: str
    end: int = 1
    cost: float = math.nan
    half_turns: int = 1
    brake: Brake | None = None
    window: ReleaseWindow | None = None
    rest_offset: float = 0.0
    rest_shift: float = 0.0
    rest_along_n: float = 0.0

    @property
    def rest_xy(self) -> np.ndarray:
        """Where the box's centre comes to rest standing, world x, y [m] (2,): the ballistic centre at the
        aimed contact moved by :attr:`rest_offset` along the lean direction ``z x n``, ``n`` the spin axis
        (:func:`flipopt.release.condition.rest_point`)."""
        n = self.omega / np.linalg.norm(self.omega)
        contact = self.centre[:2] + self.centre_velocity[:2] * self.flight_time
        if self.rest_shift or self.rest_along_n:
            contact = contact + self.rest_shift * np.array([n[1], -n[0]]) - self.rest_along_n * n[:2]
        return contact + self.rest_offset * np.array([-n[1], n[0]])

    def turned(self, delta: float) -> ReleaseTarget:
        """The same release turned by ``delta`` [rad] about the base axis (joint 1 moves by delta)."""
        c, s = math.cos(delta), math.sin(delta)
        Rz = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
        q = self.q.copy()
        q[0] += delta
        brake = None if self.brake is None else self.brake.turned(delta)
        window = None if self.window is None else self.window.turned(delta)
        return replace(self, q=q, centre=Rz @ self.centre, centre_velocity=Rz @ self.centre_velocity,
                       omega=Rz @ self.omega, brake=brake, window=window)

    def in_world(self, T_world_base: np.ndarray) -> ReleaseTarget:
        """This release, solved in the robot's base frame, in the world of a base at ``T_world_base`` (4x4,
        turned about z only: :meth:`flipopt.problem.FlipProblem.in_base_frame`): the box's centre, velocity
        and spin carried by the base pose; the joint states are the same."""
        T = np.asarray(T_world_base, dtype=float)
        R, p = T[:3, :3], T[:3, 3]
        return replace(self, centre=R @ self.centre + p, centre_velocity=R @ self.centre_velocity, omega=R @ self.omega)

    def mirrored(self, robot: RobotModel) -> ReleaseTarget | None:
        """The same release in the other shoulder posture (:meth:`flipopt.robot.model.RobotModel.shoulder_mirror`),
        turned half a turn about the base, with its window, brake and cost (the posture term changes);
        None where joint 3 would leave its limits (less :data:`POSITION_MARGIN_RAD`) along the run-up, the
        window or the brake. The programme's constraints hold for it as for this one: nothing in them
        but the posture term depends on the azimuth or on the shoulder's posture."""
        rows = [self.q]
        if self.window is not None:
            q_in, qd_in = self.window.start
            rows += [q_in, q_in - 0.5 * self.run_up_time * qd_in, self.window.end[0]]
        if self.brake is not None:
            rows += [self.brake.q_start, self.brake.q_rest,
                     *self.brake.state(np.linspace(0.0, self.brake.total_s, 60))[0]]
        mirror = robot.shoulder_mirror(np.stack(rows), margin=POSITION_MARGIN_RAD)
        if mirror is None:
            return None
        q, home = mirror[0], robot.description.home_q
        window = None if self.window is None else self.window.mirrored(q)
        brake = None
        if self.brake is not None:
            k = 4 if self.window is not None else 1
            brake = self.brake.mirrored(mirror[k], mirror[k + 1])
        half_turn = np.array([-1.0, -1.0, 1.0])
        return replace(self, q=q, qd=self.qd * SHOULDER_MIRROR_SIGNS, centre=self.centre * half_turn,
                       centre_velocity=self.centre_velocity * half_turn, omega=self.omega * half_turn,
                       brake=brake, window=window, cost=self.cost - posture_cost(self.q, home) + posture_cost(q, home))


def posture_cost(q: Any, home: tuple[float, ...]) -> Any:
    """The objective's posture term: :data:`POSTURE_WEIGHT` x the squared distance of joints 2-7 from
    the robot's ``home`` [rad] (its description's ``home_rad``) [-]; ``q`` (7,) numeric or symbolic (CasADi)."""
    import casadi as ca

    if isinstance(q, (ca.MX, ca.SX)):
        return POSTURE_WEIGHT * ca.sumsqr(q[1:] - ca.DM(home[1:]))
    d = np.asarray(q, dtype=float)[1:] - np.asarray(home[1:])
    return POSTURE_WEIGHT * float(d @ d)


SEED_SPREAD = 0.6
"""Seeded release configurations lie uniformly within this fraction of each joint's range about its middle."""


def seed_range(lower: np.ndarray, upper: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Bounds [rad] (7,) of the seeded release configurations: :data:`SEED_SPREAD` of each joint's range
    [``lower``, ``upper``] about its middle (ranges need not be symmetric about zero: the Panda's joints 4
    and 6 are not); for a range symmetric about zero, SEED_SPREAD x its limits."""
    middle = 0.5 * (lower + upper)
    return SEED_SPREAD * lower + (1.0 - SEED_SPREAD) * middle, SEED_SPREAD * upper + (1.0 - SEED_SPREAD) * middle


class ReleaseObjective(Enum):
    """What the release programme optimises.

    ``LAND_SOFTLY``: land the problem's flip at its aim with the least impact speed, horizontal speed and
    spin (and the window's free-flight mismatch). ``LARGEST_ROTATION``: the largest in-air rotation, with
    the release angle about the spin axis free (the envelope, :mod:`flipopt.release.envelope`).
    """

    LAND_SOFTLY = "land softly"
    LARGEST_ROTATION = "largest rotation"


@dataclass(frozen=True)
class ReleaseSolverOptions:
    """IPOPT's options for the release programme.

    Attributes:
        max_iterations: IPOPT's iteration limit for one start.
        print_level: IPOPT's output (0: none).
    """

    max_iterations: int = 400
    print_level: int = 0

    def ipopt(self) -> dict[str, Any]:
        """The options as CasADi's ``ipopt`` plugin takes them."""
        return {"print_level": self.print_level, "sb": "yes", "max_iter": self.max_iterations}


LARGEST_ROTATION_ANGLE_BAND_RAD = math.pi - 0.05
"""The band of release angles about the spin axis the largest-rotation programme allows [rad]: any angle
(k = 1, phi0 = 0), short of the half turn that would make the landing end ambiguous."""

REST_RADIUS_GUESS_M = 0.6
"""The rest radius a programme built with ``rest_radius`` holds until :meth:`ReleaseProgramme.set_rest_radius`
sets one [m] (any value: every solve sets its own)."""


@dataclass(eq=False)
class ReleaseBuild:
    """What the constraints of one release programme share while it is built: CasADi's ``Opti``, the
    symbolic kinematics, the problem, the decision variables (release configuration ``q`` [rad] and joint
    velocity ``qd`` [rad/s], the run-up's time ``t_run`` [s]), the landing end (a parameter) and the scaled
    limits; and the expressions each constraint adds for those after it (the launch, the window, the
    brake, the rest radius)."""

    opti: Any
    kin: SymbolicKinematics
    problem: FlipProblem
    geometry: LaunchGeometry
    q: Any
    qd: Any
    t_run: Any
    end: Any
    lower: np.ndarray
    upper: np.ndarray
    vmax: np.ndarray
    amax: np.ndarray
    launch: Any = None
    window: Any = None
    brake: Any = None
    rest_radius: Any = None


@dataclass(frozen=True)
class Launch:
    """The launch condition (:func:`flipopt.release.condition.add_launch_constraints`) on the landing end
    ``build.end``; ``angle_band`` [rad]: the release angles allowed about the spin axis (None: the
    condition's own band)."""

    angle_band: float | None = None

    def add_to(self, build: ReleaseBuild) -> None:
        extra = {} if self.angle_band is None else {"angle_band": self.angle_band}
        build.launch = add_launch_constraints(build.opti, build.kin, build.q, build.qd, build.geometry,
                                              end=build.end, **extra)


@dataclass(frozen=True)
class JointLimitsAtRelease:
    """The release's joint velocity within the scaled limits and its configuration within the position
    limits (less :data:`POSITION_MARGIN_RAD`)."""

    def add_to(self, build: ReleaseBuild) -> None:
        build.opti.subject_to(build.opti.bounded(-build.vmax, build.qd, build.vmax))
        build.opti.subject_to(build.opti.bounded(build.lower, build.q, build.upper))


@dataclass(frozen=True)
class Window:
    """The release window about the release (:func:`flipopt.release.window.add_release_window`)."""

    def add_to(self, build: ReleaseBuild) -> None:
        geometry, lim = build.geometry, build.kin.robot.limits
        build.window = add_release_window(build.opti, build.kin, build.q, build.qd,
                                          com_frame(build.problem.grasp_frame, geometry), build.lower, build.upper,
                                          build.vmax, build.amax * (1.0 - VELOCITY_ROUND_OFF), lim.jerk)


@dataclass(frozen=True)
class RunUp:
    """The straight joint-space run-up from rest to the window's start at the acceleration limits
    (:data:`RUN_UP_SLACK` longer), within the position limits, the held box and the wrist above the table
    at :data:`RUN_UP_SAMPLES` of it."""

    def add_to(self, build: ReleaseBuild) -> None:
        opti, t_run = build.opti, build.t_run
        q_in, qd_in = build.window.start
        opti.subject_to(t_run * build.amax >= qd_in)
        opti.subject_to(t_run * build.amax >= -qd_in)
        run_up = 0.5 * RUN_UP_SLACK * t_run * qd_in
        opti.subject_to(opti.bounded(build.lower, q_in - run_up, build.upper))
        problem = build.problem
        for f in RUN_UP_SAMPLES:
            add_table_clearance(opti, build.kin, q_in - f * run_up, problem.grasp_frame, problem.box,
                                problem.table_height)


@dataclass(frozen=True)
class BrakeToRest:
    """The brake after the window (:class:`flipopt.release.brake.SymbolicBrake`: a line brake, then a
    Hermite to rest) within the limits and above the table; with ``in_flight_clearance``, the hand clear
    of the flying box (:func:`flipopt.release.brake.add_brake`)."""

    in_flight_clearance: bool = True

    def add_to(self, build: ReleaseBuild) -> None:
        q_out, qd_out = build.window.end
        problem = build.problem
        coast = release_coast_s(build.kin.robot, float(problem.box.size[problem.spin_axis]))
        build.brake = SymbolicBrake.of(build.opti, q_out, qd_out, start_s=build.window.after_s, coast_s=coast)
        limits = BrakeLimits(build.lower, build.upper, build.vmax, build.amax, problem.table_height)
        add_brake(build.opti, build.kin, build.brake, build.launch, problem.box, problem.spin_axis,
                  problem.grasp_frame, limits, in_flight_clearance=self.in_flight_clearance)


@dataclass(frozen=True)
class Joint1NearItsMiddle:
    """Joint 1 within +-pi/2 of the middle of its range at the release: it is turned towards the box
    afterwards (:meth:`ReleaseTarget.turned`), so the release keeps room either way."""

    def add_to(self, build: ReleaseBuild) -> None:
        lim = build.kin.robot.limits
        middle = 0.5 * float(lim.lower[0] + lim.upper[0])
        build.opti.subject_to(build.opti.bounded(middle - math.pi / 2, build.q[0], middle + math.pi / 2))


@dataclass(frozen=True)
class RestRadius:
    """The box comes to rest standing at a distance from the base axis that is a parameter
    (:meth:`ReleaseProgramme.set_rest_radius`; :func:`flipopt.release.condition.rest_point`)."""

    def add_to(self, build: ReleaseBuild) -> None:
        import casadi as ca

        build.rest_radius = build.opti.parameter()
        build.opti.set_value(build.rest_radius, REST_RADIUS_GUESS_M)
        build.opti.subject_to(ca.sumsqr(rest_point(build.launch, build.geometry)) == build.rest_radius**2)


def release_constraints(objective: ReleaseObjective, *, in_flight_clearance: bool = True,
                        rest_radius: bool = False) -> tuple[ReleaseConstraint, ...]:
    """The release programme's constraints, in the order they are added."""
    band = LARGEST_ROTATION_ANGLE_BAND_RAD if objective is ReleaseObjective.LARGEST_ROTATION else None
    constraints: tuple[ReleaseConstraint, ...] = (
        Launch(band), JointLimitsAtRelease(), Window(), RunUp(), BrakeToRest(in_flight_clearance),
        Joint1NearItsMiddle())
    return constraints + ((RestRadius(),) if rest_radius else ())


def release_objective(objective: ReleaseObjective, build: ReleaseBuild) -> Any:
    """The programme's cost: the objective's terms and a small regulariser (joint speeds, the run-up's and
    the brake's durations, the posture)."""
    import casadi as ca

    lim, launch = build.kin.robot.limits, build.launch
    regulariser = (1e-3 * ca.sumsqr(build.qd / lim.velocity) + 1e-2 * (build.t_run + build.brake.duration)
                   + posture_cost(build.q, build.kin.robot.description.home_q))
    if objective is ReleaseObjective.LARGEST_ROTATION:
        return -launch.spin * launch.flight_time + regulariser
    horizontal2 = launch.centre_velocity[0] ** 2 + launch.centre_velocity[1] ** 2
    impact_speed2 = launch.impact_vz**2 + horizontal2
    return (impact_speed2 + 0.05 * launch.spin**2 + HORIZONTAL_SPEED_WEIGHT * horizontal2 + build.window.cost
            + regulariser)


class ReleaseProgramme:
    """The release-state programme for one :class:`flipopt.problem.FlipProblem` (built once): the
    constraints of :func:`release_constraints` and the cost of :func:`release_objective`.

    Args:
        robot: the robot model the problem is posed for (its base where ``problem.robot`` puts it: the
            base frame for :meth:`flipopt.problem.FlipProblem.in_base_frame`).
        problem: the box, flip, grasp frame, spin axis, table height and margins.
        objective: :class:`ReleaseObjective` (default: land the flip softly).
        in_flight_clearance: keep the hand clear of the flying box along the brake (False: the core
            programme that seeds the full one).
        rest_radius: the box comes to rest standing at a given distance from the base axis
            (:meth:`set_rest_radius`; :func:`flipopt.release.condition.rest_point`): the programme of a
            flip to a place, turned afterwards to the place's azimuth.
        options: IPOPT's options (:class:`ReleaseSolverOptions`).
    """

    def __init__(self, robot: RobotModel, problem: FlipProblem, *,
                 objective: ReleaseObjective = ReleaseObjective.LAND_SOFTLY, in_flight_clearance: bool = True,
                 rest_radius: bool = False, options: ReleaseSolverOptions = ReleaseSolverOptions()):
        import casadi as ca

        self.problem, self.objective, self.options = problem, objective, options
        self.in_flight_clearance = in_flight_clearance
        self._rest_radius_wanted = rest_radius
        self._core: ReleaseProgramme | None = None
        self.robot, self.spec, self.box = robot, problem.flip, problem.box
        self.velocity_margin, self.acceleration_margin = problem.velocity_margin, problem.acceleration_margin
        lim = robot.limits
        self.geometry = LaunchGeometry.of(problem.box, problem.flip, problem.grasp_frame, problem.spin_axis,
                                          problem.table_height)
        opti = ca.Opti()
        build = ReleaseBuild(
            opti=opti, kin=SymbolicKinematics(robot), problem=problem, geometry=self.geometry,
            q=opti.variable(7), qd=opti.variable(7), t_run=opti.variable(), end=opti.parameter(),
            lower=lim.lower + POSITION_MARGIN_RAD, upper=lim.upper - POSITION_MARGIN_RAD,
            vmax=lim.velocity * self.velocity_margin * (1.0 - VELOCITY_ROUND_OFF),
            amax=lim.acceleration * self.acceleration_margin)
        self.constraints = release_constraints(objective, in_flight_clearance=in_flight_clearance,
                                               rest_radius=rest_radius)
        for constraint in self.constraints:
            constraint.add_to(build)
        opti.minimize(release_objective(objective, build))
        limit_solver_threads()  # MUMPS's BLAS: one thread (flipopt.runtime.solver_threads)
        opti.solver("ipopt", {"print_time": False, "expand": True}, options.ipopt())
        self._opti, self._q, self._qd, self._t_run, self._launch, self._end = (
            opti, build.q, build.qd, build.t_run, build.launch, build.end)
        self._brake, self._window, self._rest_radius = build.brake, build.window, build.rest_radius
        self._lim = lim

    def set_rest_radius(self, radius_m: float) -> None:
        """The distance from the base axis [m] at which the box must come to rest (a programme built with
        ``rest_radius``)."""
        if self._rest_radius is None:
            raise InvalidValueError("set_rest_radius: this release programme was built without rest_radius")
        self._opti.set_value(self._rest_radius, radius_m)
        if self._core is not None:
            self._core.set_rest_radius(radius_m)

    @property
    def opti(self) -> Any:
        """The CasADi ``Opti`` problem (for inspection in tests)."""
        return self._opti

    def solve(self, n_starts: int = N_STARTS, seed: int = 0, ends: tuple[int, ...] = LANDING_ENDS) -> ReleaseTarget:
        """The best release over both landing ends and ``n_starts`` seeded starting points for each.

        With the in-flight clearances, in two stages: the seeded starts solve the programme without them
        (the core: launch, limits, run-up and brake above the table; a fifth of the cost), and the
        CANDIDATES best distinct core optima of each end start the full programme; seeded starts of the
        full programme only if none of those converges. With a centre-of-mass offset the end with the
        wider window is solved first and the other only if it has no release
        (:meth:`flipopt.release.condition.LaunchGeometry.end_tiers`).

        Raises:
            InfeasibleFlipError: no start converged for any end; the message names the flip and the solver.
        """
        tiers = self.geometry.end_tiers(ends)
        for tier in tiers[:-1]:
            try:
                return self._solve_ends(tier, n_starts, seed)
            except InfeasibleFlipError:
                continue
        return self._solve_ends(tiers[-1], n_starts, seed)

    def _solve_ends(self, ends: tuple[int, ...], n_starts: int, seed: int) -> ReleaseTarget:
        statuses: list[str] = []
        best: ReleaseTarget | None = None
        relaxed_feasible = True
        if self.in_flight_clearance:
            core = self._core_programme()
            relaxed_feasible = False
            for end in ends:
                starts = core._seeded(end, n_starts, seed, statuses)[:CANDIDATES]
                relaxed_feasible = relaxed_feasible or bool(starts)
                for start in starts:
                    assert start.brake is not None  # _target gives every solved release its brake
                    target = self._solve_from(end, start.q, start.qd, start.run_up_time / RUN_UP_SLACK,
                                              start.flight_time, start.brake.q_rest, start.brake.duration_s)
                    if isinstance(target, str):
                        statuses.append(target)
                    else:
                        best = self._better(best, target)
        if best is None and relaxed_feasible:  # the core is a relaxation: where it has no optimum, neither has this
            for end in ends:
                found = self._seeded(end, n_starts, seed, statuses)
                if found:
                    best = self._better(best, found[0])
        if best is None:
            raise InfeasibleFlipError(
                f"no release within the limits lands the {self.spec.turn} flip on either end (solver: "
                f"{', '.join(sorted(set(statuses)))})",
                velocity_margin=self.velocity_margin,
                status=max(sorted(set(statuses)), key=statuses.count) if statuses else "",
            )
        return best

    def _better(self, best: ReleaseTarget | None, target: ReleaseTarget) -> ReleaseTarget:
        """The cheaper of ``best`` and ``target`` in its forward shoulder posture (:meth:`_forward`)."""
        target = self._forward(target)
        return target if best is None or target.cost < best.cost else best

    def _forward(self, target: ReleaseTarget) -> ReleaseTarget:
        """``target`` with the shoulder leaning forward (joint 2 >= 0): where it leans back, its mirror
        (:meth:`ReleaseTarget.mirrored`, the same release turned half a turn about the base), unless joint 3
        has no room for it. Joint 1 is turned to the box afterwards, so a forward release throws on the
        pick's side; one leaning back over the base gave the box off-axis spin as the pads let go (quarter
        flips) and let the arm touch the flying box (half flips), docs/planners.md."""
        if target.q[1] >= 0.0:
            return target
        mirror = target.mirrored(self.robot)
        return target if mirror is None else mirror

    def _core_programme(self) -> ReleaseProgramme:
        if self._core is None:
            self._core = ReleaseProgramme(self.robot, self.problem, objective=self.objective, in_flight_clearance=False,
                                          rest_radius=self._rest_radius_wanted, options=self.options)
            if self._rest_radius is not None:
                self._core.set_rest_radius(float(self._opti.value(self._rest_radius)))
        return self._core

    def _seeded(self, end: int, n_starts: int, seed: int, statuses: list[str]) -> list[ReleaseTarget]:
        """Distinct converged optima from seeded starts on one end, best first; an end's starts stop once
        STOP_AFTER_REPEATS of them have reached its best cost."""
        rng = np.random.default_rng(seed + (0 if end > 0 else 7919))
        found: list[ReleaseTarget] = []
        repeats = 0
        for _ in range(n_starts):
            q0 = rng.uniform(*seed_range(self._lim.lower, self._lim.upper))
            qd0 = rng.uniform(-0.5, 0.5, 7) * self._lim.velocity
            target = self._solve_from(end, q0, qd0, 0.3, 0.4, q0 + 0.15 * qd0, 0.3)
            if isinstance(target, str):
                statuses.append(target)
                continue
            same = [f for f in found if abs(target.cost - f.cost) <= SAME_COST * abs(f.cost)]
            if not same:
                found.append(target)
            found.sort(key=lambda f: f.cost)
            if abs(target.cost - found[0].cost) <= SAME_COST * abs(found[0].cost):
                repeats += 1
                if repeats >= STOP_AFTER_REPEATS:
                    break
        return found

    def solve_from(self, start: ReleaseTarget) -> ReleaseTarget:
        """Solve from ``start`` (the end it lands, its configuration, velocities and timing): continuation.

        Raises:
            InfeasibleFlipError: IPOPT did not converge from there.
        """
        end = start.end * (-1) ** (self.geometry.k - start.half_turns)  # the same physical end in this programme
        brake = start.brake
        q_rest = start.q + 0.15 * start.qd if brake is None else brake.q_rest
        result = self._solve_from(end, start.q, start.qd, start.run_up_time / RUN_UP_SLACK, start.flight_time,
                                  q_rest, 0.3 if brake is None else brake.duration_s)
        if isinstance(result, str):
            raise InfeasibleFlipError(f"the release programme did not converge from the given start ({result})",
                                      velocity_margin=self.velocity_margin, status=result)
        return result

    def _solve_from(self, end: int, q0: np.ndarray, qd0: np.ndarray, t_run0: float, flight_time0: float,
                    q_rest0: np.ndarray,
                    t_brake0: float) -> ReleaseTarget | str:
        """One IPOPT run; the target, or IPOPT's status where it failed."""
        opti = self._opti
        opti.set_value(self._end, end)
        self._brake.set_initial(q_rest0, t_brake0)
        opti.set_initial(self._q, q0)
        opti.set_initial(self._qd, qd0)
        opti.set_initial(self._t_run, t_run0)
        opti.set_initial(self._launch.flight_time, flight_time0)
        raise_if_interrupted()  # one swallowed while the programme was built (see flipopt.runtime.interrupts)
        try:
            sol = opti.solve()
        except RuntimeError:
            raise_if_interrupted()  # IPOPT reports Ctrl-C as a failed solve
            return str(opti.stats()["return_status"])
        return self._target(sol, end)

    def _target(self, sol: Any, end: int) -> ReleaseTarget:
        L = self._launch
        vc = np.asarray(sol.value(L.centre_velocity)).ravel()
        qd = np.asarray(sol.value(self._qd)).ravel()
        impact = math.hypot(float(sol.value(L.impact_vz)), math.hypot(vc[0], vc[1]))
        stats = self._opti.stats()
        q = np.asarray(sol.value(self._q)).ravel()
        return ReleaseTarget(
            q=q, qd=qd, brake=self._brake.value(sol), window=self._window.value(sol),
            rotation=float(sol.value(L.spin * L.flight_time)), run_up_time=RUN_UP_SLACK * float(sol.value(self._t_run)),
            centre=np.asarray(sol.value(L.centre)).ravel(), centre_velocity=vc,
            omega=np.asarray(sol.value(L.omega)).ravel(), flight_time=float(sol.value(L.flight_time)),
            impact_speed=impact, spin=float(sol.value(L.spin)),
            velocity_ratio=float(np.max(np.abs(qd) / self._lim.velocity)),
            iterations=int(stats["iter_count"]), status=str(stats["return_status"]), end=int(end),
            cost=float(sol.value(self._opti.f)), half_turns=self.geometry.k, **self._rest_terms(int(end)),
        )

    def _rest_terms(self, end: int) -> dict[str, float]:
        """:class:`ReleaseTarget`'s rest fields for landing ``end``."""
        geometry = self.geometry
        offset, shift = geometry.rest_at_end(end)
        return {"rest_offset": float(offset), "rest_shift": float(shift),
                "rest_along_n": float(geometry.com_offset[geometry.spin_axis])}
