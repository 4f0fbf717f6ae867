"""The release calibration: a median bias learned from flips, and the aim corrected by it."""

import math

import pytest

from flipopt.calibration import FlipOutcome, ReleaseCalibration, calibrate
from flipopt.errors import InvalidValueError
from flipopt.physics import FlipSpec


def test_the_median_bias_and_spin_ratio_are_learned():
    outcomes = [FlipOutcome(19.6, 19.6 + b, 3.9, 3.9 * r, True) for b, r in [(0.5, 1.01), (0.7, 0.99), (5.0, 1.0)]]
    cal = calibrate(outcomes, "ik")
    assert cal.tilt_bias_deg == pytest.approx(0.7) and cal.spin_ratio == pytest.approx(1.0) and cal.n_flips == 3


def test_the_corrected_aim_lands_the_biased_contact_on_the_original_aim():
    cal = ReleaseCalibration(tilt_bias_deg=1.09, spin_ratio=1.0, n_flips=10, planner="ik")
    spec = FlipSpec("quarter", aim=0.9)
    corrected = cal.corrected(spec, window_top_deg=21.8)
    assert corrected.turn == "quarter"
    assert corrected.aim * 21.8 + cal.tilt_bias_deg == pytest.approx(0.9 * 21.8)
    with pytest.raises(InvalidValueError, match="calibrated aim"):
        ReleaseCalibration(25.0, 1.0, 1, "ik").corrected(spec, 21.8)
    with pytest.raises(InvalidValueError):
        calibrate([], "ik")


def test_calibrating_on_simulated_flips(robot):
    from flipopt.box import Box, BoxPose
    from flipopt.calibration import simulate_outcomes
    from flipopt.sim.scene import Scene

    with Scene(Box(), robot) as scene:
        outcomes = simulate_outcomes([BoxPose(0.55, 0.1, 0.3), BoxPose(0.6, -0.2, 1.0)], box=Box(),
                                     spec=FlipSpec("quarter"), planner="ruckig", scene=scene)
    cal = calibrate(outcomes, "ruckig")
    assert cal.n_flips == 2 and abs(cal.tilt_bias_deg) < 1.5 and cal.spin_ratio == pytest.approx(1.0, abs=0.02)
    assert all(math.isfinite(o.simulated_tilt_deg) for o in outcomes)
