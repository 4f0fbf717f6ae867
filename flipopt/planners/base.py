"""One interface for every planner: a :class:`PlanRequest` in, a :class:`FlipPlan` out.

Every planner is a :class:`FlipPlanner` (``plan(request)``). A planner of one trajectory subclasses
:class:`Planner`, sets ``name`` and implements ``plan_trajectory`` (the motion only); :meth:`Planner.plan`
then checks the result against the same contract for every planner (:func:`verify_plan`), written once
in :func:`check_contract` with its tolerances in :data:`CONTRACT`: limits and margins at every sample,
velocities the derivative of positions, phases, rest and gripper, the pick pose reached, the held box
above the table through the throw, and the box's release state (from the trajectory through forward
kinematics and the grasp) landing inside the window, at the aim, in the full flight simulation.
Register a planner with :func:`register_planner`; look one up with
:func:`flipopt.planners.registry.get_planner`.

Phases of a flip, in order (the ``phase`` label of each trajectory sample): ``approach`` (start to
above the box), ``descend`` (to the pick), ``grasp`` (fingers closing, arm still), ``lift`` (back above
the box), ``throw`` (to the release), ``brake`` (after the release, to rest). The gripper opens at the
release instant.
"""

from __future__ import annotations

import logging
import math
import time
from abc import ABC, abstractmethod
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, ClassVar

import numpy as np

from flipopt.errors import FailureKind, InvalidValueError, PlanningError, UnknownNameError
from flipopt.grasp import Grasp, plan_grasp
from flipopt.held_box import release_box_state
from flipopt.io.flipfile import write_flip
from flipopt.physics import evaluate_landing, import_scipy, simulate_flight
from flipopt.physics.edge_impact import rest_point
from flipopt.placement import check_target
from flipopt.planners.clearance import lowest_box_height
from flipopt.problem import PlanRequest, RobotIdentity
from flipopt.records import FlipRecord, PredictedLanding, ReleaseState
from flipopt.release.condition import MAX_HORIZONTAL_SPEED_M_S
from flipopt.release.targets import ReleaseTargets
from flipopt.robot.ik import pose_error
from flipopt.robot.model import RobotModel
from flipopt.segment import SAMPLE_STEP_S
from flipopt.trajectory import Trajectory

if TYPE_CHECKING:
    from flipopt.physics import BoxState, Flight, Landing

logger = logging.getLogger(__name__)

PHASES = ("approach", "descend", "grasp", "lift", "throw", "brake")




@dataclass(frozen=True)
class ContractTolerances:
    """The planner contract's tolerances, in one place (:func:`check_contract` applies them to every planner).

    Attributes:
        limit_round_off: published position, velocity and acceleration limits may be exceeded by this
            fraction (round-off) [-].
        velocity_margin_slack: velocities may exceed the request's velocity margin by this fraction of it [-].
        max_sample_dt_s: largest time between two samples [s].
        velocity_consistency_rad_s: largest gap between the velocities and the derivative of the positions [rad/s].
        start_rad: the first sample's distance from the request's start configuration [rad].
        rest_rad_s: joint speed allowed at the first and last sample [rad/s].
        gripper_m: the gripper command's distance from the grasp's open and closed gaps around the release [m].
        table_contact_m: how far the held box may touch into the table during the throw [m] (round-off).
        pick_position_m, pick_orientation_rad: the tcp's pose error to the pick over the grasp phase [m, rad].
        pick_rest_rad_s: joint speed allowed while the fingers close [rad/s].
        spin_alignment: ``|omega x n| / |omega|`` allowed at release, ``n`` the grip axis [-].
        grip_axis_vertical: ``|n_z|`` allowed at release (the grip axis horizontal) [-].
        horizontal_speed_slack_m_s: the box's horizontal speed at release may exceed the release condition's
            :data:`flipopt.release.condition.MAX_HORIZONTAL_SPEED_M_S` by this much [m/s].
        aim_rad: the predicted landing tilt's distance from the flip's aimed tilt [rad].
        land_at_m: a flip to a place: the predicted point at rest's distance from the target [m].
    """

    limit_round_off: float = 1e-9
    velocity_margin_slack: float = 2e-3
    max_sample_dt_s: float = SAMPLE_STEP_S + 1e-7
    velocity_consistency_rad_s: float = 1e-3
    start_rad: float = 1e-8
    rest_rad_s: float = 1e-6
    gripper_m: float = 1e-6
    table_contact_m: float = 1e-3
    pick_position_m: float = 1e-3
    pick_orientation_rad: float = math.radians(1.0)
    pick_rest_rad_s: float = 1e-9
    spin_alignment: float = 1e-4
    grip_axis_vertical: float = 1e-4
    horizontal_speed_slack_m_s: float = 1e-4
    aim_rad: float = math.radians(1.0)
    land_at_m: float = 3e-3


