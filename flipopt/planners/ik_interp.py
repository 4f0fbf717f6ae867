"""The ``ik`` planner: the paper's method (section IV.C.3), IK of each key pose, joint-space paths
between the configurations, a straight run-up to the release and a straight follow-through past it,
each path timed by TOPP-RA under the robot's scaled velocity and acceleration limits.

Phases and their joint-space paths (all configurations [rad], (7,)):

* ``approach``: start -> above, a straight joint line, rest to rest.
* ``descend``: above -> pick through the IK configurations along the tcp's vertical line
  (:func:`flipopt.planners.keyposes.key_configurations`), a cubic spline through them, rest to rest.
* ``grasp``: at rest at the pick for ``request.grasp_dwell_s``.
* ``lift``: the descent path reversed, rest to rest.
* ``throw``: above -> run-up start ``q_b = q_in - 0.5 * run_up_time * qd_in`` (straight lines, rest to
  rest, through lifted waypoints where a single line would bring the box within 2 cm of the table:
  :func:`flipopt.planners.clearance.clear_waypoints`),
  then the straight line ``q(s) = q_b + s * u`` with ``u = qd_in / |qd_in|`` (so ``s`` is arc length in
  joint space [rad] and a path speed ``sd = |qd_in|`` [rad/s] maps exactly to ``qd_in``) from rest to
  the release window's start ``(q_in, qd_in)``, then the window up to the release.
* ``brake``: the rest of the release window, if it lasts past the release
  (:class:`flipopt.release.window.ReleaseWindow`: one constant joint acceleration that carries the box
  as close to its free flight as the limits allow, the last 10 ms before the release), then the release
  programme's brake
  (:class:`flipopt.release.programme.Brake`), sampled exactly: the joints slow along the window's end
  velocity for 40 ms while the fingers open, then a cubic Hermite brings them to rest at a configuration
  the programme chose clear of the flying and falling box. The release is the first sample of this
  phase.

On the run-up line the path speed is capped at ``|qd_in|``: the joints reach the window's start
velocity and hold it there (the paper's follow-through: the release velocity is held near its peak
instead of being passed through while slowing down).

Timing: TOPP-RA (seidel solver) with ``JointVelocityConstraint`` and ``JointAccelerationConstraint``
at ``robot.limits`` scaled by ``request.velocity_margin`` / ``request.acceleration_margin`` and shrunk
by :data:`TOPPRA_SHRINK` (the release velocity itself is never shrunk: it is the target). The output
is TOPP-RA's constant-path-acceleration parametrisation (``ParametrizeConstAccel``): positions and
velocities are exactly ``p(s(t))`` and ``p'(s) sd(t)``, and its samples stay within the limits given
to TOPP-RA (its default spline output, a cubic spline through a profile whose acceleration jumps,
overshoots the limits near the switches: docs/notebook/experiments.md). The price is that
accelerations step at the switches (TOPP-RA is not jerk limited): samples are taken every
<= :data:`flipopt.segment.SAMPLE_STEP_S`, at every TOPP-RA grid time, and :data:`KNOT_OFFSET_S` either side of it, so
that the velocity-consistency residual stays far below 1e-3 rad/s (at a grid time the acceleration is
the mean of the two sides).
"""

from __future__ import annotations

import logging
import math
import sys
from dataclasses import dataclass
from itertools import pairwise
from types import ModuleType
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike

from flipopt.errors import FailureKind, InvalidValueError, PlanningError
from flipopt.grasp import Grasp
from flipopt.planners.assembly import assemble, brake_segment, hold
from flipopt.planners.base import Planner, TrajectoryResult, register_planner
from flipopt.planners.clearance import clear_waypoints
from flipopt.planners.keyposes import key_configurations
from flipopt.problem import PlanRequest
from flipopt.robot.ik import PoseIK
from flipopt.robot.limits import JointLimits
from flipopt.runtime.deferred import defer_import
from flipopt.segment import Segment, sample_times

