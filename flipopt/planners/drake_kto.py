"""The ``drake-kto`` comparator: the paper's kinematic trajectory optimisation (RoboFlipper, section
IV.C.2) with Drake's ``KinematicTrajectoryOptimization`` and SNOPT. Needs the optional ``drake``
extra (``pip install -e '.[drake]'``); pydrake is imported only when a planner is built.

The paper's set-up: a B-spline path ``r(s)``, ``s`` in [0, 1], traversed in a free duration ``T``
(``q(t) = r(t / T)``); a duration cost and a path-length cost; pose constraints on the gripper at the
above-object and pick points; a launch-velocity constraint at the end. flipopt's contract (rest at the
pick for the grasp dwell, rest at the end) splits it into three programmes, each with the joint
position bounds and the velocity and acceleration bounds of ``robot.limits`` scaled by the request's
margins (KTO imposes them on the B-spline's control points, so they hold at every instant):

* ``pick`` (phases ``approach`` then ``descend``, split at ``s_above``): from ``request.start`` at
  rest; the tcp at ``grasp.T_world_tcp_above`` at ``s_above``; at ``grasp.T_world_tcp_pick`` at s = 1,
  at rest.
* ``grasp``: the arm still at the pick for ``request.grasp_dwell_s``.
* ``throw`` (phases ``lift`` then ``throw``, split at ``s_above``): from the pick at rest; the tcp
  above the box at ``s_above``; at s = 1 the release target's joint state ``(q_r, qd_r)``.
* ``brake``: from the release state ``(q, qd)`` to rest, duration cost only. The release instant is
  its first sample.

The release target comes from :meth:`flipopt.release.targets.ReleaseTargets.for_request` (the launch
condition every flipopt planner uses). The throw ends exactly on its joint state, as every flipopt
planner's does, by equality constraints on the B-spline's end (linear in its control points). Until
2026-12-15 the throw ended on the box's release pose and twist within the paper's tolerances (Drake's
``PositionConstraint``, ``OrientationConstraint``, ``SpatialVelocityConstraint``: 1 mm, 0.25 deg,
2 mm/s, 0.01 rad/s, 5 mrad). SNOPT's solutions sit on those tolerances' edges, and the planner contract
asks for the spin within 1e-4 of the horizontal grip axis: every plan of random100 was refused (the
spin 0.39 deg off the grip axis, the grip axis 0.23 deg off horizontal), so the comparator planned
nothing (``docs/drake-comparator.md``). The key configurations from placo IK and ``(q_r, qd_r)`` also
serve as the initial guess (control points through them at their estimated normalised times).

SNOPT (in Drake's pip wheels) runs with the iteration and time limits of :data:`SNOPT_OPTIONS` per
programme; its exit code (``info``) is the status, its major iterations (read from its print file) the
iteration count. A programme SNOPT does not solve raises :class:`flipopt.errors.PlanningError` with
``status`` ``"SNOPT <info>: <meaning>"`` and ``binding`` the programme's name.
"""

from __future__ import annotations

import logging
import math
import re
import tempfile
import xml.etree.ElementTree as ET
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike

from flipopt.errors import FailureKind, MissingExtraError, PlanningError, RobotDescriptionError
from flipopt.grasp import Grasp
from flipopt.planners.assembly import assemble, hold
from flipopt.planners.base import Planner, TrajectoryResult, register_planner
from flipopt.planners.keyposes import key_configurations
from flipopt.problem import PlanRequest
from flipopt.robot.ik import PoseIK
from flipopt.segment import Segment, sample_times

if TYPE_CHECKING:
    from pydrake.multibody.tree import Frame
    from pydrake.planning import KinematicTrajectoryOptimization
    from pydrake.solvers import MathematicalProgram, MathematicalProgramResult
    from pydrake.trajectories import BsplineTrajectory

    from flipopt.release.targets import ReleaseTargets
    from flipopt.robot.limits import JointLimits
    from flipopt.robot.model import RobotDescription, RobotModel

logger = logging.getLogger(__name__)

END_OFFSET_S = 1e-4
"""Extra samples this far inside both ends of each programme [s]: where two programmes (or a programme
and the grasp dwell) meet, the acceleration steps, and the short interval keeps the velocity-consistency
residual of the samples far below 1e-3 rad/s."""

