"""Calibrating the release from simulated flips (the residual-physics idea of the paper's reference,
TossingBot): the physics model predicts the first-contact tilt; the simulated cell (fingers opening,
the box leaving them a few milliseconds late) lands it a little differently. The median difference
over a training set of poses is the bias; planning then aims that much lower, so the real first
contact lands where the model aimed. Checked on poses the calibration did not see.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from flipopt.errors import InvalidValueError


@dataclass(frozen=True)
class ReleaseCalibration:
    """The learned correction.

    Attributes:
        tilt_bias_deg: median (simulated - planned) first-contact tilt over the training flips [deg].
        spin_ratio: median (measured / planned) spin at separation [-] (reported, not corrected).
        n_flips: training flips used; planner: the planner calibrated.
    """

    tilt_bias_deg: float
    spin_ratio: float
    n_flips: int
    planner: str

    def corrected(self, spec, window_top_deg: float):
        """``spec`` with its aim lowered by the bias, so the simulated contact lands at ``spec.aim``."""
        from flipopt.physics import FlipSpec

        aim = spec.aim - self.tilt_bias_deg / window_top_deg
        if not 0 < aim <= 1:
            raise InvalidValueError(f"the calibrated aim {aim:.3f} leaves (0, 1]: bias {self.tilt_bias_deg:.2f} deg")
        return FlipSpec(spec.turn, aim)


@dataclass(frozen=True)
class FlipOutcome:
    """One simulated flip for calibration: planned and simulated first-contact tilt [deg], planned and
    measured spin [rad/s], upright."""

    planned_tilt_deg: float
    simulated_tilt_deg: float
    planned_spin: float
    measured_spin: float
    upright: bool


def simulate_outcomes(poses, *, box, spec, planner: str, scene, table_height: float = 0.0) -> list[FlipOutcome]:
    """Plan (for the true pose) and simulate each pose; failures to plan are skipped."""
    from flipopt.errors import FlipoptError
    from flipopt.run import run_flip

    out = []
    for pose in poses:
        try:
            run = run_flip(pose, box=box, planner=planner, flip=spec, perceive=False, scene=scene,
                           table_height=table_height)
        except FlipoptError:
            continue
        rs = run.execution.release_state
        if rs is None or not math.isfinite(run.verdict.first_contact_tilt_deg):
            continue
        out.append(FlipOutcome(run.plan.predicted_landing.tilt_deg, run.verdict.first_contact_tilt_deg,
                               run.plan.spin, float(np.linalg.norm(rs.omega_world)), run.success))
    return out


def calibrate(outcomes: list[FlipOutcome], planner: str) -> ReleaseCalibration:
    """The median biases of ``outcomes``."""
    if not outcomes:
        raise InvalidValueError("calibration needs at least one simulated flip")
    bias = float(np.median([o.simulated_tilt_deg - o.planned_tilt_deg for o in outcomes]))
    ratio = float(np.median([o.measured_spin / o.planned_spin for o in outcomes]))
    return ReleaseCalibration(bias, ratio, len(outcomes), planner)
