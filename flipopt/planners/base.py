"""One interface for every planner: a :class:`PlanRequest` in, a :class:`FlipPlan` out.

A planner subclasses :class:`Planner`, sets ``name`` and implements ``plan_trajectory`` (the motion
only); :meth:`Planner.plan` then checks the result against the same contract for every planner
(:func:`verify_plan`): joint limits at every sample, velocities the derivative of positions, the pick
pose reached, and the box's release state (from the trajectory through forward kinematics and the
grasp) landing inside the window in the full flight simulation, and the held box above the table
through the throw. Register a planner with
:func:`register_planner`; look one up with :func:`get_planner`.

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
from typing import TYPE_CHECKING, ClassVar

import numpy as np

from flipopt.box import Box, BoxPose
from flipopt.errors import InvalidValueError, PlanningError, UnknownNameError
from flipopt.grasp import Grasp
from flipopt.robot.model import HOME_Q  # the default start configuration [rad]
from flipopt.trajectory import Trajectory

if TYPE_CHECKING:
    from flipopt.io.flipfile import FlipRecord, PredictedLanding, ReleaseState
    from flipopt.physics import BoxState, FlipSpec, Landing

logger = logging.getLogger(__name__)

PHASES = ("approach", "descend", "grasp", "lift", "throw", "brake")

VELOCITY_MARGIN = 0.9
"""Default fraction of the published velocity limits the planners plan for (room for a controller)."""

ACCELERATION_MARGIN = 0.9
"""Default fraction of the acceleration limits the planners plan for."""

PICK_POSITION_TOL_M = 1e-3
PICK_ORIENTATION_TOL_RAD = math.radians(1.0)
VELOCITY_CONSISTENCY_TOL_RAD_S = 1e-3
TABLE_CONTACT_TOL_M = 1e-3
"""The held box may come this close to touching the table during the throw [m] (round-off), no closer."""


def _quarter_flip() -> FlipSpec:
    from flipopt.physics import FlipSpec  # late: flipopt.physics imports SciPy

    return FlipSpec("quarter")


@dataclass(frozen=True, eq=False)
class PlanRequest:
    """What to plan.

    Attributes:
        box: the box.
        box_pose: where it rests on the table (world x, y [m], yaw [rad]).
        flip: the flip asked for (:class:`flipopt.physics.FlipSpec`); None: the default quarter turn.
        start: the arm's start configuration (7,) [rad], at rest.
        table_height: the table plane's height [m].
        velocity_margin, acceleration_margin: fractions in (0, 1] of the robot's limits planned for.
        grasp_dwell_s: time the arm stays still at the pick while the fingers close [s].
    """

    box: Box
    box_pose: BoxPose
    flip: FlipSpec = field(default_factory=_quarter_flip)  # None is taken too: the quarter turn
    start: np.ndarray = field(default_factory=lambda: np.array(HOME_Q))
    table_height: float = 0.0
    velocity_margin: float = VELOCITY_MARGIN
    acceleration_margin: float = ACCELERATION_MARGIN
    grasp_dwell_s: float = 0.3

    def __post_init__(self) -> None:
        from flipopt.physics import FlipSpec

        flip = FlipSpec("quarter") if self.flip is None else self.flip
        if not isinstance(flip, FlipSpec):
            raise InvalidValueError(f"PlanRequest.flip must be a FlipSpec or None, got {self.flip!r}")
        object.__setattr__(self, "flip", flip)
        start = np.array(self.start, dtype=float).reshape(-1)
        if start.shape != (7,) or not np.all(np.isfinite(start)):
            raise InvalidValueError(f"PlanRequest.start must be 7 finite joint angles [rad], got {self.start!r}")
        start.setflags(write=False)
        object.__setattr__(self, "start", start)
        for name in ("velocity_margin", "acceleration_margin"):
            value = getattr(self, name)
            if not 0 < value <= 1:
                raise InvalidValueError(f"PlanRequest.{name} must lie in (0, 1], got {value}")
        if not self.grasp_dwell_s > 0:
            raise InvalidValueError(f"PlanRequest.grasp_dwell_s must be positive [s], got {self.grasp_dwell_s}")


@dataclass(frozen=True)
class PlanDiagnostics:
    """How a plan was made.

    Attributes:
        planner: the planner that produced it.
        status: the solver's status (e.g. IPOPT's return status).
        iterations: solver iterations (0 where it does not apply).
        plan_time_s: wall time of planning [s].
        residuals: named residuals with their unit in the name (e.g. ``pick_position_m``).
        notes: free remarks, e.g. why other planners failed (``auto``).
    """

    planner: str
    status: str
    iterations: int = 0
    plan_time_s: float = 0.0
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
        release: the box at release (:class:`flipopt.io.flipfile.ReleaseState`: centre position [m],
            velocity [m/s], angular velocity [rad/s], world frame), from forward kinematics of the
            trajectory's release sample.
        predicted_landing: the full flight simulation's first contact
            (:class:`flipopt.io.flipfile.PredictedLanding`).
        landing: the :class:`flipopt.physics.Landing` at first contact (tilt, window, margin).
        diagnostics: how the plan was made.
        box_state: the box at release as a :class:`flipopt.physics.BoxState` (with its orientation).
    """

    request: PlanRequest
    trajectory: Trajectory
    grasp: Grasp
    release: ReleaseState
    predicted_landing: PredictedLanding
    landing: Landing
    diagnostics: PlanDiagnostics
    box_state: BoxState

    @property
    def T_link7_box(self) -> np.ndarray:
        """The box frame in the link-7 frame at release [4x4]."""
        return self.grasp.T_link7_box

    @property
    def release_time(self) -> float:
        """The release instant [s]."""
        return self.trajectory._require_release()

    @property
    def spin(self) -> float:
        """The box's angular speed at release [rad/s]."""
        return float(np.linalg.norm(self.release.angular_velocity))

    def record(self, robot_name: str = "iiwa14_wsg50", T_world_base: np.ndarray | None = None) -> FlipRecord:
        """The :class:`flipopt.io.flipfile.FlipRecord` of this plan (``flip.json``'s contents)."""
        from flipopt.io.flipfile import FlipRecord

        return FlipRecord(
            planner=self.diagnostics.planner, robot_name=robot_name,
            T_world_base=np.eye(4) if T_world_base is None else T_world_base,
            table_height=self.request.table_height, box=self.request.box, box_pose=self.request.box_pose,
            T_link7_box=self.T_link7_box, release=self.release, predicted_landing=self.predicted_landing,
            diagnostics={"status": self.diagnostics.status, "iterations": self.diagnostics.iterations,
                         "plan_time_s": self.diagnostics.plan_time_s,
                         "residuals": dict(self.diagnostics.residuals), "notes": list(self.diagnostics.notes),
                         "flip": {"turn": self.request.flip.turn, "aim": self.request.flip.aim}},
        )

    def to_csv(self, path):
        """Write ``flip.csv`` and ``flip.json`` (``path``: a directory or the csv's path); returns both paths."""
        from flipopt.io.flipfile import write_flip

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


