"""One phase of a planned motion, sampled: the piece the planners and the release window make and
:func:`flipopt.planners.assembly.assemble` chains into a :class:`flipopt.trajectory.Trajectory`."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

SAMPLE_STEP_S = 0.01
"""Largest time between two samples of a planned motion [s]: every planner samples its phases at this
step or finer (:func:`sample_times`), and the planner contract checks it."""


def sample_times(t0: float, t1: float, step_s: float = SAMPLE_STEP_S) -> np.ndarray:
    """Evenly spaced times from ``t0`` to ``t1`` [s], both ends included, at most ``step_s`` [s] apart
    (at least two): the one uniform grid the planners sample a phase on (they add their knots to it)."""
    return np.linspace(t0, t1, max(2, math.ceil((t1 - t0) / step_s) + 1))


@dataclass(frozen=True, eq=False)
class Segment:
    """One phase of the motion: sample times from 0 [s], positions, velocities, accelerations (N, 7)."""

    phase: str
    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray

    @property
    def duration(self) -> float:
        return float(self.t[-1] - self.t[0])
