"""``opt``: the whole flip as one CasADi/IPOPT nonlinear programme.

The motion from the start configuration through the pre-grasp and the pick, the grasp dwell and the
lift, to the release and the brake after it, is one kinematic programme (the approach the paper's SNOPT
set-up "was often unable" to solve). Each phase has its own duration (a decision variable) split into
equal intervals of constant joint acceleration, so positions are exactly piecewise quadratic and
velocities piecewise linear: velocity and acceleration limits hold everywhere when they hold at the
knots, and exported samples are exact.

Constraints: the start state; rest at the pre-grasp (tcp above the box) and the pick; the descent and
the lift on the vertical line through the pick with the pick orientation; the launch condition of
:mod:`flipopt.release.condition` at the release, so the programme chooses the release height,
orientation and speeds itself; after it the release programme's brake (:mod:`flipopt.release.brake`:
a line brake along the release velocity, then a cubic Hermite to rest at a configuration the programme
chooses, with the hand clear of the flying box), entered through the release window
(:mod:`flipopt.release.window`: for the last 10 ms before the release the joints keep one
acceleration, chosen with the rest, that carries the box as near its free flight as the limits allow);
the held box above the table from the lift to the
release; joint position, velocity (scaled by the planning margin) and acceleration limits at every knot
and along the brake. Costs: total duration, smoothness (acceleration changes), impact speed, spin, the
box's horizontal speed (landing margin) and the window's free-flight mismatch (release-time margin).

Building the programme is separate from solving it. :class:`FlipProgramme` builds it with CasADi's Opti
(once per box, flip and margins; the start configuration, the key poses, the grasp frame and the landing
end are parameters) and can be inspected (``programme.opti``); :meth:`FlipProgramme.functions` turns it
into CasADi functions of numbers (:class:`flipopt.planners.nlp_functions.NlpFunctions`: the graph expanded
to SX, the bounds on single variables as IPOPT's variable bounds, the derivatives IPOPT asks for), which are
stored on disk, so a later process reads them back in about 0.5 s instead of building them in 1.7 s; and
:class:`FlipSolver` solves them for a start, grasp and warm start, with no symbolic graph at run time.
"""

from __future__ import annotations

import math
import time
from collections import OrderedDict
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Protocol

import numpy as np

from flipopt.errors import InvalidValueError, PlanningError
from flipopt.grasp import Grasp
from flipopt.planners import nlp_functions, opt_key
from flipopt.planners.assembly import assemble, brake_segment, hold
from flipopt.planners.base import Planner, TrajectoryResult, register_planner
from flipopt.planners.ik_interp import IKInterpolationPlanner
from flipopt.planners.nlp_functions import NlpFunctions
from flipopt.problem import PlanRequest
from flipopt.release.brake import (
    BRAKE_TIME_S,
    COAST_S,
    LINE_BRAKE_S,
    Brake,
    BrakeLimits,
    SymbolicBrake,
    add_brake,
    add_table_clearance,
    release_coast_s,
)
from flipopt.release.condition import LaunchGeometry, add_launch_constraints, com_frame, rest_point
from flipopt.release.programme import POSITION_MARGIN_RAD as RELEASE_POSITION_MARGIN_RAD
from flipopt.release.programme import VELOCITY_ROUND_OFF
from flipopt.release.window import AFTER_S, BEFORE_S, MISMATCH_WEIGHT, ReleaseWindow, add_release_window
from flipopt.robot.symbolic import SymbolicKinematics
from flipopt.runtime.interrupts import raise_if_interrupted
from flipopt.runtime.solver_threads import limit_solver_threads
from flipopt.segment import SAMPLE_STEP_S, Segment

if TYPE_CHECKING:
    import casadi as ca

    from flipopt.problem import FlipProblem
    from flipopt.release.targets import ReleaseTargets
    from flipopt.robot.model import RobotModel
    from flipopt.trajectory import Trajectory

SOLVERS_KEPT = 8
"""Programmes ready to solve that one ``opt`` planner keeps (each about 55 MB), the least recently used
dropped first."""

INTERVALS = {"approach": 10, "descend": 4, "lift": 4, "throw": 12, "hold_in": 1}
"""Constant-acceleration intervals per phase of the programme up to the release (the grasp dwell is a
fixed hold; the brake after the release is :class:`flipopt.release.brake.Brake`). ``hold_in`` is the
release window's part before the release (:data:`flipopt.release.window.BEFORE_S` at the window's one
acceleration); it is labelled ``throw`` in the trajectory."""

TRAJECTORY_PHASE = {"hold_in": "throw"}

BRAKE_POSITION_MARGIN_RAD = RELEASE_POSITION_MARGIN_RAD
"""The brake's samples stay this far inside the position limits [rad], as in the release programme: its
cubic can bulge past them between samples (with the knots' 0.005 rad, joint 6 reached 1.001 of its limit)."""