SPLINE_ORDER = 4
"""B-spline order (cubic), Drake's default."""

CONTROL_POINTS = {"pick": 10, "throw": 10, "brake": 6}
"""B-spline control points per programme (10 as in Drake's KTO examples; the brake is one short move)."""

DURATION_WEIGHT = 1.0
PATH_LENGTH_WEIGHT = 1.0
"""The paper's costs: duration [s] plus the path length in joint space [rad] (sum of control-point
distances, Drake's ``AddPathLengthCost``)."""

DURATION_BOUNDS_S = (0.05, 10.0)
"""Bounds on each programme's duration T [s]."""

POSE_TOL_M = 5e-4
POSE_TOL_RAD = math.radians(0.5)
"""The paper's epsilon at the above-object and pick points: tcp position [m, norm] and orientation
[rad] (half the contract's 1 mm / 1 deg at the pick)."""


SNOPT_OPTIONS = {"Major iterations limit": 500, "Time limit": 5.0}
"""SNOPT's options per programme (wall time in s). The iteration limit binds (500 major iterations take
about 1.3 s); the time limit only guards. Every other option is as Drake runs SNOPT (its print file:
major feasibility tolerance 1e-6, major optimality tolerance 2e-6)."""

JOIN_TOL = 1e-6
"""Largest mismatch [rad, rad/s] where one programme's end state is snapped onto the next one's start
(or an end at rest onto zero velocity) before assembling."""

SNOPT_EXITS = {
    1: "optimality conditions satisfied",
    3: "requested accuracy could not be achieved",
    11: "infeasible linear constraints",
    12: "infeasible linear equalities",
    13: "nonlinear infeasibilities minimized",
    14: "infeasibilities minimized",
    15: "infeasible linear constraints in QP subproblem",
    21: "unbounded objective",
    22: "constraint violation limit reached",
    31: "iteration limit reached",
    32: "major iteration limit reached",
    33: "the superbasics limit is too small",
    34: "time limit reached",
    41: "current point cannot be improved",
    42: "singular basis",
    43: "cannot satisfy the general constraints",
    44: "ill-conditioned null-space basis",
    45: "unable to compute acceptable LU factors",
    61: "undefined function at the first feasible point",
    62: "undefined function at the initial point",
    63: "unable to proceed into undefined region",
}
"""SNOPT 7 exit codes (``info``) and their meaning (SNOPT 7 user's guide)."""

INSTALL_HINT = "pip install -e '.[drake]' (a checkout) or pip install 'flipopt[drake]'"


def _require_pydrake() -> None:
    """Raise MissingExtraError, saying how to install it, where pydrake is missing."""
    try:
        import pydrake  # noqa: F401
    except ImportError as exc:
        raise MissingExtraError(
            f"the drake-kto planner needs Drake (pydrake), which is not installed: {INSTALL_HINT}"
        ) from exc


def kinematic_urdf(description: RobotDescription) -> tuple[str, str]:
    """The robot's URDF reduced to what planning needs, as text, and the name of its root link.

    Visual and collision geometry (mesh paths, package:// URIs), transmissions and gazebo tags are
    dropped; the finger joints (prismatic, one a ``<mimic>``) become fixed, which does not move the
    tcp. The arm's joints, links, inertias and the tcp frame are kept as they are.
    """
    try:
        root = ET.parse(description.urdf_path).getroot()
    except (OSError, ET.ParseError) as exc:
        raise RobotDescriptionError(f"cannot read {description.urdf_path}: {exc}") from exc
    for tag in ("transmission", "gazebo"):
        for element in root.findall(tag):
            root.remove(element)
    for link in root.findall("link"):
        for tag in ("visual", "collision"):
            for element in link.findall(tag):
                link.remove(element)
    children = set()
    for joint in root.findall("joint"):
        child = joint.find("child")
        if child is None:
            raise RobotDescriptionError(f"{description.urdf_path}: joint {joint.get('name')!r} has no <child>")
        children.add(child.get("link"))
        if joint.get("name") in description.finger_joints:
            joint.set("type", "fixed")
            for tag in ("axis", "limit", "mimic", "dynamics", "safety_controller"):
                for element in joint.findall(tag):
                    joint.remove(element)
    roots = [link.get("name", "") for link in root.findall("link") if link.get("name") not in children]
    if len(roots) != 1:
        raise RobotDescriptionError(f"{description.urdf_path}: expected one root link, found {roots}")
    return ET.tostring(root, encoding="unicode"), roots[0]