class Planner(ABC):
    """A flip planner. Subclasses set ``name`` and implement :meth:`plan_trajectory`.

    Args:
        robot: the robot model (default: flipopt's iiwa 14 + WSG-50).
    """

    name: ClassVar[str] = ""

    def __init__(self, robot=None):
        from flipopt.robot.model import RobotModel

        self.robot = robot or RobotModel()

    @classmethod  # noqa: B027 (a hook with a default, not abstract: most planners need no extra)
    def check_available(cls) -> None:
        """Raise :class:`flipopt.errors.MissingExtraError` where the planner needs an optional extra
        that is not installed (cheap: call it before a long run)."""

    @abstractmethod
    def plan_trajectory(self, request: PlanRequest, grasp: Grasp) -> TrajectoryResult:
        """The motion for ``request`` given its grasp; raise PlanningError (or a child) on failure."""

    def plan(self, request: PlanRequest) -> FlipPlan:
        """Plan, then check the result against the planner contract (:func:`verify_plan`)."""
        from flipopt.grasp import plan_grasp

        started = time.perf_counter()
        grasp = plan_grasp(request.box, request.box_pose, self.robot, table_height=request.table_height)
        result = self.plan_trajectory(request, grasp)
        elapsed = time.perf_counter() - started
        plan = verify_plan(self.robot, request, grasp, result, self.name, elapsed)
        logger.info("%s", plan.summary())
        return plan