if TYPE_CHECKING:
    from toppra import SplineInterpolator
    from toppra.interpolator import AbstractGeometricPath

    from flipopt.release.targets import ReleaseTargets
    from flipopt.robot.model import RobotModel

logger = logging.getLogger(__name__)


def import_toppra() -> ModuleType:
    """TOPP-RA, with the ``matplotlib.pyplot`` it imports for its plots (never made here) deferred to first
    use (:mod:`flipopt.runtime.deferred`)."""
    if "toppra" not in sys.modules:
        defer_import("matplotlib.pyplot")
    import toppra

    return toppra

KNOT_OFFSET_S = 1e-4
"""Extra samples this far either side of each TOPP-RA grid time [s], where the acceleration may step."""

TOPPRA_SHRINK = (0.995, 0.98, 0.95)
"""Factors on the scaled limits given to TOPP-RA, tried in turn until every sample of the segment
lies within the scaled limits (the first has always sufficed in the tests)."""

GRID_STEP_RAD = 0.01
"""TOPP-RA grid spacing along a path [rad of joint-space arc length], within :data:`GRID_POINTS`."""

GRID_POINTS = (20, 80)
"""Fewest and most TOPP-RA grid points of one path."""

MIN_PATH_LENGTH_RAD = 1e-9
"""Paths shorter than this [rad] are skipped (the arm is already there)."""

RELEASE_TOL = 1e-6
"""Largest allowed difference [rad, rad/s] of the throw's last sample from (q_r, qd_r) before it is
snapped exactly onto the target."""

LIMIT_CHECK_TOL = 1e-9
"""Relative slack when checking samples against the scaled limits (round-off only)."""


@dataclass(frozen=True)
class _LinePath:
    """A straight joint-space path ``p(s) = q0 + s * u`` for ``s`` in [0, length] [rad], ``u`` a unit
    vector (so ``p'(s) = u`` and ``p''(s) = 0``); TOPP-RA's geometric-path contract ``path(s, order)``."""

    q0: np.ndarray
    u: np.ndarray
    length: float

    @property
    def dof(self) -> int:
        return int(self.q0.shape[0])

    @property
    def path_interval(self) -> np.ndarray:
        return np.array([0.0, self.length])

    def __call__(self, s: ArrayLike, order: int = 0) -> np.ndarray:
        s_arr = np.asarray(s, dtype=float)
        flat = np.atleast_1d(s_arr)[:, None]
        if order == 0:
            out = self.q0 + flat * self.u
        elif order == 1:
            out = np.broadcast_to(self.u, (flat.shape[0], self.dof)).copy()
        elif order == 2:
            out = np.zeros((flat.shape[0], self.dof))
        else:
            raise InvalidValueError(f"line path: derivative order {order} is not defined; use 0, 1 or 2")
        return out[0] if s_arr.ndim == 0 else out


def _line(q_from: np.ndarray, q_to: np.ndarray) -> _LinePath:
    delta = np.asarray(q_to, dtype=float) - np.asarray(q_from, dtype=float)
    length = float(np.linalg.norm(delta))
    u = delta / length if length > 0 else np.zeros_like(delta)
    return _LinePath(np.asarray(q_from, dtype=float), u, length)


def _spline(waypoints: np.ndarray) -> _LinePath | SplineInterpolator:
    """A cubic spline through ``waypoints`` (M, 7), parametrised by cumulative joint-space chord length [rad]."""
    ta = import_toppra()

    chord = np.linalg.norm(np.diff(waypoints, axis=0), axis=1)
    keep = np.concatenate([[True], chord > MIN_PATH_LENGTH_RAD])
    waypoints = waypoints[keep]
    ss = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(waypoints, axis=0), axis=1))])
    if len(ss) == 2:
        return _line(waypoints[0], waypoints[1])
    return ta.SplineInterpolator(ss, waypoints)


def _path_length(path: _LinePath | SplineInterpolator) -> float:
    interval = path.path_interval
    return float(interval[1] - interval[0])