BRAKE_MIN_S = 0.3
"""Least duration of ``opt``'s brake Hermite [s], below the release programme's BRAKE_TIME_S[0] of 1 s:
``opt`` checks the hand's clearance from the flying box along its own brake, and with 0.3 s it stood
40/40 on random200's r000-r039 (r029 among them, the pose 0.1 s brakes struck) and 30/30 on r100-r129
in the cell with perception, its median motion 3.91 -> 3.26 s. ``ik``'s interpolated brake with the
same bound stood 37/40, so the shorter bound is ``opt``'s alone (docs/notebook/performance.md, "Faster motions")."""

DURATION_BOUNDS_S = (0.08, 8.0)
POSITION_MARGIN_RAD = 0.005
"""Knots stay this far inside the position limits [rad]. Between knots, q_k + V_k h/2 within the limits
bounds the quadratic's extreme exactly (it lies at tau* = -V_k/A_k <= h with value q_k + V_k tau*/2)."""
POSE_TOL_M = {"above": 2e-3, "line": 1e-3, "pick": 3e-4}
ORIENTATION_TOL_RAD = {"above": math.radians(1.0), "line": math.radians(1.0), "pick": math.radians(0.3)}

LAND_AT_TOL_M = 2.5e-4
"""A flip to a place: the point at rest stays this close to the target per world axis [m] (the contract
allows 3 mm)."""

MAX_ITERATIONS = 1500
"""IPOPT's iteration limit."""

IPOPT_TOLERANCES = {"tol": 1e-6, "constr_viol_tol": 1e-7, "acceptable_tol": 1e-4, "acceptable_iter": 5,
                    "acceptable_constr_viol_tol": 1e-6}
"""IPOPT's stopping tests: the optimality error 1e-6 with constraints met to 1e-7 (the pick's position
tolerance is 3e-4 m, the joins' 1e-5), or five successive iterates at 1e-4 with constraints met to 1e-6
(why not tighter: docs/notebook/experiments.md)."""

PARTIAL_HESSIAN_MAX_ITERATIONS = 300
"""Iteration limit of a solve without the flat clearances' curvature; one that does not converge is solved
again with the exact Hessian, from the same warm start (the exact Hessian's solves on random200 take 34
iterations in the median and under 190 at most)."""

IPOPT_OPTIONS: dict[str, str | int] = {"mu_strategy": "adaptive", "mumps_pivot_order": 0}
"""IPOPT's algorithm options: the adaptive barrier update, and MUMPS with the approximate minimum degree
ordering (AMD; 14 % less time per iteration than its default ordering here, docs/planners.md)."""

COST_WEIGHTS = {"duration": 1.0, "smoothness": 1e-4, "impact_speed": 30.0, "spin": 1.5, "horizontal_speed": 1e3,
                "free_flight_mismatch": 30.0 * MISMATCH_WEIGHT}
"""Weights of the cost terms: [1/s], [s^4/rad^2 per knot], [s^2/m^2], [s^2/rad^2], [s^2/m^2], [s^3].

The release terms keep the release programme's ratio (impact speed^2 + 0.05 spin^2 +
MISMATCH_WEIGHT mismatch^2) and outweigh the duration; the horizontal speed of the box centre gets its
own weight (how they were chosen: docs/notebook/experiments.md)."""


@dataclass(frozen=True, eq=False)
class PhaseVariables:
    """One phase's decision variables: its duration ``T`` [s], and at its ``K + 1`` knots the joint
    positions ``Q`` (7, K + 1) [rad] and velocities ``V`` [rad/s], with one constant acceleration per
    interval ``A`` (7, K) [rad/s^2]."""

    name: str
    T: ca.MX
    Q: ca.MX
    V: ca.MX
    A: ca.MX
    K: int


LAND_AT_GUESS_M = (0.6, 0.0)
"""The target a programme built with ``land_at`` holds until :meth:`FlipSolver.set_problem` sets one
(world x, y [m]; any value: every solve sets its own)."""


@dataclass(eq=False)
class FlipBuild:
    """What the constraints of the whole-flip programme share while it is built: CasADi's ``Opti``, the
    symbolic kinematics, the problem, the parameters (start [rad], the tcp above the box and at the pick
    [m], the closing axis at the pick, the grasp frame, the landing end), the phases' variables, the scaled
    limits, the table clearances' rows by kind (for :data:`~flipopt.planners.opt_key.EXACT_HESSIAN`); and
    the expressions constraints add for those after them (the launch, the window, the brake, the target,
    the smoothness term)."""

    opti: Any
    kin: SymbolicKinematics
    problem: FlipProblem
    geometry: LaunchGeometry
    params: dict[str, Any]
    phases: dict[str, PhaseVariables]
    lower: np.ndarray
    upper: np.ndarray
    vmax: np.ndarray
    amax: np.ndarray
    clearance_rows: dict[str, list[range]]
    smoothness: Any = 0.0
    launch: Any = None
    window: Any = None
    brake: Any = None
    land: Any = None

    def tcp_at(self, qk: Any, position: Any, tol_m: float, tol_rad: float, xy_only: bool = False) -> None:
        """The tcp at ``position`` [m] within ``tol_m`` (in x, y only with ``xy_only``), pointing down and
        closing along the pick's closing axis within ``tol_rad``, at configuration ``qk``."""
        import casadi as ca

        p, R = self.kin.frame_pose(qk, self.kin.robot.description.tcp_frame)
        d = p[:2] - position[:2] if xy_only else p - position
        self.opti.subject_to(ca.sumsqr(d) <= tol_m**2)
        self.opti.subject_to(ca.dot(R[:, 2], ca.DM([0.0, 0.0, -1.0])) >= math.cos(tol_rad))
        self.opti.subject_to(ca.dot(R[:, 1], self.params["closing"]) >= math.cos(tol_rad))