CONTRACT = ContractTolerances()
"""The tolerances every planner's plan is checked with."""


@dataclass(frozen=True)
class PlanDiagnostics:
    """How a plan was made.

    Attributes:
        planner: the planner that produced it.
        status: the solver's status (e.g. IPOPT's return status).
        iterations: solver iterations (0 where it does not apply).
        plan_time_s: wall time of planning [s]: the grasp, the one-off work below, and the planner's
            trajectory (IK, timing or the solve); not the contract check after it, nor building the
            planner object (its models and imports).
        setup_s: of ``plan_time_s``, the one-off work for this box, flip and margins that later plans in
            the process reuse: the release target (read from the store, or solved once per machine) and,
            for ``opt``, building its CasADi programme; about 0 on later plans [s].
        residuals: named residuals with their unit in the name (e.g. ``pick_position_m``).
        notes: free remarks, e.g. why other planners failed (``auto``).
    """

    planner: str
    status: str
    iterations: int = 0
    plan_time_s: float = 0.0
    setup_s: float = 0.0
    residuals: dict = field(default_factory=dict)
    notes: tuple[str, ...] = ()

    def summary(self) -> str:
        """One line: planner, status, iterations, time and residuals."""
        res = ", ".join(f"{k}={v:.3g}" for k, v in self.residuals.items())
        return f"{self.planner}: {self.status}, {self.iterations} it, {self.plan_time_s * 1000:.1f} ms; {res}"


@dataclass(frozen=True, eq=False)
class TrajectoryResult:
    """What a planner's ``plan_trajectory`` returns: the motion and its solver facts."""

    trajectory: Trajectory
    status: str
    iterations: int = 0
    notes: tuple[str, ...] = ()


