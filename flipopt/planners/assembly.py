"""Assembling planned segments into one :class:`flipopt.trajectory.Trajectory` with the gripper command.

Gripper command (gap between the fingers [m]): open for ``approach`` and ``descend``; closing linearly
from open to the grasp gap over ``grasp``; closed for ``lift`` and ``throw``; open from the release
instant on (``brake``).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from flipopt.errors import FailureKind, PlanningError
from flipopt.grasp import Grasp
from flipopt.segment import SAMPLE_STEP_S, Segment, sample_times
from flipopt.trajectory import Trajectory

if TYPE_CHECKING:
    from flipopt.release.brake import Brake


def hold(phase: str, q: np.ndarray, duration: float, dt: float = SAMPLE_STEP_S) -> Segment:
    """The arm at rest at ``q`` for ``duration`` [s], sampled every ``dt`` [s] or finer."""
    t = sample_times(0.0, duration, dt)
    n = len(t)
    zeros = np.zeros((n, q.shape[0]))
    return Segment(phase, t, np.tile(q, (n, 1)), zeros, zeros.copy())


def brake_segment(brake: Brake, dt: float = SAMPLE_STEP_S) -> Segment:
    """The release programme's brake (:class:`flipopt.release.brake.Brake`: a coast at the release
    velocity, a straight-line deceleration, then a cubic Hermite to rest) sampled exactly, every ``dt`` [s] or
    finer and at the end of the coast and of the line brake (where the acceleration steps), as the ``brake``
    phase (its first sample is the release)."""
    t = np.unique(np.concatenate([sample_times(0.0, brake.total_s, dt), [brake.coast_s, brake.coast_s + brake.line_s]]))
    q, qd, qdd = brake.state(t)
    return Segment("brake", t, q, qd, qdd)


def assemble(segments: list[Segment], grasp: Grasp, *, join_tol: float = 1e-6) -> Trajectory:
    """Chain the segments in time (each starts where the previous ends: positions and velocities must
    agree within ``join_tol``), set the gripper command by phase, and mark the release at the start of
    the first ``brake`` segment.

    Raises:
        PlanningError: segments do not join, or there is no ``brake`` segment.
    """
    ts, qs, qds, qdds, phases = [], [], [], [], []
    offset = 0.0
    release_time = None
    for k, seg in enumerate(segments):
        first = 0
        if k > 0:
            prev = segments[k - 1]
            gap_q = np.abs(prev.q[-1] - seg.q[0]).max()
            gap_qd = np.abs(prev.qd[-1] - seg.qd[0]).max()
            if gap_q > join_tol or gap_qd > join_tol:
                raise PlanningError(
                    f"segment {seg.phase!r} starts {gap_q:.2e} rad / {gap_qd:.2e} rad/s away from where "
                    f"{prev.phase!r} ends", kind=FailureKind.CONTRACT_VIOLATION, binding="trajectory continuity",
                    quantity="continuity", value=float(max(gap_q, gap_qd)), limit=join_tol)
            first = 1  # the shared sample belongs to the earlier segment
        if seg.phase == "brake" and release_time is None:
            release_time = offset
        ts.append(seg.t[first:] - seg.t[0] + offset)
        qs.append(seg.q[first:])
        qds.append(seg.qd[first:])
        qdds.append(seg.qdd[first:])
        phases += [seg.phase] * (len(seg.t) - first)
        offset += seg.duration
    if release_time is None:
        raise PlanningError("no 'brake' segment: where does the release happen?", kind=FailureKind.CONTRACT_VIOLATION,
                            binding="trajectory phases", quantity="phases")
    t = np.concatenate(ts)
    gripper = np.array([_gap(p, grasp) for p in phases])
    grasp_idx = [i for i, p in enumerate(phases) if p == "grasp"]
    if grasp_idx:
        t0, t1 = t[grasp_idx[0]], t[grasp_idx[-1]]
        for i in grasp_idx:
            s = 0.0 if t1 <= t0 else (t[i] - t0) / (t1 - t0)
            gripper[i] = (1 - s) * grasp.gap_open + s * grasp.gap_closed
    # the release sample (first of brake was dropped as shared): it carries the open command
    release_index = int(np.searchsorted(t, release_time - 1e-12))
    phases[release_index] = "brake"
    gripper[release_index] = grasp.gap_open
    return Trajectory(t=t, q=np.vstack(qs), qd=np.vstack(qds), qdd=np.vstack(qdds), gripper=gripper,
                      phase=tuple(phases), release_time=float(t[release_index]))


def _gap(phase: str, grasp: Grasp) -> float:
    return grasp.gap_closed if phase in ("lift", "throw") else grasp.gap_open