class FlipConstraint(Protocol):
    """One family of the whole-flip programme's constraints: :meth:`add_to` adds its rows to the programme
    being built (and the expressions later constraints read)."""

    def add_to(self, build: FlipBuild) -> None: ...


@dataclass(frozen=True)
class PhaseMotion:
    """Each phase's intervals of constant acceleration: exact positions and velocities at the knots,
    durations within :data:`DURATION_BOUNDS_S` (the release window's part before the release exactly
    :data:`flipopt.release.window.BEFORE_S`), accelerations, velocities and positions (between knots too)
    within the scaled limits, and each phase joined to the one before it; the smoothness term sums the
    squared changes of acceleration."""

    def add_to(self, build: FlipBuild) -> None:
        import casadi as ca

        opti, lim = build.opti, build.kin.robot.limits
        lo, hi, vmax, amax = build.lower, build.upper, build.vmax, build.amax
        order = list(build.phases)
        for i, name in enumerate(order):
            ph = build.phases[name]
            h = ph.T / ph.K
            if name in TRAJECTORY_PHASE:
                opti.subject_to(ph.T == BEFORE_S)
            else:
                opti.subject_to(opti.bounded(DURATION_BOUNDS_S[0], ph.T, DURATION_BOUNDS_S[1]))
            for k in range(ph.K):
                opti.subject_to(ph.Q[:, k + 1] == ph.Q[:, k] + h * ph.V[:, k] + 0.5 * h**2 * ph.A[:, k])
                opti.subject_to(ph.V[:, k + 1] == ph.V[:, k] + h * ph.A[:, k])
                opti.subject_to(opti.bounded(-amax, ph.A[:, k], amax))
                opti.subject_to(opti.bounded(lo, ph.Q[:, k] + 0.5 * h * ph.V[:, k], hi))
                if k > 0:
                    build.smoothness += ca.sumsqr((ph.A[:, k] - ph.A[:, k - 1]) / lim.acceleration)
            for k in range(ph.K + 1):
                opti.subject_to(opti.bounded(lo, ph.Q[:, k], hi))
                opti.subject_to(opti.bounded(-vmax, ph.V[:, k], vmax))
            if i > 0:
                prev = build.phases[order[i - 1]]
                opti.subject_to(ph.Q[:, 0] == prev.Q[:, prev.K])
                opti.subject_to(ph.V[:, 0] == prev.V[:, prev.K])


@dataclass(frozen=True)
class PickLine:
    """From the start at rest: at rest above the box, down the vertical line through the pick with the
    pick's orientation, at rest at the pick, and back up the line to rest above it (tolerances
    :data:`POSE_TOL_M`, :data:`ORIENTATION_TOL_RAD`)."""

    def add_to(self, build: FlipBuild) -> None:
        opti, params = build.opti, build.params
        approach, descend, lift = (build.phases[n] for n in ("approach", "descend", "lift"))
        opti.subject_to(approach.Q[:, 0] == params["start"])
        opti.subject_to(approach.V[:, 0] == 0)
        opti.subject_to(approach.V[:, approach.K] == 0)
        build.tcp_at(approach.Q[:, approach.K], params["above"], POSE_TOL_M["above"], ORIENTATION_TOL_RAD["above"])
        for k in range(1, descend.K):
            build.tcp_at(descend.Q[:, k], params["pick"], POSE_TOL_M["line"], ORIENTATION_TOL_RAD["line"],
                         xy_only=True)
            build.tcp_at(lift.Q[:, k], params["pick"], POSE_TOL_M["line"], ORIENTATION_TOL_RAD["line"], xy_only=True)
        opti.subject_to(descend.V[:, descend.K] == 0)
        build.tcp_at(descend.Q[:, descend.K], params["pick"], POSE_TOL_M["pick"], ORIENTATION_TOL_RAD["pick"])
        opti.subject_to(lift.V[:, lift.K] == 0)
        build.tcp_at(lift.Q[:, lift.K], params["above"], POSE_TOL_M["above"], ORIENTATION_TOL_RAD["above"])


def _release_state(build: FlipBuild) -> tuple[Any, Any]:
    """The release configuration and joint velocity: the last knot of the window's part before it."""
    before = build.phases["hold_in"]
    return before.Q[:, before.K], before.V[:, before.K]


@dataclass(frozen=True)
class LaunchAtRelease:
    """The launch condition (:func:`flipopt.release.condition.add_launch_constraints`) at the release, with
    the grasp frame and the landing end as parameters."""

    def add_to(self, build: FlipBuild) -> None:
        q, qd = _release_state(build)
        build.launch = add_launch_constraints(build.opti, build.kin, q, qd, build.geometry,
                                              T_link7_box=build.params["T_link7_box"], end=build.params["end"])