@dataclass(frozen=True, eq=False)
class FlipPlan:
    """A checked flip: the trajectory, the grasp, the release state and the predicted landing.

    Attributes:
        request: what was asked.
        trajectory: the joint trajectory (release instant, gripper command and phases inside).
        grasp: the grasp and key poses.
        box_state: the box at release (:class:`flipopt.physics.BoxState`: centre position [m], orientation,
            velocity [m/s], angular velocity [rad/s], world frame), from forward kinematics of the
            trajectory's release sample and the grasp; :attr:`release` is the same as flip.json records it.
        predicted_landing: the full flight simulation's first contact
            (:class:`flipopt.records.PredictedLanding`).
        landing: the :class:`flipopt.physics.Landing` at first contact (tilt, window, margin).
        diagnostics: how the plan was made.
        robot: the robot it was planned for (:class:`flipopt.problem.RobotIdentity`: name, description hash,
            limits, base pose).
    """

    request: PlanRequest
    trajectory: Trajectory
    grasp: Grasp
    box_state: BoxState
    predicted_landing: PredictedLanding
    landing: Landing
    diagnostics: PlanDiagnostics
    robot: RobotIdentity

    @property
    def release(self) -> ReleaseState:
        """The box at release as flip.json records it (:class:`flipopt.records.ReleaseState`: centre
        position [m], velocity [m/s], angular velocity [rad/s], world frame), from :attr:`box_state`."""
        s = self.box_state
        return ReleaseState(position=s.position, velocity=s.velocity, angular_velocity=s.omega_world)

    @property
    def T_link7_box(self) -> np.ndarray:
        """The box frame in the link-7 frame at release [4x4]."""
        return self.grasp.T_link7_box

    @property
    def release_time(self) -> float:
        """The release instant [s]."""
        return self.trajectory.require_release()

    @property
    def spin(self) -> float:
        """The box's angular speed at release [rad/s]."""
        return float(np.linalg.norm(self.release.angular_velocity))

    def record(self) -> FlipRecord:
        """The :class:`flipopt.records.FlipRecord` of this plan (``flip.json``'s contents)."""
        return FlipRecord(
            planner=self.diagnostics.planner, robot_name=self.robot.name, T_world_base=self.robot.base_pose,
            table_height=self.request.table_height, box=self.request.box, box_pose=self.request.box_pose,
            T_link7_box=self.T_link7_box, release=self.release, predicted_landing=self.predicted_landing,
            land_at=self.request.land_at, robot_description_sha256=self.robot.files_sha256,
            robot_joints=self.robot.joints or None,
            diagnostics={"status": self.diagnostics.status, "iterations": self.diagnostics.iterations,
                         "plan_time_s": self.diagnostics.plan_time_s,
                         "residuals": dict(self.diagnostics.residuals), "notes": list(self.diagnostics.notes),
                         "flip": {"turn": self.request.flip.turn, "aim": self.request.flip.aim}},
        )

    def write(self, path: str | Path) -> tuple[Path, Path]:
        """Write ``flip.csv`` (the trajectory) and ``flip.json`` (the record) (``path``: a directory, or the
        csv's path); returns both paths."""
        return write_flip(path, self.trajectory, self.record())

    def summary(self) -> str:
        """One line with the plan's key numbers and units."""
        land = self.predicted_landing
        return (
            f"{self.diagnostics.planner}: duration {self.trajectory.duration:.3f} s, release at "
            f"{self.release_time:.3f} s with spin {self.spin:.3f} rad/s, landing tilt {land.tilt_deg:.1f} deg in "
            f"({land.window_deg[0]:.1f}, {land.window_deg[1]:.1f}) deg after {land.time - self.release_time:.3f} s, "
            f"planned in {self.diagnostics.plan_time_s * 1000:.0f} ms"
        )


class FlipPlanner(ABC):
    """What every planner offers: ``plan(request)`` returns a checked :class:`FlipPlan` or raises
    :class:`flipopt.errors.PlanningError` (or a child). Subclass :class:`Planner` to plan a trajectory,
    or this directly to combine planners (``auto``: :class:`flipopt.planners.auto.FallbackPlanner`).

    Args:
        robot: the robot model (default: flipopt's iiwa 14 + WSG-50).
        releases: where the releases of this robot's flips are solved and kept
            (:class:`flipopt.release.targets.ReleaseTargets`); default a new one of this planner's own. Pass
            one to share it between planners of the same robot (``auto`` and ``opt`` do).
    """

    name: ClassVar[str] = ""

    def __init__(self, robot: RobotModel | None = None, releases: ReleaseTargets | None = None):
        import_scipy()  # what plans fly and solve with: imported with the planner, not in its first plan
        if releases is not None and robot is not None and releases.robot is not robot:
            raise InvalidValueError("a planner's releases must be those of its own robot model: pass the "
                                    "ReleaseTargets' robot, or no robot")
        self.robot = robot or (releases.robot if releases is not None else RobotModel())
        self.releases = releases or ReleaseTargets(self.robot)

    @classmethod  # noqa: B027 (a hook with a default, not abstract: most planners need no extra)
    def check_available(cls) -> None:
        """Raise :class:`flipopt.errors.MissingExtraError` where the planner needs an optional extra
        that is not installed (cheap: call it before a long run)."""

    @abstractmethod
    def plan(self, request: PlanRequest) -> FlipPlan:
        """A plan for ``request`` that passes the planner contract (:func:`verify_plan`)."""


