"""One phase of a planned motion, sampled: the piece the planners and the release window make and
:func:`flipopt.planners.assembly.assemble` chains into a :class:`flipopt.trajectory.Trajectory`."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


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