class DrakeArm:
    """flipopt's robot as a Drake ``MultibodyPlant`` (kinematics only, in double), its root
    link welded to the world at ``robot.T_world_base``, positions in ``robot.limits.names`` order.

    Raises:
        RobotDescriptionError: Drake cannot parse the reduced URDF, or its positions are not the arm's
            seven joints in order.
    """

    def __init__(self, robot: RobotModel):
        from pydrake.math import RigidTransform
        from pydrake.multibody.parsing import Parser
        from pydrake.multibody.plant import MultibodyPlant

        text, root = kinematic_urdf(robot.description)
        plant = MultibodyPlant(time_step=0.0)
        try:
            Parser(plant).AddModelsFromString(text, "urdf")
        except RuntimeError as exc:
            raise RobotDescriptionError(f"Drake cannot parse {robot.description.urdf_path}: {exc}") from exc
        plant.WeldFrames(plant.world_frame(), plant.GetFrameByName(root), RigidTransform(robot.T_world_base))
        plant.Finalize()
        starts = [plant.GetJointByName(name).position_start() for name in robot.limits.names]
        if plant.num_positions() != robot.dof or starts != list(range(robot.dof)):
            raise RobotDescriptionError(
                f"Drake's model of {robot.description.urdf_path} has {plant.num_positions()} positions "
                f"(arm joints at {starts}); expected the {robot.dof} arm joints in order")
        self.plant = plant
        self.context = plant.CreateDefaultContext()
        self.tcp = plant.GetFrameByName(robot.description.tcp_frame)
        self.link7 = plant.GetFrameByName(robot.description.link7_frame)

    def frame_pose(self, q: np.ndarray, frame: Frame) -> np.ndarray:
        """T_world_frame (4x4) at q [rad]."""
        self.plant.SetPositions(self.context, q)
        return frame.CalcPoseInWorld(self.context).GetAsMatrix4()


@dataclass(frozen=True, eq=False)
class LaunchState:
    """What the end of the throw must reach, from the release target through the grasp (world frame):
    the box pose ``T_world_box`` [4x4, m], its centre velocity [m/s] and angular velocity [rad/s]."""

    T_world_box: np.ndarray
    velocity: np.ndarray
    omega: np.ndarray

    @classmethod
    def of(cls, robot: RobotModel, grasp: Grasp, q: np.ndarray, qd: np.ndarray) -> LaunchState:
        """The launch state of the held box at joint state (q [rad], qd [rad/s])."""
        link7 = robot.description.link7_frame
        T_world_link7 = robot.frame_pose(q, link7)
        T_world_box = T_world_link7 @ grasp.T_link7_box
        v7, w = robot.frame_velocity(q, qd, link7)
        return cls(T_world_box, v7 + np.cross(w, T_world_box[:3, 3] - T_world_link7[:3, 3]), w)


@dataclass(frozen=True, eq=False)
class Solved:
    """One solved programme: its trajectory q(t) (Drake ``BsplineTrajectory``, t in [0, T] [s]),
    SNOPT's exit code, major iterations and solve time [s]."""

    name: str
    trajectory: BsplineTrajectory
    info: int
    iterations: int
    solve_time_s: float

    @property
    def duration(self) -> float:
        return float(self.trajectory.end_time())


def snopt_status(info: int) -> str:
    """``"SNOPT <info>: <meaning>"`` for an exit code."""
    return f"SNOPT {info}: {SNOPT_EXITS.get(info, 'see the SNOPT user guide')}"