@dataclass(frozen=True)
class RestAtTarget:
    """A flip to a place: the box comes to rest within :data:`LAND_AT_TOL_M` per axis of a target that is a
    parameter (world x, y [m]; :func:`flipopt.release.condition.rest_point`)."""

    def add_to(self, build: FlipBuild) -> None:
        opti = build.opti
        build.land = opti.parameter(2)
        opti.set_value(build.land, list(LAND_AT_GUESS_M))
        miss = rest_point(build.launch, build.geometry) - build.land
        opti.subject_to(opti.bounded(-LAND_AT_TOL_M, miss, LAND_AT_TOL_M))


@dataclass(frozen=True)
class WindowAtRelease:
    """The release window (:func:`flipopt.release.window.add_release_window`); its part before the release
    is the ``hold_in`` phase, at the window's one acceleration."""

    def add_to(self, build: FlipBuild) -> None:
        q, qd = _release_state(build)
        lim = build.kin.robot.limits
        build.window = add_release_window(build.opti, build.kin, q, qd, com_frame(build.params["T_link7_box"],
                                          build.geometry), build.lower, build.upper, build.vmax,
                                          build.amax * (1.0 - VELOCITY_ROUND_OFF), lim.jerk)
        build.opti.subject_to(build.phases["hold_in"].A[:, 0] == build.window.qdd)


@dataclass(frozen=True)
class HeldBoxAboveTheTable:
    """The held box and the wrist above the table over the throw and the window's part before the release,
    at each interval's middle and end (a straight low swing dragged half flips' boxes across the table)."""

    def add_to(self, build: FlipBuild) -> None:
        opti, problem = build.opti, build.problem
        first = opti.ng
        for ph in (build.phases["throw"], build.phases["hold_in"]):
            h = ph.T / ph.K
            for k in range(ph.K):
                middle = ph.Q[:, k] + 0.5 * h * ph.V[:, k] + 0.125 * h**2 * ph.A[:, k]
                for qk in (middle, ph.Q[:, k + 1]):
                    add_table_clearance(opti, build.kin, qk, build.params["T_link7_box"], problem.box,
                                        problem.table_height)
        build.clearance_rows.setdefault("table", []).append(range(first, opti.ng))


@dataclass(frozen=True)
class BrakeClearOfTheBox:
    """After the release the release programme's brake to rest (:func:`flipopt.release.brake.add_brake`),
    at least :data:`BRAKE_MIN_S` long, its samples :data:`BRAKE_POSITION_MARGIN_RAD` inside the position
    limits, with the hand clear of the flying box."""

    def add_to(self, build: FlipBuild) -> None:
        lim, problem = build.kin.robot.limits, build.problem
        q_out, qd_out = build.window.end
        build.brake = SymbolicBrake.of(build.opti, q_out, qd_out, start_s=AFTER_S,
                                       coast_s=_coast_s(build.kin.robot, problem))
        limits = BrakeLimits(lim.lower + BRAKE_POSITION_MARGIN_RAD, lim.upper - BRAKE_POSITION_MARGIN_RAD,
                             build.vmax, build.amax, problem.table_height)
        add_brake(build.opti, build.kin, build.brake, build.launch, problem.box, problem.spin_axis,
                  build.params["T_link7_box"], limits, min_duration_s=BRAKE_MIN_S,
                  clearance_rows=build.clearance_rows)


def flip_constraints(land_at: bool) -> tuple[FlipConstraint, ...]:
    """The whole-flip programme's constraints, in the order they are added."""
    return (PhaseMotion(), PickLine(), LaunchAtRelease(), *((RestAtTarget(),) if land_at else ()),
            WindowAtRelease(), HeldBoxAboveTheTable(), BrakeClearOfTheBox())


def flip_cost(build: FlipBuild) -> tuple[Any, Any]:
    """The programme's cost (:data:`COST_WEIGHTS`) and the motion's duration [s] it weighs."""
    import casadi as ca

    launch, W = build.launch, COST_WEIGHTS
    impact2 = launch.impact_vz**2 + launch.centre_velocity[0] ** 2 + launch.centre_velocity[1] ** 2
    duration = sum(ph.T for ph in build.phases.values()) + AFTER_S + build.brake.total
    horizontal2 = launch.centre_velocity[0] ** 2 + launch.centre_velocity[1] ** 2
    cost = (W["duration"] * duration + W["smoothness"] * build.smoothness + W["impact_speed"] * impact2
            + W["spin"] * launch.spin**2 + W["horizontal_speed"] * horizontal2
            + W["free_flight_mismatch"] * ca.sumsqr(build.window.mismatch))
    return cost, duration