class Planner(FlipPlanner):
    """A planner of one trajectory. Subclasses set ``name`` and implement :meth:`plan_trajectory`;
    :meth:`plan` checks its result against the contract."""

    @abstractmethod
    def plan_trajectory(self, request: PlanRequest, grasp: Grasp) -> TrajectoryResult:
        """The motion for ``request`` given its grasp; raise PlanningError (or a child) on failure."""

    def prepare(self, request: PlanRequest, grasp: Grasp) -> None:
        """The one-off work for ``request``'s flip problem, kept for every later plan of this planner: the
        release target, and for a flip to a place the release at the target's distance
        (:meth:`flipopt.release.targets.ReleaseTargets.prepare`, kept in :attr:`releases` and on disk). A
        planner that builds more (``opt``: its programme) extends this.

        Raises:
            InfeasibleFlipError: no release within the limits lands the flip.
            TargetOutOfReachError: no release within the limits brings the box to rest at the target's
                distance from the base axis.
        """
        self.releases.prepare(request, grasp)

    def plan(self, request: PlanRequest) -> FlipPlan:
        """Plan, then check the result against the planner contract (:func:`verify_plan`)."""
        started = time.perf_counter()
        if request.land_at is not None:
            base = self.robot.T_world_base[:2, 3]
            check_target(request.land_at, request.box, request.box_pose, (float(base[0]), float(base[1])))
        grasp = plan_grasp(request.box, request.box_pose, self.robot, table_height=request.table_height)
        before = time.perf_counter()
        self.prepare(request, grasp)
        setup_s = time.perf_counter() - before
        result = self.plan_trajectory(request, grasp)
        elapsed = time.perf_counter() - started
        plan = verify_plan(self.robot, request, grasp, result, self.name, elapsed, setup_s)
        logger.info("%s", plan.summary())
        return plan


# --- the contract --------------------------------------------------------------------------------


@dataclass(frozen=True)
class ContractCheck:
    """One clause of the planner contract, measured on one trajectory.

    Attributes:
        name: the clause, e.g. ``velocity`` (the published limits), ``pick position``, ``landing window``.
        passed: the trajectory meets it.
        value, limit: the measured figure and its bound, in ``unit`` (None for a yes/no clause).
        unit: e.g. ``rad/s``, ``m``; ``-`` for ratios.
        joint: the worst joint, where the clause is per joint.
        detail: what was found, in words (the error message's body).
    """

    name: str
    passed: bool
    value: float | None = None
    limit: float | None = None
    unit: str = ""
    joint: str | None = None
    detail: str = ""

    def __str__(self) -> str:
        figure = "" if self.value is None else f" {self.value:.6g} (limit {self.limit:.6g}) {self.unit}"
        return f"{self.name}: {'ok' if self.passed else 'FAILED'}{figure}{'; ' + self.detail if self.detail else ''}"


def _within(name: str, value: float, limit: float, unit: str, detail: str = "", joint: str | None = None
            ) -> ContractCheck:
    return ContractCheck(name, bool(value <= limit), float(value), float(limit), unit, joint, detail)