@register_planner
class DrakeKTOPlanner(Planner):
    """The paper's kinematic trajectory optimisation in Drake, solved by SNOPT (module docstring).

    Args:
        robot: the robot model (default: flipopt's iiwa 14 + WSG-50).

    Raises:
        MissingExtraError: pydrake is not installed (on construction), or its build has no SNOPT.

    ``plan_trajectory`` raises :class:`flipopt.errors.UnreachableError` (a key pose has no IK seed),
    :class:`flipopt.errors.InfeasibleFlipError` (no release within the limits) or
    :class:`flipopt.errors.PlanningError` (SNOPT fails a programme: ``status`` its exit code,
    ``binding`` the programme).
    """

    name = "drake-kto"

    @classmethod
    def check_available(cls) -> None:
        """Raise MissingExtraError where pydrake is not installed."""
        _require_pydrake()

    def __init__(self, robot: RobotModel | None = None, releases: ReleaseTargets | None = None):
        super().__init__(robot, releases)
        _require_pydrake()
        from pydrake.solvers import SnoptSolver

        self.solver = SnoptSolver()
        if not self.solver.available():
            raise MissingExtraError(
                "the drake-kto planner is defined with SNOPT, and this pydrake build has none; Drake's "
                f"pip wheels include it: {INSTALL_HINT}")
        self.ik = PoseIK(self.robot)
        self.arm = DrakeArm(self.robot)

    def plan_trajectory(self, request: PlanRequest, grasp: Grasp) -> TrajectoryResult:
        """The flip as three KTO programmes and the grasp dwell (module docstring); ``iterations``: the
        programmes' SNOPT major iterations summed; ``status``: their SNOPT exits (distinct ones, in order)."""
        keys = key_configurations(self.robot, self.ik, grasp, request.start_of(self.robot))
        target = self.releases.for_request(request, grasp, keys.pick)
        launch = LaunchState.of(self.robot, grasp, target.q, target.qd)
        limits = self.robot.limits.scaled(request.velocity_margin, request.acceleration_margin)
        start = request.start_of(self.robot)
        zero = np.zeros(self.robot.dof)
        run_up = 0.5 * target.run_up_time * target.qd

        legs = [_rest_to_rest_time(start, keys.above, limits), _rest_to_rest_time(keys.above, keys.pick, limits)]
        s_above_pick = legs[0] / sum(legs)
        pick = self._solve("pick", limits, guess=([start, keys.above, keys.pick], [0.0, s_above_pick, 1.0]),
                           duration=sum(legs), q_start=start, qd_end=zero,
                           poses=[("above", grasp.T_world_tcp_above, s_above_pick),
                                  ("pick", grasp.T_world_tcp_pick, 1.0)])
        q_pick, _ = _end_state(pick, rest=True)

        q_b = target.q - run_up
        legs = [_rest_to_rest_time(keys.pick, keys.above, limits), _rest_to_rest_time(keys.above, q_b, limits),
                target.run_up_time]
        s_above_throw = legs[0] / sum(legs)
        throw = self._solve("throw", limits,
                            guess=([q_pick, keys.above, q_b, target.q], np.cumsum([0.0, *legs]) / sum(legs)),
                            duration=sum(legs), q_start=q_pick, qd_end=target.qd,
                            poses=[("above", grasp.T_world_tcp_above, s_above_throw)],
                            release=(np.asarray(target.q, dtype=float), np.asarray(target.qd, dtype=float)))
        q_rel, qd_rel = _end_state(throw, rest=False)

        brake = self._solve("brake", limits, guess=([q_rel, q_rel + run_up], [0.0, 1.0]),
                            duration=target.run_up_time, q_start=q_rel, qd_start=qd_rel, qd_end=zero)

        segments = _sample(pick, [("approach", 0.0, s_above_pick), ("descend", s_above_pick, 1.0)], rest_end=True)
        segments.append(hold("grasp", q_pick, request.grasp_dwell_s))
        segments += _sample(throw, [("lift", 0.0, s_above_throw), ("throw", s_above_throw, 1.0)], start=(q_pick, zero))
        segments += _sample(brake, [("brake", 0.0, 1.0)], rest_end=True, start=(q_rel, qd_rel))
        trajectory = assemble(segments, grasp)

        solves = (pick, throw, brake)
        programmes = "; ".join(f"{s.name} {snopt_status(s.info)} in {s.iterations} major it, "
                               f"{s.solve_time_s * 1000:.0f} ms, T {s.duration:.3f} s" for s in solves)
        notes = (
            f"Drake KinematicTrajectoryOptimization + SNOPT: {programmes}",
            f"launch twist from the release target: centre velocity {np.round(launch.velocity, 4).tolist()} m/s, "
            f"spin {np.linalg.norm(launch.omega):.4f} rad/s",
        )
        logger.debug("%s", notes[0])
        status = ", ".join(dict.fromkeys(snopt_status(s.info) for s in solves))
        return TrajectoryResult(trajectory, status=status,
                                iterations=sum(s.iterations for s in solves), notes=notes)

    # --- one programme -------------------------------------------------------------------------

    def _solve(self, name: str, limits: JointLimits, *, guess: tuple[ArrayLike, Sequence[float] | np.ndarray],
               duration: float, q_start: np.ndarray, qd_end: np.ndarray, qd_start: np.ndarray | None = None,
               poses: Sequence[tuple[str, np.ndarray, float]] = (),
               release: tuple[np.ndarray, np.ndarray] | None = None) -> Solved:
        """Build and solve one KTO programme.

        Args:
            name: ``pick``, ``throw`` or ``brake`` (control points from :data:`CONTROL_POINTS`).
            limits: the scaled joint limits (velocity [rad/s], acceleration [rad/s^2]).
            guess: (waypoints (M, 7) [rad], their normalised times (M,)) for the initial guess.
            duration: the initial guess of T [s].
            q_start: r(0) [rad]; qd_start: q'(0) [rad/s] (None: rest).
            qd_end: q'(T) of the initial guess [rad/s].
            poses: (label, T_world_tcp [4x4], s) pose constraints on the tcp.
            release: the release target's (q_r [rad], qd_r [rad/s]) at s = 1; None: rest at s = 1.

        Raises:
            PlanningError: SNOPT does not solve it (status: its exit code; binding: ``name``).
        """
        from pydrake.planning import KinematicTrajectoryOptimization
        from pydrake.solvers import Binding, LinearConstraint

        n = CONTROL_POINTS[name]
        kto = KinematicTrajectoryOptimization(self.robot.dof, n, SPLINE_ORDER)
        kto.AddDurationCost(DURATION_WEIGHT)
        if name != "brake":
            kto.AddPathLengthCost(PATH_LENGTH_WEIGHT)
        lim = self.robot.limits
        kto.AddPositionBounds(lim.lower, lim.upper)
        kto.AddVelocityBounds(-limits.velocity, limits.velocity)
        kto.AddAccelerationBounds(-limits.acceleration, limits.acceleration)
        kto.AddDurationConstraint(*DURATION_BOUNDS_S)
        kto.AddPathPositionConstraint(q_start, q_start, 0.0)
        zero = np.zeros(self.robot.dof)
        if qd_start is None:
            kto.AddPathVelocityConstraint(zero, zero, 0.0)
        else:
            eye = np.eye(self.robot.dof)
            kto.AddVelocityConstraintAtNormalizedTime(
                Binding[LinearConstraint](LinearConstraint(eye, qd_start, qd_start), kto.qdot()), 0.0)
        if release is None:
            kto.AddPathVelocityConstraint(zero, zero, 1.0)
        for label, T_world_tcp, s in poses:
            self._add_pose(kto, f"tcp {label}", self.arm.tcp, T_world_tcp, np.eye(4), s, POSE_TOL_M, POSE_TOL_RAD)
        if release is not None:
            q_r, qd_r = release
            kto.AddPathPositionConstraint(q_r, q_r, 1.0)
            kto.AddVelocityConstraintAtNormalizedTime(
                Binding[LinearConstraint](LinearConstraint(np.eye(self.robot.dof), qd_r, qd_r), kto.qdot()), 1.0)
        waypoints, s_points = guess
        kto.SetInitialGuess(_initial_guess(kto, waypoints, s_points, duration, qd_end))

        result, iterations = self._run_snopt(kto.prog())
        info = int(result.get_solver_details().info)
        if not result.is_success():
            raise PlanningError(
                f"drake-kto: SNOPT does not solve the {name!r} programme ({_describe(name)}): {snopt_status(info)} "
                f"after {iterations} major iterations ({result.get_solution_result().name}); "
                f"{_violations(result, kto.prog())}",
                kind=FailureKind.SOLVER_FAILURE, status=snopt_status(info), binding=f"{name} programme")
        return Solved(name, kto.ReconstructTrajectory(result), info, iterations,
                      float(result.get_solver_details().solve_time))

    def _add_pose(self, kto: KinematicTrajectoryOptimization, label: str, frame: Frame, T_world_target: np.ndarray,
                  T_frame_point: np.ndarray, s: float, tol_m: float, tol_rad: float) -> None:
        """The pose T_frame_point of ``frame`` at T_world_target within tol_m [m, norm] and tol_rad [rad]
        at s; ``label`` names the constraints in failure messages."""
        from pydrake.math import RotationMatrix
        from pydrake.multibody.inverse_kinematics import OrientationConstraint, PositionConstraint

        arm = self.arm
        p = T_world_target[:3, 3]
        half = tol_m / math.sqrt(3.0)  # a box whose corners lie within tol_m
        position = kto.AddPathPositionConstraint(PositionConstraint(
            arm.plant, arm.plant.world_frame(), p - half, p + half, frame, T_frame_point[:3, 3], arm.context), s)
        position.evaluator().set_description(f"{label} position x, y, z [m] at s={s:.3f}")
        orientation = kto.AddPathPositionConstraint(OrientationConstraint(
            arm.plant, arm.plant.world_frame(), RotationMatrix(T_world_target[:3, :3]), frame,
            RotationMatrix(T_frame_point[:3, :3]), tol_rad, arm.context), s)
        orientation.evaluator().set_description(f"{label} orientation (trace form) at s={s:.3f}")

    def _run_snopt(self, prog: MathematicalProgram) -> tuple[MathematicalProgramResult, int]:
        """Solve with SNOPT under the limits; returns the result and SNOPT's major iterations."""
        from pydrake.solvers import CommonSolverOption, SolverOptions

        with tempfile.TemporaryDirectory(prefix="flipopt-snopt-") as folder:
            print_file = Path(folder) / "snopt.out"
            options = SolverOptions()
            options.SetOption(CommonSolverOption.kPrintFileName, str(print_file))
            for key, value in SNOPT_OPTIONS.items():
                options.SetOption(self.solver.solver_id(), key, value)
            result = self.solver.Solve(prog, None, options)
            text = print_file.read_text(errors="replace") if print_file.exists() else ""
        found = re.findall(r"No\. of major iterations\s+(\d+)", text)
        return result, int(found[-1]) if found else 0