class FlipProgramme:
    """The whole-flip NLP for one flip problem; solve it for any start and box pose: the constraints of
    :func:`flip_constraints` and the cost of :func:`flip_cost`.

    Args:
        robot: the robot model (in the world, at its base pose).
        problem: the flip problem (:class:`flipopt.problem.FlipProblem`): box, flip, spin axis, table height
            and margins; its grasp frame is not built in (a parameter, :meth:`FlipSolver.set_problem`).
        grasp_dwell_s: how long the gripper closes at the pick [s].
        land_at: a flip to a place: the box comes to rest standing at a target (a parameter,
            :meth:`FlipSolver.set_problem`) within :data:`LAND_AT_TOL_M` per axis
            (:func:`flipopt.release.condition.rest_point`).
    """

    def __init__(self, robot: RobotModel, problem: FlipProblem, *, grasp_dwell_s: float = 0.3,
                 land_at: bool = False):
        import casadi as ca

        self.robot, self.box, self.spec, self.problem = robot, problem.box, problem.flip, problem
        self.grasp_dwell_s = grasp_dwell_s
        lim = robot.limits
        opti = ca.Opti()
        self.opti = opti
        params = {"start": opti.parameter(7), "above": opti.parameter(3), "pick": opti.parameter(3),
                  "closing": opti.parameter(3),  # the tcp's y axis at the pick (world)
                  "T_link7_box": opti.parameter(4, 4),
                  "end": opti.parameter()}  # the landing end, +1 or -1 (flipopt.release.condition.LANDING_ENDS)
        self.params = params
        self.geometry = LaunchGeometry.of(problem.box, problem.flip, np.eye(4), problem.spin_axis,
                                          problem.table_height)
        self.phases = {name: PhaseVariables(name, opti.variable(), opti.variable(7, K + 1), opti.variable(7, K + 1),
                                            opti.variable(7, K), K) for name, K in INTERVALS.items()}
        self.clearance_rows: dict[str, list[range]] = {}  # rows of each kind of clearance (opt_key.EXACT_HESSIAN)
        build = FlipBuild(opti=opti, kin=SymbolicKinematics(robot), problem=problem, geometry=self.geometry,
                          params=params, phases=self.phases, lower=lim.lower + POSITION_MARGIN_RAD,
                          upper=lim.upper - POSITION_MARGIN_RAD, vmax=lim.velocity * problem.velocity_margin,
                          amax=lim.acceleration * problem.acceleration_margin, clearance_rows=self.clearance_rows)
        self.constraints = flip_constraints(land_at)
        for constraint in self.constraints:
            constraint.add_to(build)
        self.launch, self.window, self.brake, self.p_land = build.launch, build.window, build.brake, build.land
        cost, self.duration = flip_cost(build)
        opti.minimize(cost)

    def functions(self, exact_hessian: bool | None = None) -> NlpFunctions:
        """The programme as CasADi functions of numbers (what :class:`FlipSolver` solves), IPOPT's
        Hessian without the :data:`~flipopt.planners.opt_key.FLAT_CLEARANCES`' curvature unless
        ``exact_hessian`` (default :data:`~flipopt.planners.opt_key.EXACT_HESSIAN`)."""
        exact = opt_key.EXACT_HESSIAN if exact_hessian is None else exact_hessian
        flat = [] if exact else [rows for kind in opt_key.FLAT_CLEARANCES for rows in self.clearance_rows.get(kind, [])]
        variables = {f"{name}.{part}": getattr(ph, part) for name, ph in self.phases.items() for part in "TQVA"}
        variables.update({"window.qdd": self.window.qdd, "flight_time": self.launch.flight_time,
                          "brake.q_rest": self.brake.q_rest, "brake.duration": self.brake.duration,
                          "brake.line_ratio": self.brake.line_ratio})
        parameters = dict(self.params)
        if self.p_land is not None:
            parameters["land"] = self.p_land
        readout = {f"{name}.{part}": getattr(ph, part) for name, ph in self.phases.items() for part in "TQVA"}
        w, b = self.window, self.brake
        readout.update({"window.q": w.q, "window.qd": w.qd, "window.qdd": w.qdd, "window.mismatch": w.mismatch,
                        "brake.q": b.q, "brake.qd": b.qd, "brake.q_rest": b.q_rest, "brake.duration": b.duration,
                        "brake.line_ratio": b.line_ratio, "duration": self.duration, "cost": self.opti.f})
        return NlpFunctions.of_opti(self.opti, variables, parameters, readout, flat)


@dataclass(frozen=True)
class FlipSolution:
    """A solved flip programme: ``values`` (the readout: each phase's ``T``, ``Q``, ``V``, ``A`` as
    ``"<phase>.<part>"``, the window's and the brake's values, ``duration`` [s] and ``cost``), IPOPT's
    ``stats`` and the solution vector ``x``."""

    values: dict[str, np.ndarray]
    stats: dict
    x: np.ndarray

    def value(self, name: str) -> float:
        """A scalar of the readout (e.g. ``"duration"`` [s], ``"cost"``)."""
        return float(np.asarray(self.values[name]).ravel()[0])