@dataclass(frozen=True, eq=False)
class ContractReport:
    """Every clause of the planner contract on one trajectory (:func:`check_contract`), in the order
    checked, and the release it computed (None where the trajectory has no release instant).

    Attributes:
        checks: the clauses.
        box_state: the box at release from forward kinematics and the grasp
            (:class:`flipopt.physics.BoxState`).
        flight: the full flight simulation from that state; landing: its first contact
            (:class:`flipopt.physics.Landing`).
    """

    checks: tuple[ContractCheck, ...]
    box_state: BoxState | None = None
    flight: Flight | None = None
    landing: Landing | None = None

    @property
    def passed(self) -> bool:
        return all(c.passed for c in self.checks)

    @property
    def failures(self) -> tuple[ContractCheck, ...]:
        return tuple(c for c in self.checks if not c.passed)

    def __getitem__(self, name: str) -> ContractCheck:
        for check in self.checks:
            if check.name == name:
                return check
        raise UnknownNameError("contract clause", name, [c.name for c in self.checks])

    def summary(self) -> str:
        return "\n".join(map(str, self.checks))


CONTRACT_CLAUSES = (
    "release instant", "sample spacing", "position", "velocity", "acceleration", "velocity margin",
    "velocity consistency", "phases", "start", "rest at the ends", "gripper", "table clearance",
    "pick position", "pick orientation", "pick rest", "spin axis", "grip axis horizontal", "horizontal speed",
    "landing window", "landing direction", "landing aim", "landing point",
)
"""The clauses of :func:`check_contract`, in order (a trajectory without a release instant or a grasp
phase is checked for what does not need them; ``landing point`` passes without a target)."""


