"""The landing window: tilt, direction of turn, W in the tipping plane; FlipSpec."""

from __future__ import annotations

import math

import numpy as np
import pytest

from flipopt.box import Box
from flipopt.errors import InvalidValueError
from flipopt.physics import (
    DEFAULT_AIM,
    BoxState,
    FlipSpec,
    default_spin_axis,
    evaluate_landing,
    resolve_spin_axis,
    rotation_about_axis,
    window_top_for_spin,
)

BOX = Box()
Y = np.array([0.0, 1.0, 0.0])
UPRIGHT = rotation_about_axis(Y, -math.pi / 2)  # box x along +z
TOP = math.atan2(0.08, 0.20)


def _state(tilt: float, spin_y: float, flip: bool = False) -> BoxState:
    base = rotation_about_axis(Y, math.pi) @ UPRIGHT if flip else UPRIGHT
    return BoxState([0, 0, 0.2], rotation_about_axis(Y, tilt) @ base, omega_world=[0.0, spin_y, 0.0])


def test_default_box_spins_about_y_and_its_window_uses_size_z():
    assert default_spin_axis(BOX) == 1
    assert window_top_for_spin(BOX) == pytest.approx(TOP)
    assert window_top_for_spin(BOX, spin_axis=2) == pytest.approx(math.atan2(0.05, 0.20))


def test_spin_about_the_upright_axis_is_refused():
    with pytest.raises(InvalidValueError, match="spin_axis 0 is the upright axis"):
        resolve_spin_axis(BOX, 0)
    with pytest.raises(InvalidValueError, match="0, 1 or 2"):
        resolve_spin_axis(BOX, 3)


@pytest.mark.parametrize("flip", [False, True])
def test_inside_the_window_turning_upright(flip):
    tilt = 0.5 * TOP
    # positive rotation about y tilts +x towards +z... so a box tilted by +tilt turns upright under -y spin
    landing = evaluate_landing(BOX, _state(tilt, -5.0, flip))
    assert landing.tilt == pytest.approx(tilt)
    assert landing.width == pytest.approx(0.08) and landing.height == pytest.approx(0.20)
    assert landing.window == (0.0, pytest.approx(TOP))
    assert landing.tilt_rate == pytest.approx(-5.0)
    assert landing.turning_to_upright and landing.inside
    assert landing.margin == pytest.approx(min(tilt, TOP - tilt))
    assert landing.bottom_sign == (1 if flip else -1)


def test_turning_away_from_upright_is_outside():
    landing = evaluate_landing(BOX, _state(0.5 * TOP, +5.0))
    assert not landing.turning_to_upright and not landing.inside
    assert landing.signed_tilt == pytest.approx(-0.5 * TOP) and landing.margin < 0


@pytest.mark.parametrize("tilt", [1.05 * TOP, 0.8, math.pi / 2 - 0.01])
def test_beyond_the_window_is_outside(tilt):
    landing = evaluate_landing(BOX, _state(tilt, -5.0))
    assert landing.turning_to_upright and not landing.inside
    assert landing.margin == pytest.approx(TOP - tilt)


def test_exactly_upright_moves_away_and_is_outside():
    landing = evaluate_landing(BOX, _state(0.0, -5.0))
    assert landing.tilt == pytest.approx(0.0, abs=1e-12)
    assert landing.tilt_rate == pytest.approx(5.0) and not landing.inside


def test_w_in_a_skewed_tipping_plane_is_the_support_width_along_it():
    # tip about an axis 30 deg from box y: the support extent along the tipping direction mixes y and z
    k = rotation_about_axis([0, 0, 1.0], math.radians(30)) @ Y
    R = rotation_about_axis(k, 0.1) @ UPRIGHT
    landing = evaluate_landing(BOX, BoxState([0, 0, 0.2], R, omega_world=-3.0 * k))
    d = np.cross(landing.tipping_axis_world, R[:, 0])
    expected = 0.05 * abs(d @ R[:, 1]) + 0.08 * abs(d @ R[:, 2])
    assert landing.width == pytest.approx(expected)
    assert 0.05 < landing.width < 0.08 + 0.05
    assert landing.tipping_axis_world == pytest.approx(k)
    assert landing.inside == (0.1 <= math.atan2(expected, 0.2))


def test_other_upright_axis():
    landing = evaluate_landing(BOX, BoxState([0, 0, 0.2], np.eye(3)), upright_axis=2)
    assert landing.tilt == pytest.approx(0.0) and landing.height == pytest.approx(0.08)


def test_flip_spec_named_turns_and_release_tilts():
    assert FlipSpec("quarter").upright_turn == pytest.approx(math.pi / 2)
    assert FlipSpec("half").release_tilt == pytest.approx(0.0)
    assert FlipSpec("three-quarter").release_tilt == pytest.approx(math.pi / 2)
    spec = FlipSpec("three-quarter", aim=DEFAULT_AIM)
    assert spec.rotation(TOP) == pytest.approx(1.5 * math.pi - TOP)  # the paper's 3 pi/2 - theta0
    assert spec.aimed_rotation(TOP) == pytest.approx(1.5 * math.pi - DEFAULT_AIM * TOP)
    assert FlipSpec(2.0).release_tilt == pytest.approx(math.pi - 2.0)
    assert FlipSpec(1.0, aim=1.0).aimed_tilt(TOP) == pytest.approx(TOP)


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"turn": "full"}, "quarter, half, three-quarter"),
        ({"turn": 0.0}, r"\(0, 12.5664\]"),
        ({"turn": float("nan")}, "FlipSpec.turn"),
        ({"aim": 0.0}, r"FlipSpec.aim must lie in \(0, 1\]"),
        ({"aim": 1.2}, "FlipSpec.aim"),
    ],
)
def test_flip_spec_validation(kwargs, match):
    with pytest.raises(InvalidValueError, match=match):
        FlipSpec(**kwargs)


def test_each_flip_aims_at_the_middle_of_its_measured_standing_range_unless_told():
    from flipopt.physics import DEFAULT_AIM, HALF_FLIP_AIM, default_aim

    assert FlipSpec("quarter").aim == DEFAULT_AIM == default_aim(0.5 * math.pi)
    assert FlipSpec("half").aim == HALF_FLIP_AIM == default_aim(math.pi)
    assert FlipSpec(0.3).aim == DEFAULT_AIM and FlipSpec(4.0).aim == HALF_FLIP_AIM
    middle = FlipSpec(0.75 * math.pi).aim
    assert middle == pytest.approx(0.5 * (DEFAULT_AIM + HALF_FLIP_AIM))
    assert FlipSpec("half", 0.8).aim == 0.8


def test_one_default_flip_everywhere():
    """FlipSpec(), a request without a flip, a scenario and a benchmark task all default to the quarter flip."""
    from dataclasses import fields

    from flipopt.bench.tasks import BenchTask
    from flipopt.box import Box, BoxPose
    from flipopt.physics import DEFAULT_TURN
    from flipopt.problem import PlanRequest
    from flipopt.scenario import Scenario

    assert FlipSpec().turn == DEFAULT_TURN == "quarter"
    assert PlanRequest(Box(), BoxPose(0.6, 0.0, 0.0)).flip == FlipSpec()
    for cls in (Scenario, BenchTask):
        assert next(f.default for f in fields(cls) if f.name == "turn") == DEFAULT_TURN, cls.__name__