class FlipSolver:
    """``opt``'s programme ready to solve (:class:`flipopt.planners.nlp_functions.NlpFunctions`): set the
    problem and the warm start, solve, read the segments.

    Args:
        functions: the programme's functions (:meth:`FlipProgramme.functions`, or read from the store).
        grasp_dwell_s: the grasp dwell it was built with [s]; land_at: whether it has a target.
        coast_s: how long its brake coasts at the release velocity [s] (:func:`_coast_s`).
        exact_hessian: whether its Hessian is the exact one (:data:`~flipopt.planners.opt_key.EXACT_HESSIAN`);
            the iteration limit follows it (:data:`MAX_ITERATIONS`, else :data:`PARTIAL_HESSIAN_MAX_ITERATIONS`).
    """

    def __init__(self, functions: NlpFunctions, *, grasp_dwell_s: float, land_at: bool, exact_hessian: bool,
                 coast_s: float):
        self.functions = functions
        self.grasp_dwell_s, self.coast_s = grasp_dwell_s, coast_s
        self.land_at = land_at
        self.exact_hessian = exact_hessian
        self.intervals = {name: functions.variables[f"{name}.A"].shape[1] for name in INTERVALS}
        self._x0 = functions.x0.copy()
        self._p = np.zeros(sum(v.size for v in functions.parameters.values()))
        self.last_stats: dict = {}
        limit_solver_threads()  # MUMPS's BLAS: one thread, before the first solve (flipopt.runtime.solver_threads)

    @property
    def parameter_values(self) -> np.ndarray:
        """The parameter vector IPOPT gets, as :meth:`set_problem` left it (a copy)."""
        return self._p.copy()

    @property
    def initial_guess(self) -> np.ndarray:
        """The start IPOPT gets, as :meth:`set_initial_guess` left it (a copy)."""
        return self._x0.copy()

    def exact(self) -> FlipSolver:
        """The same programme with the exact Hessian (built from this one's functions, about 1 s)."""
        return FlipSolver(self.functions.with_exact_hessian(), grasp_dwell_s=self.grasp_dwell_s,
                          land_at=self.land_at, exact_hessian=True, coast_s=self.coast_s)

    def set_problem(self, start: np.ndarray, grasp: Grasp, end: int = 1,
                    land_at: tuple[float, float] | None = None) -> None:
        """Set the parameters: start configuration [rad], the grasp's key poses and frame, the landing end
        and, for a programme built with ``land_at``, the target [m]."""
        if (land_at is None) == self.land_at:
            raise InvalidValueError("FlipSolver.set_problem: land_at must be given exactly when the programme "
                                    "was built with land_at")
        values: dict[str, np.ndarray | float] = {
            "start": np.asarray(start, dtype=float), "above": grasp.T_world_tcp_above[:3, 3],
            "pick": grasp.T_world_tcp_pick[:3, 3], "closing": grasp.T_world_tcp_pick[:3, 1],
            "T_link7_box": grasp.T_link7_box, "end": float(end)}
        if land_at is not None:
            values["land"] = np.asarray(land_at, dtype=float)
        for name, value in values.items():
            index = self.functions.parameters[name]
            self._p[index] = np.reshape(value, index.shape)

    def _set(self, name: str, value: float | np.ndarray) -> None:
        index = self.functions.variables[name]
        self._x0[index] = np.reshape(np.asarray(value, dtype=float), index.shape)

    def set_initial_guess(self, guess: dict[str, tuple[float, np.ndarray, np.ndarray]], flight_time: float = 0.3,
                          brake: BrakeGuess | None = None) -> None:
        """Warm start: per phase (duration [s], positions (K+1, 7), velocities (K+1, 7)) at its knots, the
        flight time [s] and the brake. What is not set keeps its last initial value."""
        for name, (T, Q, V) in guess.items():
            self._set(f"{name}.T", T)
            self._set(f"{name}.Q", Q.T)
            self._set(f"{name}.V", V.T)
            h = T / self.intervals[name]
            self._set(f"{name}.A", (np.diff(V, axis=0) / h).T)
            if name == "hold_in":
                self._set("window.qdd", (V[-1] - V[0]) / T)
        self._set("flight_time", flight_time)
        if brake is not None:
            self._set("brake.q_rest", brake.q_rest)
            self._set("brake.duration", brake.duration_s)
            self._set("brake.line_ratio", brake.line_ratio)

    def solve(self) -> FlipSolution:
        """Run IPOPT. Raises PlanningError with IPOPT's status on failure."""
        raise_if_interrupted()  # one swallowed while the programme was built (see flipopt.runtime.interrupts)
        max_iterations = MAX_ITERATIONS if self.exact_hessian else PARTIAL_HESSIAN_MAX_ITERATIONS
        x, stats = self.functions.solve(self._x0, self._p, {"print_level": 0, "sb": "yes", "max_iter": max_iterations,
                                                            **IPOPT_TOLERANCES, **IPOPT_OPTIONS})
        self.last_stats = stats
        raise_if_interrupted()  # IPOPT reports Ctrl-C as a failed solve
        if not stats.get("success", False):
            status = str(stats.get("return_status", "unknown"))
            raise PlanningError(
                f"opt: IPOPT did not solve the flip programme: {status} after {stats.get('iter_count', '?')} "
                "iterations", kind="solver failure", status=status, binding=_binding_hint(status))
        return FlipSolution(self.functions.read(x, self._p), stats, x)

    def segments(self, solution: FlipSolution, grasp: Grasp) -> list[Segment]:
        """The solution as sampled segments (exact piecewise-quadratic evaluation, <= SAMPLE_STEP_S apart)."""
        v = solution.values
        q_pick = v["descend.Q"][:, -1]
        out = []
        for name in INTERVALS:
            T = solution.value(f"{name}.T")
            out.append(_sample_phase(TRAJECTORY_PHASE.get(name, name), T, v[f"{name}.Q"].T, v[f"{name}.V"].T,
                                     v[f"{name}.A"].T.reshape(self.intervals[name], 7)))
            if name == "descend":
                out[-1] = _replace_last(out[-1], q_pick)
                out.append(hold("grasp", q_pick, self.grasp_dwell_s))
        window = ReleaseWindow(v["window.q"].ravel(), v["window.qd"].ravel(), v["window.qdd"].ravel(), BEFORE_S,
                               AFTER_S, v["window.mismatch"].ravel())
        out += [seg for seg in window.segments() if seg.phase == "brake"]  # after the release
        brake = Brake(v["brake.q"].ravel(), v["brake.qd"].ravel(), v["brake.q_rest"].ravel(), self.coast_s,
                      LINE_BRAKE_S, solution.value("brake.line_ratio"), solution.value("brake.duration"), AFTER_S)
        out.append(brake_segment(brake))
        return out