@dataclass(frozen=True)
class SegmentTiming:
    """How one path was timed: phase, TOPP-RA return code, duration [s], shrink factor used, grid points."""

    phase: str
    status: str
    duration_s: float
    shrink: float
    grid_points: int


@register_planner
class IKInterpolationPlanner(Planner):
    """The paper's IK planner: key configurations by placo IK, joint-space interpolation, a straight
    run-up and follow-through through the release (:mod:`flipopt.release.programme`), every path
    timed by TOPP-RA.

    Args:
        robot: the robot model (default: flipopt's iiwa 14 + WSG-50).

    Raises (from :meth:`plan_trajectory`):
        UnreachableError: a key pose has no IK solution within the joint limits.
        InfeasibleFlipError: no release within the limits lands the flip.
        PlanningError: TOPP-RA cannot time a path (its return code in ``status``), or the timed
            samples leave the scaled limits even with the smallest shrink factor.
    """

    name = "ik"

    def __init__(self, robot: RobotModel | None = None, releases: ReleaseTargets | None = None):
        super().__init__(robot, releases)
        import_toppra()  # with the planner, not in its first plan: see docs/planners.md

        self.ik = PoseIK(self.robot)
        self.last_timings: tuple[SegmentTiming, ...] = ()
        """Per timed path, how TOPP-RA did on the last plan (for debugging)."""

    # ----- the plan ---------------------------------------------------------------------------------

    def plan_trajectory(self, request: PlanRequest, grasp: Grasp) -> TrajectoryResult:
        """The motion for ``request``: key configurations by IK, the release target, the six phases
        timed by TOPP-RA, assembled with the gripper command (release at the start of ``brake``).

        The result's ``iterations`` are the release programme's IPOPT iterations (the only iterative
        solver with a count; TOPP-RA is a fixed two-pass sweep); ``notes`` give the release speed and
        the TOPP-RA shrink factors used. A path of zero length (e.g. the start already above the box)
        is skipped, so its phase has no samples.
        """
        keys = key_configurations(self.robot, self.ik, grasp, request.start_of(self.robot))
        target = self.releases.for_request(request, grasp, keys.pick)
        limits = self.robot.limits.scaled(request.velocity_margin, request.acceleration_margin)
        timings: list[SegmentTiming] = []

        def timed(phase: str, path: _LinePath | SplineInterpolator, *, sd_start: float = 0.0, sd_end: float = 0.0,
                  velocity_cap: np.ndarray | None = None) -> list[Segment]:
            if _path_length(path) < MIN_PATH_LENGTH_RAD:
                return []
            segment, timing = time_path(path, limits, phase, sd_start=sd_start, sd_end=sd_end,
                                        velocity_cap=velocity_cap)
            timings.append(timing)
            return [segment]

        assert target.window is not None and target.brake is not None  # the release programme gives both
        q_in, qd_in = target.window.start
        speed = float(np.linalg.norm(qd_in))
        if not speed > 0:
            raise PlanningError("ik: the release window starts at zero joint velocity: nothing to throw",
                                kind=FailureKind.SOLVER_FAILURE, status=target.status, binding="release target")
        run_up = 0.5 * target.run_up_time * qd_in
        q_b = q_in - run_up
        # on the run-up line the path speed is capped at |qd_in|
        moving = np.abs(qd_in) > 1e-12
        cap = np.where(moving, np.abs(qd_in), limits.velocity)

        descent = _spline(keys.descent)
        ascent = _spline(keys.descent[::-1])
        segments: list[Segment] = []
        segments += timed("approach", _line(request.start_of(self.robot), keys.above))
        segments += timed("descend", descent)
        segments.append(hold("grasp", keys.pick, request.grasp_dwell_s))
        segments += timed("lift", ascent)
        # above the box -> run-up start: straight lines through waypoints that keep the box off the table
        transfer = clear_waypoints(self.robot, keys.above, q_b, grasp.T_link7_box, request.box,
                                   table_height=request.table_height)
        for a, b in pairwise(transfer):
            segments += timed("throw", _line(a, b))
        run_up_line = _LinePath(q_b, qd_in / speed, float(np.linalg.norm(run_up)))
        throw = timed("throw", run_up_line, sd_end=speed, velocity_cap=cap)
        segments += [_snap_end(throw[0], q_in, qd_in)]
        # the release window (the release at its inner join), then the release programme's brake (along the
        # window's end velocity, then a cubic Hermite to rest clear of the box)
        segments += target.window.segments()
        segments.append(brake_segment(target.brake))

        trajectory = assemble(segments, grasp)
        self.last_timings = tuple(timings)
        shrink = max(t.shrink for t in timings) if timings else 1.0
        smallest = min(t.shrink for t in timings) if timings else 1.0
        notes = (
            f"release: |qd_r| {float(np.linalg.norm(target.qd)):.4f} rad/s, run-up {target.run_up_time:.4f} s, "
            "velocity ratio "
            f"{target.velocity_ratio:.4f} of the published limits",
            f"TOPP-RA (seidel, constant path acceleration) on {len(timings)} paths, limit shrink "
            f"{smallest:.3f}-{shrink:.3f}",
        )
        logger.debug("ik: %s", "; ".join(f"{t.phase} {t.duration_s:.3f} s" for t in timings))
        return TrajectoryResult(trajectory, status="ok", iterations=target.iterations, notes=notes)