# --- helpers ---------------------------------------------------------------------------------------


def _violations(result: MathematicalProgramResult, prog: MathematicalProgram, tol: float = 1e-6) -> str:
    """The constraints the last iterate violates by more than ``tol`` (the first three, with values)."""
    names = result.GetInfeasibleConstraintNames(prog, tol)
    if not names:
        return f"its last iterate satisfies every constraint within {tol:g}"
    return f"{len(names)} constraint rows violated by more than {tol:g} at its last iterate: " + "; ".join(names[:3])


def _describe(name: str) -> str:
    return {"pick": "start at rest -> above the box -> pick at rest",
            "throw": "pick at rest -> above the box -> the release target's joint state",
            "brake": "release state -> rest"}[name]


def _rest_to_rest_time(q0: np.ndarray, q1: np.ndarray, limits: JointLimits) -> float:
    """Time [s] of the slowest joint's rest-to-rest trapezoidal move q0 -> q1 at the scaled limits."""
    d = np.abs(np.asarray(q1, dtype=float) - np.asarray(q0, dtype=float))
    v, a = limits.velocity, limits.acceleration
    t = np.where(d <= v**2 / a, 2.0 * np.sqrt(d / a), d / v + v / a)
    return max(float(t.max()), 0.05)


def _initial_guess(kto: KinematicTrajectoryOptimization, waypoints: ArrayLike, s_points: Sequence[float] | np.ndarray,
                   duration: float, qd_end: np.ndarray) -> BsplineTrajectory:
    """A B-spline with kto's basis over [0, duration] [s]: control points on the piecewise-linear path
    through ``waypoints`` at their normalised times ``s_points`` (at the Greville abscissae), starting
    at rest and ending with velocity ``qd_end`` [rad/s]."""
    from pydrake.math import BsplineBasis
    from pydrake.trajectories import BsplineTrajectory

    basis = kto.basis()
    k, n = basis.order(), basis.num_basis_functions()
    knots = np.asarray(basis.knots())
    greville = np.array([knots[i + 1:i + k].mean() for i in range(n)])
    waypoints = np.asarray(waypoints, dtype=float)
    points = np.column_stack([np.interp(greville, s_points, waypoints[:, j]) for j in range(waypoints.shape[1])])
    points[1] = points[0]  # r'(0) = 0
    # q'(T) = r'(1) / T with r'(1) = (k - 1) (P[n-1] - P[n-2]) / (knots[n+k-2] - knots[n-1])
    points[-2] = points[-1] - np.asarray(qd_end) * duration * (knots[n + k - 2] - knots[n - 1]) / (k - 1)
    return BsplineTrajectory(BsplineBasis(k, list(knots * duration)), [p.reshape(-1, 1) for p in points])


