"""The box's track after the release, as an engine records it (PyBullet's executor, MuJoCo's landing)
and the judge reads it, and when the box on it is at rest."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

REST_SPEED_M_S = 5e-3
"""The box is at rest below this centre speed [m/s] (and :data:`REST_SPIN_RAD_S`)."""

REST_SPIN_RAD_S = 0.05
"""The box is at rest below this angular speed [rad/s] (and :data:`REST_SPEED_M_S`)."""


@dataclass(frozen=True, eq=False)
class BoxTrack:
    """The box after the release: times [s] (trajectory time), states, and table contact per sample."""

    t: np.ndarray
    states: tuple
    on_table: np.ndarray
    touching_robot: np.ndarray
