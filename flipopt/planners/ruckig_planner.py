"""The ``ruckig`` planner: jerk-limited, time-optimal joint motions between the key configurations
and into the release state, with the Ruckig library (community edition, offline API).

Pipeline (one Ruckig problem per motion, all joint space, all 7 joints synchronised):

- ``approach``: start (at rest) -> above the box (at rest);
- ``descend``: above -> pick, rest to rest between the configurations of the straight vertical line
  from :func:`flipopt.planners.keyposes.key_configurations`, each leg phase-synchronised (a straight
  line in joint space), so the tcp stays close to the vertical line;
- ``grasp``: still at the pick for ``request.grasp_dwell_s``;
- ``lift``: pick -> above, the descent's legs in reverse;
- ``throw``: above (at rest) -> the start of the release window of
  :meth:`flipopt.release.targets.ReleaseTargets.for_request` (its position [rad], velocity [rad/s] and its
  constant acceleration [rad/s^2], so the jerk stays bounded into it), time-optimal, then the window up
  to the release (:mod:`flipopt.release.window`);
  Where the straight line from above to the release programme's run-up start would bring the held box
  within 2 cm of the table, the motion first passes rest to rest through lifted waypoints
  (:func:`flipopt.planners.clearance.clear_waypoints`); where the time-optimal motion would leave the
  position limits or bring the box within 2 cm of the table, it stops at the run-up start first, and
  where the jerk-limited run-up from there does too (its joints' profiles leave the straight run-up the
  release programme kept clear) into the table, ruckig refuses the flip (``LIMIT_EXCEEDED``, "table
  clearance");
- ``brake``: the rest of the release window, then the release programme's brake (40 ms of deceleration
  along the window's end velocity, then a cubic Hermite to rest clear of the box in flight), sampled
  exactly; not jerk-limited. Ruckig's own per-joint brake
  (each joint stopping as fast as its limits allow) let the hand strike the flying box.

Limits given to Ruckig: velocity ``request.velocity_margin`` x published [rad/s], acceleration
``request.acceleration_margin`` x the robot's [rad/s^2], jerk the robot's [rad/s^3] (see
:func:`ruckig_limits` for the one exception at the release speed). Ruckig's community edition does not
enforce position limits: every motion's samples are checked against them here.

Every motion is sampled every :data:`flipopt.segment.SAMPLE_STEP_S` or finer, plus at every switching time of Ruckig's
piecewise-constant-jerk profiles (so that the velocities are the exact derivative of the positions
between samples, and the finite-difference jerk of the samples never exceeds the jerk limit); each
motion's last sample is Ruckig's target state exactly (Ruckig reaches it within ~1e-8).
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from itertools import pairwise
from typing import TYPE_CHECKING

import numpy as np
import ruckig

from flipopt.errors import FailureKind, PlanningError
from flipopt.grasp import Grasp
from flipopt.planners.assembly import assemble, brake_segment, hold
from flipopt.planners.base import Planner, TrajectoryResult, register_planner
from flipopt.planners.clearance import clear_waypoints, lowest_box_height, table_clearance
from flipopt.planners.keyposes import key_configurations
from flipopt.problem import PlanRequest
from flipopt.robot.ik import PoseIK
from flipopt.segment import Segment, sample_times

if TYPE_CHECKING:
    from flipopt.release.targets import ReleaseTargets
    from flipopt.robot.model import RobotModel

logger = logging.getLogger(__name__)
logger.addHandler(logging.NullHandler())

RELEASE_VELOCITY_HEADROOM = 1.001
"""Ruckig's velocity limit of a joint is at least this factor times its release speed |qd_r| [-].