# ----- timing one path ---------------------------------------------------------------------------


def time_path(path: _LinePath | SplineInterpolator, limits: JointLimits, phase: str, *, sd_start: float = 0.0,
              sd_end: float = 0.0, velocity_cap: np.ndarray | None = None) -> tuple[Segment, SegmentTiming]:
    """Time-optimal timing of ``path`` (TOPP-RA's ``path(s, order)`` contract, ``s`` [rad]) under
    ``limits`` (already scaled by the planning margins), sampled densely.

    Args:
        path: the geometric path; joint velocity is ``path(s, 1) * sd``.
        limits: velocity [rad/s] and acceleration [rad/s^2] limits the samples must respect.
        phase: the label of the segment.
        sd_start, sd_end: path speed at the ends [rad/s of arc length per s]; 0 is rest.
        velocity_cap: per-joint |qd| bound [rad/s] used instead of the shrunk velocity limits (not
            shrunk: on the throw line it is |qd_r|, which the end must reach exactly).

    Returns:
        The :class:`Segment` (times from 0 [s]; q, qd, qdd (N, 7)) and its :class:`SegmentTiming`.

    Raises:
        PlanningError: TOPP-RA cannot parametrise the path (status: its return code), or the samples
            exceed ``limits`` for every factor of :data:`TOPPRA_SHRINK`.
    """
    import_toppra()
    import toppra.algorithm as algo
    import toppra.constraint as constraint

    length = _path_length(path)
    n_grid = int(np.clip(math.ceil(length / GRID_STEP_RAD) + 1, *GRID_POINTS))
    gridpoints = np.linspace(path.path_interval[0], path.path_interval[1], n_grid)
    worst = ""
    status = ""
    for shrink in TOPPRA_SHRINK:
        vlim = shrink * limits.velocity if velocity_cap is None else np.minimum(velocity_cap, limits.velocity)
        alim = shrink * limits.acceleration
        instance = algo.TOPPRA(
            [constraint.JointVelocityConstraint(vlim), constraint.JointAccelerationConstraint(alim)],
            path, gridpoints=gridpoints, solver_wrapper="seidel", parametrizer="ParametrizeConstAccel",
        )
        trajectory = instance.compute_trajectory(sd_start, sd_end)
        status = str(instance.problem_data.return_code.name)
        if trajectory is None:
            raise PlanningError(
                f"ik: TOPP-RA cannot time the {phase!r} path ({length:.4f} rad long, path speed "
                f"{sd_start:.4g} -> {sd_end:.4g} rad/s) within the scaled limits: {status}",
                kind=FailureKind.SOLVER_FAILURE, status=status, binding=f"{phase} timing",
            )
        segment = _sample(trajectory, phase)
        excess = _limit_excess(segment, limits)
        if excess is None:
            return segment, SegmentTiming(phase, status, segment.duration, shrink, n_grid)
        worst = excess
    raise PlanningError(
        f"ik: the TOPP-RA timing of {phase!r} leaves the scaled limits even with shrink {TOPPRA_SHRINK[-1]}: {worst}",
        kind=FailureKind.SOLVER_FAILURE, status=status, binding=f"{phase} limits",
    )