def _replace_last(seg: Segment, q: np.ndarray) -> Segment:
    Q = seg.q.copy()
    Q[-1] = q
    return Segment(seg.phase, seg.t, Q, seg.qd, seg.qdd)


def _sample_phase(name: str, T: float, Q: np.ndarray, V: np.ndarray, A: np.ndarray) -> Segment:
    """Exact samples of one phase: every knot, and points between them <= SAMPLE_STEP_S apart."""
    K = A.shape[0]
    h = T / K
    per = max(1, math.ceil(h / SAMPLE_STEP_S))
    ts, qs, vs, acc = [], [], [], []
    for k in range(K):
        for j in range(per):
            tau = h * j / per
            ts.append(k * h + tau)
            qs.append(Q[k] + V[k] * tau + 0.5 * A[k] * tau**2)
            vs.append(V[k] + A[k] * tau)
            acc.append(A[k])
    ts.append(T)
    qs.append(Q[K])
    vs.append(V[K])
    acc.append(A[K - 1])
    return Segment(name, np.array(ts), np.array(qs), np.array(vs), np.array(acc))


def _binding_hint(status: str) -> str:
    if "Infeasible" in status:
        return ("the launch condition within the velocity limits (see docs/planners.md: the largest rotation "
                "within the limits)")
    return "solver convergence"


@dataclass(frozen=True)
class BrakeGuess:
    """A warm start of the brake: where the arm comes to rest [rad] (7,), the Hermite's duration [s] and
    the line brake's end velocity as a fraction of the release velocity [-]."""

    q_rest: np.ndarray
    duration_s: float
    line_ratio: float


def _coast_s(robot: RobotModel, problem: FlipProblem) -> float:
    """How long the brake coasts at the release velocity for this robot's hand and box [s]
    (:func:`flipopt.release.brake.release_coast_s`)."""
    return release_coast_s(robot, float(problem.box.size[problem.spin_axis]))


def knot_guess(trajectory: Trajectory, intervals: dict[str, int] = INTERVALS, coast_s: float = COAST_S
               ) -> tuple[dict[str, tuple[float, np.ndarray, np.ndarray]], BrakeGuess]:
    """Sample a flip trajectory at each programme phase's knots, and read its brake: a warm start.

    Phase boundaries follow :func:`flipopt.planners.assembly.assemble`: a phase runs from the last
    sample of the phase before it (the shared sample) to its own last sample; the throw ends at the
    release instant, where the brake begins (coasting ``coast_s`` [s] at the release velocity first).
    """
    last = {}
    for i, phase in enumerate(trajectory.phase):
        last[phase] = float(trajectory.t[i])
    missing = [p for p in ("approach", "descend", "grasp", "lift", "throw", "brake") if p not in last]
    if missing:
        raise PlanningError(f"warm start: the trajectory has no {', '.join(missing)} phase",
                            kind="contract violation", binding="warm start", quantity="phases")
    release = trajectory.require_release()
    bounds = {
        "approach": (float(trajectory.t[0]), last["approach"]),
        "descend": (last["approach"], last["descend"]),
        "lift": (last["grasp"], last["lift"]),
        "throw": (last["lift"], release - BEFORE_S),
        "hold_in": (release - BEFORE_S, release),
    }
    guess = {}
    for name, K in intervals.items():
        t0, t1 = bounds[name]
        samples = trajectory.at_times(np.linspace(t0, t1, K + 1))
        guess[name] = (t1 - t0, np.asarray(samples.q), np.asarray(samples.qd))
    # the brake (from the window's end): at rest at the trajectory's end; the line brake's end velocity along
    # its start velocity
    start = release + AFTER_S
    at = trajectory.at_times(np.array([start, start + coast_s + LINE_BRAKE_S]))
    qd0, qd1 = np.asarray(at.qd)
    ratio = float(np.clip(np.dot(qd1, qd0) / max(float(np.dot(qd0, qd0)), 1e-12), 0.0, 1.0))
    duration = float(np.clip(last["brake"] - start - coast_s - LINE_BRAKE_S, BRAKE_MIN_S, BRAKE_TIME_S[1]))
    return guess, BrakeGuess(np.asarray(trajectory.q[-1], dtype=float), duration, ratio)


