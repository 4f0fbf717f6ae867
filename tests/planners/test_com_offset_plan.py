"""Planning a box whose centre of mass is off its centre: the launch condition's geometry per landing end,
and ``ik`` and ``opt`` plans that pass the contract (the full flight simulation lands them at the aimed
tilt of the window they land in) on the heavy end, whose window is the wider."""

from __future__ import annotations

import math

import numpy as np
import pytest

import flipopt
from flipopt.box import Box, BoxPose
from flipopt.physics import FlipSpec, simulate_flight
from flipopt.release.condition import LANDING_ENDS, LaunchGeometry

SIZE, MASS = (0.20, 0.05, 0.08), 0.2
HEAVY = Box(SIZE, MASS, com_offset=(-0.02, 0.0, -0.01))  # heavy towards box -x (its upright axis)


def test_the_ends_differ_by_where_the_centre_of_mass_lies_and_the_wider_is_tried_first():
    spec = FlipSpec("quarter")
    geometry = LaunchGeometry.of(HEAVY, spec, np.eye(4), spin_axis=1)
    uniform = LaunchGeometry.of(Box(SIZE, MASS), spec, np.eye(4), spin_axis=1)
    assert uniform.end_values is None and uniform.end_tiers() == (LANDING_ENDS,)
    assert uniform.at_end(-1) == uniform.at_end(1) == (uniform.aim_tilt, uniform.contact_height)
    tilts = {end: geometry.at_end(end)[0] for end in LANDING_ENDS}
    windows = sorted(t / spec.aim for t in tilts.values())
    # 50 / 80 mm from edge and face to the centre of mass on the heavy end; 30 / 120 mm on the light one
    assert windows == pytest.approx([math.atan2(0.03, 0.12), math.atan2(0.05, 0.08)])
    wide = max(tilts, key=lambda e: tilts[e])
    assert geometry.end_tiers() == ((wide,), (-wide,))
    along_grip = LaunchGeometry.of(Box(SIZE, MASS, com_offset=(0.0, 0.01, 0.0)), spec, np.eye(4), spin_axis=1)
    assert along_grip.end_tiers() == (LANDING_ENDS,)  # both ends alike: solved together, the cheaper kept
    aim, height = geometry.at_end(wide)
    assert height == pytest.approx(0.08 * math.cos(aim) + 0.05 * math.sin(aim))  # the centre of mass's
    blend = geometry.at_end(0.0)  # a symbolic end's blend, half-way
    assert blend[0] == pytest.approx(0.5 * (tilts[1] + tilts[-1]))


@pytest.mark.parametrize("planner", ["ik", "opt"])
def test_a_plan_lands_the_heavy_end_at_the_aim_of_its_window(planner):
    plan = flipopt.plan_flip(BoxPose(0.6, 0.1, 0.3), box=HEAVY, planner=planner)  # the contract checked it
    landing = plan.predicted_landing
    assert landing.window_deg[1] == pytest.approx(math.degrees(math.atan2(0.05, 0.08)), abs=1e-6)
    assert landing.tilt_deg == pytest.approx(0.9 * landing.window_deg[1], abs=0.05)
    state = plan.box_state
    assert np.abs(state.com_velocity(HEAVY)[:2]).max() <= 0.0105  # the centre of mass's speed is cancelled
    contact = simulate_flight(HEAVY, state).contact_state
    assert contact.R_world_box[2, 0] > 0.8  # box +x points up: the heavy -x end lands


def test_an_offset_along_the_grip_axis_is_planned_the_fingers_clear_of_the_box_it_shifts():
    """With the centre of mass 5 mm along the grip axis the box's slab between the fingers sits 5 mm off
    the flying centre of mass (the brake's finger clearance takes it: a clearance widened by the offset
    instead left no release at all), and the spin axis is no longer principal: the plan's full flight
    still lands within the contract's aim."""
    box = Box(SIZE, MASS, com_offset=(0.02, 0.005, 0.01))
    plan = flipopt.plan_flip(BoxPose(0.6, 0.1, 0.3), box=box, planner="ik")
    landing = plan.predicted_landing
    assert landing.tilt_deg == pytest.approx(0.9 * landing.window_deg[1], abs=0.2)


@pytest.mark.parametrize("planner", ["ik", "opt"])
def test_a_flip_to_a_place_of_a_box_heavy_at_one_end_comes_to_rest_at_the_target(planner):
    """The launch condition flies the centre of mass; the point at rest is the centre's (its offset from
    the centre of mass at the contact, and the heavy end's tilt past the shape's atan(W/H), taken in)."""
    box = Box(SIZE, MASS, com_offset=(0.025, 0.0, 0.0))
    plan = flipopt.plan_flip(BoxPose(0.6, 0.1, 0.3), box=box, planner=planner, land_at=(0.55, 0.3))
    assert np.hypot(*(plan.predicted_landing.rest_xy - np.array([0.55, 0.3]))) < 2e-3