def _sample(trajectory: AbstractGeometricPath, phase: str) -> Segment:
    """Samples of a TOPP-RA ``ParametrizeConstAccel`` trajectory: every <= SAMPLE_STEP_S, at its grid
    times and KNOT_OFFSET_S either side of them; at a grid time the acceleration is the mean of the
    constant path accelerations on either side."""
    duration = float(trajectory.duration)
    # the grid times of the parametrisation (toppra 0.6.10 keeps them in ``_ts``; pinned in pyproject)
    knots = np.asarray(trajectory._ts, dtype=float)
    uniform = sample_times(0.0, duration)
    near = np.concatenate([knots - KNOT_OFFSET_S, knots + KNOT_OFFSET_S])
    times = np.unique(np.concatenate([uniform, knots, near[(near > 0.0) & (near < duration)]]))
    times = times[(times >= 0.0) & (times <= duration)]
    times = times[np.concatenate([[True], np.diff(times) > 1e-7])]
    times[-1] = duration
    q = trajectory.eval(times)
    qd = trajectory.evald(times)
    qdd = trajectory.evaldd(times)
    # evaldd takes the piece on the right of a grid time: average both sides there
    inner = knots[1:-1]
    idx = np.minimum(np.searchsorted(times, inner), len(times) - 1)
    idx = idx[times[idx] == inner]  # grid times kept exactly (not merged into a nearby sample)
    if len(idx):
        left = trajectory.evaldd(np.maximum(times[idx] - 1e-9, 0.0))
        qdd[idx] = 0.5 * (qdd[idx] + left)
    q, qd, qdd = (np.atleast_2d(a) for a in (q, qd, qdd))
    return Segment(phase, times, q, qd, qdd)


def _limit_excess(segment: Segment, limits: JointLimits) -> str | None:
    """None if every sample's |qd| and |qdd| lie within ``limits``; else the worst excess, described."""
    for quantity, values, bound, unit in (
        ("velocity", segment.qd, limits.velocity, "rad/s"),
        ("acceleration", segment.qdd, limits.acceleration, "rad/s^2"),
    ):
        ratio = np.abs(values) / bound
        k, j = np.unravel_index(np.argmax(ratio), ratio.shape)
        if ratio[k, j] > 1.0 + LIMIT_CHECK_TOL:
            return (f"joint {j + 1} {quantity} {values[k, j]:.6g} {unit} vs {bound[j]:.6g} {unit} "
                    f"({ratio[k, j]:.4f} of the scaled limit) at t = {segment.t[k]:.4f} s")
    return None


def _snap_end(segment: Segment, q_r: np.ndarray, qd_r: np.ndarray) -> Segment:
    """The throw segment with its last sample exactly (q_r, qd_r), after checking that TOPP-RA reached
    them within :data:`RELEASE_TOL`."""
    gap_q = float(np.abs(segment.q[-1] - q_r).max())
    gap_qd = float(np.abs(segment.qd[-1] - qd_r).max())
    if gap_q > RELEASE_TOL or gap_qd > RELEASE_TOL:
        raise PlanningError(
            f"ik: the timed run-up ends {gap_q:.2e} rad / {gap_qd:.2e} rad/s away from the release target",
            kind=FailureKind.SOLVER_FAILURE, status="release_missed", binding="release state",
        )
    q, qd = segment.q.copy(), segment.qd.copy()
    q[-1], qd[-1] = q_r, qd_r
    return Segment(segment.phase, segment.t, q, qd, segment.qdd)


__all__ = ["IKInterpolationPlanner", "SegmentTiming", "time_path"]