Ruckig rejects (or fails on, through round-off) a target velocity that lies exactly on its velocity
limit, and the release velocity sits on ``velocity_margin`` x the published limit for several joints.
Those joints get ``min(published, RELEASE_VELOCITY_HEADROOM * |qd_r|)`` instead: at most 0.1 % above
the planning margin, never above the published limit.
"""

TARGET_TOL = 1e-6
"""Largest difference between Ruckig's final state and its target before it is snapped to the target
[rad, rad/s, rad/s^2]; Ruckig states ~1e-8."""

MERGE_DT_S = 1e-7
"""Sample times closer than this are merged [s]: the profile changes negligibly (jerk x dt^2 / 2)."""


@dataclass(frozen=True)
class RuckigLimits:
    """The kinematic limits handed to Ruckig, (7,) each.

    Attributes:
        velocity: |qd| limits [rad/s]; acceleration: |qdd| limits [rad/s^2]; jerk: |qddd| limits [rad/s^3].
    """

    velocity: np.ndarray
    acceleration: np.ndarray
    jerk: np.ndarray


def ruckig_limits(robot: RobotModel, request: PlanRequest, release_qd: np.ndarray | None = None) -> RuckigLimits:
    """Ruckig's limits for ``request``: the robot's velocity and acceleration limits scaled by the
    request's margins, and the robot's jerk limits.

    Where a joint's release speed |qd_r| [rad/s] is at (or within round-off above) the scaled velocity
    limit, that joint's velocity limit is raised to ``RELEASE_VELOCITY_HEADROOM * |qd_r|``, capped at the
    published limit: Ruckig cannot reach a target velocity lying exactly on its limit.
    """
    lim = robot.limits
    velocity = lim.velocity * request.velocity_margin
    if release_qd is not None:
        velocity = np.maximum(velocity, np.minimum(lim.velocity, RELEASE_VELOCITY_HEADROOM * np.abs(release_qd)))
    return RuckigLimits(velocity=np.array(velocity, dtype=float),
                        acceleration=np.array(lim.acceleration * request.acceleration_margin, dtype=float),
                        jerk=np.array(lim.jerk, dtype=float))


@register_planner
class RuckigPlanner(Planner):
    """Sequential jerk-limited planner: Ruckig time-optimal motions between the key configurations, into
    the release state and to rest after it (see the module docstring for the phases and limits).

    Args:
        robot: the robot model (default: flipopt's iiwa 14 + WSG-50).

    ``plan_trajectory`` raises :class:`flipopt.errors.UnreachableError` (a key pose out of reach),
    :class:`flipopt.errors.InfeasibleFlipError` (no release within the limits lands the flip), or
    :class:`flipopt.errors.PlanningError` (a Ruckig error, with the result code's name as ``status``, or
    a motion leaving the position limits, with the joint as ``binding``).
    """

    name = "ruckig"

    def __init__(self, robot: RobotModel | None = None, releases: ReleaseTargets | None = None):
        super().__init__(robot, releases)
        self.ik = PoseIK(self.robot)
        self._otg = ruckig.Ruckig(self.robot.dof)

    def plan_trajectory(self, request: PlanRequest, grasp: Grasp) -> TrajectoryResult:
        """The flip's joint trajectory for ``request`` and its ``grasp`` (world frame, joint space [rad])."""
        keys = key_configurations(self.robot, self.ik, grasp, request.start_of(self.robot))
        target = self.releases.for_request(request, grasp, keys.pick)
        assert target.window is not None and target.brake is not None  # the release programme gives both
        window = target.window
        q_in, qd_in = window.start
        limits = ruckig_limits(self.robot, request, qd_in)
        zero = np.zeros(self.robot.dof)
        start = request.start_of(self.robot)

        segments = [self.motion("approach", limits, start, zero, keys.above, zero)]
        segments.append(self._chain("descend", limits, keys.descent))
        segments.append(hold("grasp", keys.pick, request.grasp_dwell_s))
        segments.append(self._chain("lift", limits, keys.descent[::-1]))
        # above -> the release state, through the waypoints that keep the box off the table on the way to
        # the run-up start (rest to rest between them, phase-synchronised: straight lines)
        q_b = q_in - 0.5 * target.run_up_time * qd_in
        vias = clear_waypoints(self.robot, keys.above, q_b, grasp.T_link7_box, request.box,
                               table_height=request.table_height)[:-1]
        if len(vias) > 1:
            segments.append(self._chain("throw", limits, np.array(vias)))
        try:
            direct = self.motion("throw", limits, vias[-1], zero, q_in, qd_in, qdd1=window.qdd)
            low = min(table_clearance(self.robot, q, grasp.T_link7_box, request.box, request.table_height)
                      for q in direct.q)
            if low < 0.0:
                raise PlanningError(f"the direct 'throw' motion brings the box {-low * 1e3:.1f} mm too near the table",
                                    kind=FailureKind.LIMIT_EXCEEDED, binding="table clearance")
            segments.append(direct)
        except PlanningError as direct_failure:
            # the time-optimal motion left the position limits or came too near the table: go to the run-up
            # start at rest, then along the run-up
            segments.append(self.motion("throw", limits, vias[-1], zero, q_b, zero,
                                        synchronization=ruckig.Synchronization.Phase))
            run_up = self.motion("throw", limits, q_b, zero, q_in, qd_in, qdd1=window.qdd)
            low = min(lowest_box_height(self.robot, q, grasp.T_link7_box, request.box, request.table_height)
                      for q in run_up.q)
            if low < 0.0:  # its joints' profiles leave the straight run-up the release programme kept clear
                raise PlanningError(
                    f"ruckig: the jerk-limited run-up from rest to the release window drives the box {-low * 1e3:.1f} "
                    "mm into the table; use ik or opt for this flip", kind=FailureKind.LIMIT_EXCEEDED,
                    quantity="table clearance", binding="table clearance", value=low, limit=0.0) from direct_failure
            segments.append(run_up)
        # the release window (the release at its inner join), then the release programme's brake (along the
        # window's end velocity, then a cubic Hermite to rest clear of the box);
        # Ruckig's own per-joint brake let a finger strike the flying box (docs/planners.md)
        segments += window.segments()
        segments.append(brake_segment(target.brake))
        trajectory = assemble(segments, grasp)

        durations = ", ".join(f"{s.phase} {s.duration:.3f} s" for s in segments)
        notes = (
            f"release target: {target.status} in {target.iterations} it, spin {target.spin:.3f} rad/s, "
            f"largest |qd_r|/published {target.velocity_ratio:.4f}",
            f"durations: {durations}",
            f"ruckig velocity limits [rad/s]: {np.round(limits.velocity, 4).tolist()}",
        )
        logger.debug("ruckig plan: %s", durations)
        # every motion's calculate() returned Working (Ruckig's offline success code); others raised
        return TrajectoryResult(trajectory=trajectory, status=ruckig.Result.Working.name,
                                iterations=target.iterations, notes=notes)

    # --- motions ---------------------------------------------------------------------------------

    def _chain(self, phase: str, limits: RuckigLimits, configurations: np.ndarray) -> Segment:
        """Rest-to-rest, phase-synchronised (straight joint-space) legs through ``configurations``
        (M, 7) [rad], joined into one segment labelled ``phase``."""
        zero = np.zeros(self.robot.dof)
        legs = [self.motion(phase, limits, a, zero, b, zero, synchronization=ruckig.Synchronization.Phase)
                for a, b in pairwise(configurations)]
        t, q, qd, qdd = [legs[0].t], [legs[0].q], [legs[0].qd], [legs[0].qdd]
        offset = legs[0].duration
        for leg in legs[1:]:
            t.append(leg.t[1:] + offset)
            q.append(leg.q[1:])
            qd.append(leg.qd[1:])
            qdd.append(leg.qdd[1:])
            offset += leg.duration
        return Segment(phase, np.concatenate(t), np.vstack(q), np.vstack(qd), np.vstack(qdd))

    def motion(self, phase: str, limits: RuckigLimits, q0: np.ndarray, qd0: np.ndarray,
                q1: np.ndarray | None, qd1: np.ndarray, *, qdd1: np.ndarray | None = None,
                synchronization: ruckig.Synchronization = ruckig.Synchronization.Time) -> Segment:
        """One time-optimal Ruckig motion, as a :class:`Segment` labelled ``phase``.

        From (q0 [rad], qd0 [rad/s], zero acceleration) to (q1 [rad], qd1 [rad/s], acceleration qdd1
        [rad/s^2], default zero) within ``limits``, all joints finishing together (``synchronization``:
        Ruckig's Time, or Phase for a straight joint-space line between rest states). ``q1=None`` uses
        Ruckig's velocity control interface instead: reach qd1 wherever that happens, each joint as fast
        as it can. Samples: at most :data:`flipopt.segment.SAMPLE_STEP_S` apart plus every profile switching time; the
        first and last samples are the start and target states exactly (the last one's position, for the
        velocity interface, is Ruckig's).

        Raises:
            PlanningError: Ruckig rejects the input or fails (``status``: the result code's name), its
                final state misses the target, or a sample leaves the position limits (``binding``: the
                joint).
        """
        dof = self.robot.dof
        q0, qd0, qd1 = (np.asarray(v, dtype=float) for v in (q0, qd0, qd1))
        qdd1 = np.zeros(dof) if qdd1 is None else np.asarray(qdd1, dtype=float)
        inp = ruckig.InputParameter(dof)
        inp.current_position = list(map(float, q0))
        inp.current_velocity = list(map(float, qd0))
        inp.current_acceleration = [0.0] * dof
        inp.target_velocity = list(map(float, qd1))
        inp.target_acceleration = list(map(float, qdd1))
        if q1 is None:
            inp.control_interface = ruckig.ControlInterface.Velocity
            inp.synchronization = ruckig.Synchronization.No
        else:
            inp.target_position = list(map(float, q1))
            inp.synchronization = synchronization
        inp.max_velocity = limits.velocity.tolist()
        inp.max_acceleration = limits.acceleration.tolist()
        inp.max_jerk = limits.jerk.tolist()

        trajectory = ruckig.Trajectory(dof)
        try:
            result = self._otg.calculate(inp, trajectory)
        except ruckig.RuckigError as exc:
            raise PlanningError(f"ruckig rejects the {phase!r} motion: {exc}",
                                kind=FailureKind.SOLVER_FAILURE, status=ruckig.Result.ErrorInvalidInput.name,
                                binding=phase) from exc
        if result not in (ruckig.Result.Working, ruckig.Result.Finished):
            raise PlanningError(f"ruckig fails on the {phase!r} motion with {result.name}",
                                kind=FailureKind.SOLVER_FAILURE, status=result.name, binding=phase)

        t = _sample_times(trajectory)
        states = [trajectory.at_time(float(ti)) for ti in t]
        q = np.array([s[0] for s in states])
        qd = np.array([s[1] for s in states])
        qdd = np.array([s[2] for s in states])
        final = q[-1] if q1 is None else np.asarray(q1, dtype=float)
        miss = max(np.abs(q[-1] - final).max(), np.abs(qd[-1] - qd1).max(), np.abs(qdd[-1] - qdd1).max())
        if miss > TARGET_TOL:
            raise PlanningError(f"ruckig's {phase!r} motion ends {miss:.2e} away from its target",
                                kind=FailureKind.SOLVER_FAILURE, status=result.name, binding=phase)
        q[-1], qd[-1], qdd[-1] = final, qd1, qdd1
        q[0], qd[0], qdd[0] = q0, qd0, 0.0
        self._check_positions(phase, t, q, result.name)
        return Segment(phase, t, q, qd, qdd)

    def _check_positions(self, phase: str, t: np.ndarray, q: np.ndarray, status: str) -> None:
        """Raise PlanningError naming the first joint whose samples leave [lower, upper] [rad]."""
        lim = self.robot.limits
        below, above = q < lim.lower, q > lim.upper
        bad = np.flatnonzero((below | above).any(axis=0))
        if bad.size:
            j = int(bad[0])
            k = int(np.flatnonzero(below[:, j] | above[:, j])[0])
            bound = lim.lower[j] if below[k, j] else lim.upper[j]
            raise PlanningError(
                f"the {phase!r} motion takes {lim.names[j]} to {q[k, j]:.4f} rad at {t[k]:.3f} s, beyond its "
                f"position limit {bound:.4f} rad (Ruckig does not enforce position limits)",
                kind=FailureKind.LIMIT_EXCEEDED, status=status, binding=f"{lim.names[j]} position",
                joint=lim.names[j], quantity="position", value=float(q[k, j]), limit=float(bound))


def _sample_times(trajectory: ruckig.Trajectory) -> np.ndarray:
    """Sample times [s] of a Ruckig trajectory: a uniform grid of at most SAMPLE_STEP_S with both ends,
    plus every joint's profile switching times (brake pre-phase, the seven jerk phases, accel post-phase)."""
    duration = float(trajectory.duration)
    times = [sample_times(0.0, duration)]
    for profile in trajectory.profiles[0]:
        offset = float(profile.brake.duration)
        times.append(np.cumsum(profile.brake.t))
        main = offset + np.cumsum(profile.t)
        times.append(main)
        times.append(main[-1] + np.cumsum(profile.accel.t))
    t = np.unique(np.clip(np.concatenate(times), 0.0, duration))
    keep = np.concatenate(([True], np.diff(t) > MERGE_DT_S))
    t = t[keep]
    t[-1] = duration
    if len(t) >= 2 and t[-1] - t[-2] <= MERGE_DT_S:
        t = np.delete(t, -2)
    return t