def check_contract(robot: RobotModel, request: PlanRequest, grasp: Grasp, trajectory: Trajectory,
                   tolerances: ContractTolerances = CONTRACT) -> ContractReport:
    """Measure ``trajectory`` against every clause of the planner contract (:data:`CONTRACT_CLAUSES`):
    the samples (spacing at most ``max_sample_dt_s``), the published limits and the request's velocity
    margin at every sample, velocities the derivative of positions, the phases in order (:data:`PHASES`),
    the start configuration and rest at both ends, the gripper closed up to the release and open at it,
    the held box above the table through the throw, the pick pose reached with the arm still, the box's
    release state (forward kinematics and the grasp) spinning about the horizontal grip axis with its
    horizontal speed cancelled, and the full flight simulation's first contact inside the window,
    turning towards upright, at the flip's aimed tilt; for a flip to a place, the point at rest from that
    contact (:func:`flipopt.physics.edge_impact.rest_point`) at the target."""
    tol, traj = tolerances, trajectory
    checks: list[ContractCheck] = []
    has_release = traj.release_time is not None and traj.release_index >= 1
    checks.append(ContractCheck("release instant", has_release,
                                detail="" if has_release else "the trajectory has no release instant"))
    checks.append(_within("sample spacing", float(np.diff(traj.t).max()), tol.max_sample_dt_s, "s"))
    report = traj.limits_report(robot.limits)
    for quantity in ("position", "velocity", "acceleration"):
        peak = max((p for p in report.peaks if p.quantity == quantity), key=lambda p: p.ratio)
        checks.append(_within(quantity, peak.ratio, 1.0 + tol.limit_round_off, "-", str(peak), peak.joint))
    velocity = max((p for p in report.peaks if p.quantity == "velocity"), key=lambda p: p.ratio)
    checks.append(_within("velocity margin", velocity.ratio, request.velocity_margin * (1 + tol.velocity_margin_slack),
                          "-", f"{velocity.joint} at {velocity.ratio:.4f} of its limit, planned for "
                          f"{request.velocity_margin:.3f}", velocity.joint))
    consistency = traj.velocity_consistency()
    checks.append(_within("velocity consistency", consistency.max_error_rad_s, tol.velocity_consistency_rad_s,
                          "rad/s", str(consistency)))
    order = tuple(p for i, p in enumerate(traj.phase) if i == 0 or traj.phase[i - 1] != p)
    checks.append(ContractCheck("phases", order == PHASES, detail=f"phases {' -> '.join(order)}, "
                                f"expected {' -> '.join(PHASES)}"))
    checks.append(_within("start", float(np.abs(traj.q[0] - request.start_of(robot)).max()), tol.start_rad,
                          "rad"))
    checks.append(_within("rest at the ends", float(max(np.abs(traj.qd[0]).max(), np.abs(traj.qd[-1]).max())),
                          tol.rest_rad_s, "rad/s"))
    if has_release:
        i = traj.release_index
        gap = max(abs(traj.gripper[i] - grasp.gap_open), abs(traj.gripper[i - 1] - grasp.gap_closed))
        checks.append(_within("gripper", float(gap), tol.gripper_m, "m",
                              "the gripper must be closed before the release and open at it"))
    checks.append(_table_clearance(robot, request, grasp, traj, tol))
    grasping = [k for k, p in enumerate(traj.phase) if p == "grasp"]
    if grasping:
        position_m, orientation_rad = _pick_error(robot, traj, grasp, grasping)
        checks.append(_within("pick position", position_m, tol.pick_position_m, "m"))
        checks.append(_within("pick orientation", orientation_rad, tol.pick_orientation_rad, "rad"))
        checks.append(_within("pick rest", float(np.abs(traj.qd[grasping]).max()), tol.pick_rest_rad_s, "rad/s"))
    else:
        checks.append(ContractCheck("pick position", False, detail="the trajectory has no 'grasp' phase"))
    if not has_release:
        return ContractReport(tuple(checks))
    state = release_box_state(robot, traj, grasp)
    w = state.omega_world
    n = state.R_world_box[:, grasp.grip_axis]
    spin = float(np.linalg.norm(w))
    checks.append(_within("spin axis", float(np.linalg.norm(np.cross(w, n))) / max(spin, 1e-300),
                          tol.spin_alignment, "-", f"spin {spin:.4g} rad/s off the grip axis"))
    checks.append(_within("grip axis horizontal", abs(float(n[2])), tol.grip_axis_vertical, "-"))
    checks.append(_within("horizontal speed", float(np.abs(state.com_velocity(request.box)[:2]).max()),
                          MAX_HORIZONTAL_SPEED_M_S + tol.horizontal_speed_slack_m_s, "m/s"))
    flight = simulate_flight(request.box, state, table_height=request.table_height)
    landing = evaluate_landing(request.box, flight.contact_state)
    tilt_deg, top_deg = math.degrees(landing.tilt), math.degrees(landing.window_top)
    checks.append(ContractCheck("landing window", bool(landing.inside), landing.tilt, landing.window_top, "rad",
                                detail=f"lands with tilt {tilt_deg:.2f} deg, window (0, {top_deg:.2f}) deg"))
    checks.append(ContractCheck("landing direction", bool(landing.turning_to_upright),
                                detail="the box must be turning towards upright at first contact"))
    aim = request.flip.aimed_tilt(landing.window_top)
    checks.append(_within("landing aim", abs(landing.tilt - aim), tol.aim_rad, "rad",
                          f"lands at {tilt_deg:.2f} deg, aimed at {math.degrees(aim):.2f} deg"))
    if request.land_at is None:
        checks.append(ContractCheck("landing point", True, detail="no target asked for (land_at)"))
    else:
        rest = rest_point(request.box, flight.contact_state, grasp.grip_axis)
        miss = float(np.hypot(*(rest - np.asarray(request.land_at))))
        checks.append(_within("landing point", miss, tol.land_at_m, "m",
                              f"comes to rest at ({rest[0]:.4f}, {rest[1]:.4f}) m, {miss * 1000:.1f} mm from the "
                              f"target ({request.land_at[0]:.4f}, {request.land_at[1]:.4f}) m"))
    return ContractReport(tuple(checks), state, flight, landing)