def _end_state(solved: Solved, *, rest: bool) -> tuple[np.ndarray, np.ndarray]:
    """The final (q [rad], qd [rad/s]) of a programme; with ``rest``, qd is checked to vanish within
    JOIN_TOL and returned as exact zeros."""
    traj, T = solved.trajectory, solved.duration
    q = np.asarray(traj.value(T)).ravel()
    qd = np.asarray(traj.EvalDerivative(T, 1)).ravel()
    if rest:
        if np.abs(qd).max() > JOIN_TOL:
            raise PlanningError(f"drake-kto: the {solved.name!r} programme ends moving at {np.abs(qd).max():.2e} rad/s",
                                kind=FailureKind.SOLVER_FAILURE, status=snopt_status(solved.info),
                                binding=f"{solved.name} programme")
        qd = np.zeros_like(qd)
    return q, qd


def _sample(solved: Solved, phases: Sequence[tuple[str, float, float]], *, rest_end: bool = False,
            start: tuple[np.ndarray, np.ndarray] | None = None) -> list[Segment]:
    """Segments of a solved programme, one per (phase, s_from, s_to): samples at most SAMPLE_STEP_S
    apart, at every B-spline knot (the cubic's jerk steps there) and END_OFFSET_S inside the
    programme's ends, each segment ending where the next starts. ``rest_end`` sets the
    last velocity to zero (checked within JOIN_TOL by :func:`_end_state`);
    ``start`` = (q, qd) snaps the first sample onto the previous programme's end (within JOIN_TOL)."""
    traj, T = solved.trajectory, solved.duration
    knots = np.unique(np.asarray(traj.basis().knots()))
    extra = np.concatenate([knots, [END_OFFSET_S, T - END_OFFSET_S]])
    segments = []
    for phase, s0, s1 in phases:
        t0, t1 = s0 * T, s1 * T
        uniform = sample_times(t0, t1)
        t = np.unique(np.concatenate([uniform, extra[(extra > t0) & (extra < t1)]]))
        t = t[np.concatenate([[True], np.diff(t) > 1e-7])]
        t[-1] = t1
        q = np.array([np.asarray(traj.value(ti)).ravel() for ti in t])
        qd = np.array([np.asarray(traj.EvalDerivative(ti, 1)).ravel() for ti in t])
        qdd = np.array([np.asarray(traj.EvalDerivative(ti, 2)).ravel() for ti in t])
        segments.append(Segment(phase, t - t0, q, qd, qdd))
    if rest_end:
        segments[-1].qd[-1] = 0.0
    if start is not None:
        q0, qd0 = start
        first = segments[0]
        miss = max(np.abs(first.q[0] - q0).max(), np.abs(first.qd[0] - qd0).max())
        if miss > JOIN_TOL:
            raise PlanningError(f"drake-kto: the {solved.name!r} programme starts {miss:.2e} away from the "
                                "previous programme's end", kind=FailureKind.SOLVER_FAILURE,
                                status=snopt_status(solved.info),
                                binding=f"{solved.name} programme")
        first.q[0], first.qd[0] = q0, qd0
    return segments