def verify_plan(robot, request: PlanRequest, grasp: Grasp, result: TrajectoryResult, planner: str,
                plan_time_s: float) -> FlipPlan:
    """Check a planner's trajectory against the contract and build the :class:`FlipPlan`.

    Raises:
        PlanningError: a limit exceeded (binding: the joint and quantity), velocities inconsistent with
            positions, the pick pose missed, or the predicted landing outside the window.
    """
    from flipopt.io.flipfile import PredictedLanding, ReleaseState
    from flipopt.physics import evaluate_landing, simulate_flight

    traj = result.trajectory
    if traj.release_time is None:
        raise PlanningError(f"{planner}: the trajectory has no release instant", status=result.status)
    report = traj.limits_report(robot.limits)
    bad = [v for v in report.violations() if v.quantity != "jerk"]
    if bad:
        worst = max(bad, key=lambda v: v.ratio)
        raise PlanningError(
            f"{planner}: the trajectory exceeds the robot's limits: " + "; ".join(map(str, bad[:4])),
            status=result.status, binding=f"{worst.joint} {worst.quantity}",
        )
    consistency = traj.velocity_consistency()
    if not consistency.within(VELOCITY_CONSISTENCY_TOL_RAD_S):
        raise PlanningError(f"{planner}: velocities are not the derivative of positions: {consistency}",
                            status=result.status, binding="trajectory consistency")
    _check_box_above_table(robot, request, grasp, traj, planner, result.status)
    pick_error_m, pick_error_rad = _pick_error(robot, traj, grasp)
    if pick_error_m > PICK_POSITION_TOL_M or pick_error_rad > PICK_ORIENTATION_TOL_RAD:
        raise PlanningError(
            f"{planner}: the pick pose is missed by {pick_error_m * 1000:.2f} mm and "
            f"{math.degrees(pick_error_rad):.2f} deg "
            f"(tolerance {PICK_POSITION_TOL_M * 1000:.1f} mm, {math.degrees(PICK_ORIENTATION_TOL_RAD):.1f} deg)",
            status=result.status, binding="pick pose",
        )
    state = release_box_state(robot, traj, grasp)
    flight = simulate_flight(request.box, state, table_height=request.table_height)
    landing = evaluate_landing(request.box, flight.contact_state)
    if not landing.inside:
        raise PlanningError(
            f"{planner}: the release lands the box with tilt {math.degrees(landing.tilt):.2f} deg "
            f"({'turning towards' if landing.turning_to_upright else 'turning away from'} upright), outside the "
            f"window (0, {math.degrees(landing.window_top):.2f}) deg",
            status=result.status, binding="landing window",
        )
    release = ReleaseState(position=state.position, velocity=state.velocity, angular_velocity=state.omega_world)
    predicted = PredictedLanding(
        time=traj.release_time + flight.contact_time, tilt_deg=math.degrees(landing.tilt),
        window_deg=(0.0, math.degrees(landing.window_top)), xy=flight.contact_state.position[:2],
    )
    diagnostics = PlanDiagnostics(
        planner=planner, status=result.status, iterations=result.iterations, plan_time_s=plan_time_s,
        residuals={
            "pick_position_m": pick_error_m, "pick_orientation_rad": pick_error_rad,
            "velocity_consistency_rad_s": consistency.max_error_rad_s,
            "landing_margin_rad": landing.margin, "max_velocity_ratio": float(report.ratios("velocity").max()),
            "max_acceleration_ratio": float(report.ratios("acceleration").max()),
        },
        notes=result.notes,
    )
    return FlipPlan(request, traj, grasp, release, predicted, landing, diagnostics, state)


def release_box_state(robot, trajectory: Trajectory, grasp: Grasp):
    """The box's state at the trajectory's release instant, carried by the grasp
    (:class:`flipopt.physics.BoxState`, world frame)."""
    from flipopt.physics import BoxState

    sample = trajectory.release_sample
    link7 = robot.description.link7_frame
    T_world_box = robot.frame_pose(sample.q, link7) @ grasp.T_link7_box
    v_link7, w = robot.frame_velocity(sample.q, sample.qd, link7)
    r = T_world_box[:3, 3] - robot.frame_pose(sample.q, link7)[:3, 3]
    return BoxState(T_world_box[:3, 3], T_world_box[:3, :3], v_link7 + np.cross(w, r), w)


def _check_box_above_table(robot, request: PlanRequest, grasp: Grasp, traj: Trajectory, planner: str,
                           status: str) -> None:
    """The held box clear of the table from the end of the lift to the release (the ``throw`` phase)."""
    from flipopt.planners.clearance import lowest_box_height

    for i in (i for i, p in enumerate(traj.phase) if p == "throw"):
        height = lowest_box_height(robot, traj.q[i], grasp.T_link7_box, request.box, request.table_height)
        if height < -TABLE_CONTACT_TOL_M:
            raise PlanningError(
                f"{planner}: the held box goes {-height * 1000:.1f} mm into the table at t = {traj.t[i]:.3f} s "
                "(throw phase)", status=status, binding="table clearance")


def _pick_error(robot, traj: Trajectory, grasp: Grasp) -> tuple[float, float]:
    """Smallest tcp pose error [m, rad] to the pick pose over the ``grasp`` phase's samples."""
    from flipopt.robot.ik import pose_error

    indices = [i for i, p in enumerate(traj.phase) if p == "grasp"]
    if not indices:
        raise PlanningError("the trajectory has no 'grasp' phase: where does it pick the box?",
                            binding="trajectory phases")
    errors = [pose_error(robot.frame_pose(traj.q[i], robot.description.tcp_frame), grasp.T_world_tcp_pick)
              for i in indices]
    return max(e[0] for e in errors), max(e[1] for e in errors)


# --- the registry --------------------------------------------------------------------------------

_REGISTRY: dict[str, type[Planner]] = {}


def register_planner(cls: type[Planner]) -> type[Planner]:
    """Class decorator: make a planner available by its ``name``."""
    if not cls.name:
        raise InvalidValueError(f"planner class {cls.__name__} needs a non-empty 'name'")
    _REGISTRY[cls.name] = cls
    return cls


def _load_builtin_planners() -> None:
    import importlib

    for module in ("optimization", "ik_interp", "ruckig_planner", "auto", "drake_kto"):
        importlib.import_module(f"flipopt.planners.{module}")


def available_planners() -> list[str]:
    """Names of the registered planners."""
    _load_builtin_planners()
    return sorted(_REGISTRY)


def get_planner(name: str) -> type[Planner]:
    """The planner class registered as ``name``; an unknown name lists the available ones."""
    _load_builtin_planners()
    if name not in _REGISTRY:
        raise UnknownNameError("planner", name, sorted(_REGISTRY))
    return _REGISTRY[name]