def verify_plan(robot: RobotModel, request: PlanRequest, grasp: Grasp, result: TrajectoryResult, planner: str,
                plan_time_s: float, setup_s: float = 0.0) -> FlipPlan:
    """Check a planner's trajectory against the contract (:func:`check_contract`) and build the
    :class:`FlipPlan`.

    Raises:
        PlanningError: kind ``CONTRACT_VIOLATION``, for the first clause the trajectory breaks (``quantity``:
            the clause's name; ``joint``, ``value`` and ``limit`` where it has them).
    """
    traj = result.trajectory
    contract = check_contract(robot, request, grasp, traj)
    if not contract.passed:
        bad = contract.failures[0]
        what = bad.detail or str(bad)
        raise PlanningError(
            f"{planner}: the plan breaks the planner contract on {bad.name}: {what}",
            kind=FailureKind.CONTRACT_VIOLATION, status=result.status,
            binding=f"{bad.joint} {bad.name}" if bad.joint else bad.name, joint=bad.joint, quantity=bad.name,
            value=bad.value, limit=bad.limit,
        )
    state, flight, landing = contract.box_state, contract.flight, contract.landing
    assert state is not None and flight is not None and landing is not None  # a passed contract computed them
    predicted = PredictedLanding(
        time=traj.require_release() + flight.contact_time, tilt_deg=math.degrees(landing.tilt),
        window_deg=(0.0, math.degrees(landing.window_top)), xy=flight.contact_state.position[:2],
        rest_xy=rest_point(request.box, flight.contact_state, grasp.grip_axis),
    )
    report = traj.limits_report(robot.limits)
    diagnostics = PlanDiagnostics(
        planner=planner, status=result.status, iterations=result.iterations, plan_time_s=plan_time_s,
        setup_s=setup_s,
        residuals={
            "pick_position_m": contract["pick position"].value,
            "pick_orientation_rad": contract["pick orientation"].value,
            "velocity_consistency_rad_s": contract["velocity consistency"].value,
            "landing_margin_rad": landing.margin, "max_velocity_ratio": float(report.ratios("velocity").max()),
            "max_acceleration_ratio": float(report.ratios("acceleration").max()),
        },
        notes=result.notes,
    )
    return FlipPlan(request, traj, grasp, state, predicted, landing, diagnostics, RobotIdentity.of(robot))


def _table_clearance(robot: RobotModel, request: PlanRequest, grasp: Grasp, traj: Trajectory,
                     tol: ContractTolerances) -> ContractCheck:
    """The held box's lowest point over the ``throw`` phase, which must not go into the table."""
    lowest, at = math.inf, 0.0
    for i in (i for i, p in enumerate(traj.phase) if p == "throw"):
        height = lowest_box_height(robot, traj.q[i], grasp.T_link7_box, request.box, request.table_height)
        if height < lowest:
            lowest, at = height, float(traj.t[i])
    return ContractCheck("table clearance", bool(lowest >= -tol.table_contact_m), lowest, -tol.table_contact_m, "m",
                         detail=f"the held box goes {max(0.0, -lowest) * 1000:.1f} mm into the table at t = {at:.3f} s "
                         "(throw phase)")


def _pick_error(robot: RobotModel, traj: Trajectory, grasp: Grasp, indices: list[int]) -> tuple[float, float]:
    """Largest tcp pose error [m, rad] to the pick pose over the ``grasp`` phase's samples ``indices``."""
    errors = [pose_error(robot.frame_pose(traj.q[i], robot.description.tcp_frame), grasp.T_world_tcp_pick)
              for i in indices]
    return max(e[0] for e in errors), max(e[1] for e in errors)


# --- the registry --------------------------------------------------------------------------------

_REGISTRY: dict[str, type[FlipPlanner]] = {}


def register_planner(cls: type[FlipPlanner]) -> type[FlipPlanner]:
    """Class decorator: make a planner available by its ``name``."""
    if not cls.name:
        raise InvalidValueError(f"planner class {cls.__name__} needs a non-empty 'name'")
    _REGISTRY[cls.name] = cls
    return cls


def registered_planners() -> dict[str, type[FlipPlanner]]:
    """The planners registered so far, by name (:mod:`flipopt.planners.registry` registers the built-in ones)."""
    return dict(_REGISTRY)