@register_planner
class OptimizationPlanner(Planner):
    """The whole flip as one CasADi/IPOPT programme, warm-started from the ``ik`` planner's flip."""

    name = "opt"

    def __init__(self, robot: RobotModel | None = None, releases: ReleaseTargets | None = None):
        super().__init__(robot, releases)

        # built here, with its models: not in the first plan's time; it shares this planner's releases
        self._warm: Planner = IKInterpolationPlanner(self.robot, self.releases)
        self._solvers: OrderedDict[tuple[str, bool], FlipSolver] = OrderedDict()

    def _solver(self, problem: FlipProblem, dwell: float, land_at: bool, exact_hessian: bool) -> FlipSolver:
        """The programme for ``problem`` ready to solve, kept here (the :data:`SOLVERS_KEPT` last used): read
        from the store, or built (and stored); with the exact Hessian, built from the default one's functions."""
        key = opt_key.store_key(problem, dwell, land_at)
        kept = (key, exact_hessian and not opt_key.EXACT_HESSIAN)
        if kept in self._solvers:
            self._solvers.move_to_end(kept)
            return self._solvers[kept]
        if kept[1]:
            solver = self._solver(problem, dwell, land_at, False).exact()
        else:
            functions = nlp_functions.load(key)
            if functions is None:
                programme = FlipProgramme(self.robot, problem, grasp_dwell_s=dwell, land_at=land_at)
                functions = programme.functions(opt_key.EXACT_HESSIAN)
                nlp_functions.save(key, functions)
            solver = FlipSolver(functions, grasp_dwell_s=dwell, land_at=land_at, exact_hessian=opt_key.EXACT_HESSIAN,
                                coast_s=_coast_s(self.robot, problem))
        self._solvers[kept] = solver
        while len(self._solvers) > SOLVERS_KEPT:
            self._solvers.popitem(last=False)
        return solver

    def prepare(self, request: PlanRequest, grasp: Grasp) -> None:
        """The release target, and the programme for this flip problem read from the store or built (once
        per planner)."""
        super().prepare(request, grasp)
        self._solver(self.releases.problem(request, grasp), request.grasp_dwell_s, request.land_at is not None,
                     opt_key.EXACT_HESSIAN)

    def programme(self, request: PlanRequest, grasp: Grasp, end: int = 1,
                  exact_hessian: bool | None = None) -> FlipSolver:
        """The (kept) programme for this request's flip problem (and whether it has a target), with its
        parameters set; ``exact_hessian``: :data:`~flipopt.planners.opt_key.EXACT_HESSIAN` unless given."""
        exact = opt_key.EXACT_HESSIAN if exact_hessian is None else exact_hessian
        prog = self._solver(self.releases.problem(request, grasp), request.grasp_dwell_s,
                            request.land_at is not None, exact)
        prog.set_problem(np.asarray(request.start_of(self.robot)), grasp, end, request.land_at)
        return prog

    def warm_start(self, request: PlanRequest, grasp: Grasp) -> Trajectory:
        """The ``ik`` planner's trajectory for the same request (the warm start)."""
        return self._warm.plan_trajectory(request, grasp).trajectory

    def plan_trajectory(self, request: PlanRequest, grasp: Grasp) -> TrajectoryResult:
        """Solve on the landing end of the best release (where the warm start lies), then, if IPOPT fails
        there, on the other end from the same warm start; the error of the first is raised if both fail.
        On each end a solve without the flat clearances' curvature that fails is solved again with the
        exact Hessian (:data:`~flipopt.planners.opt_key.EXACT_HESSIAN`)."""
        warm = self.warm_start(request, grasp)  # for a flip to a place, ik refuses a target out of reach
        problem = self.releases.problem(request, grasp)
        target = self.releases.best(problem)
        preferred = target.end
        guess, brake = knot_guess(warm, coast_s=_coast_s(self.robot, problem))
        started = time.perf_counter()
        first_error: PlanningError | None = None
        hessians = (True,) if opt_key.EXACT_HESSIAN else (False, True)
        iterations = 0
        for end in (preferred, -preferred):
            for exact in hessians:
                prog = self.programme(request, grasp, end, exact_hessian=exact)
                prog.set_initial_guess(guess, flight_time=target.flight_time, brake=brake)
                try:
                    solution = prog.solve()
                except PlanningError as exc:
                    iterations += int(prog.last_stats.get("iter_count", 0))
                    first_error = first_error or exc
                    continue
                stats = solution.stats
                solve_s = time.perf_counter() - started
                traj = assemble(prog.segments(solution, grasp), grasp, join_tol=1e-5)
                hessian = "the exact Hessian" if exact else "the Hessian without the flat clearances' curvature"
                return TrajectoryResult(traj, status=str(stats["return_status"]),
                                        iterations=iterations + int(stats["iter_count"]),
                                        notes=(f"IPOPT {solve_s * 1000:.0f} ms, landing end {end:+d}, {hessian}",))
        assert first_error is not None  # both ends were tried and failed
        raise first_error
