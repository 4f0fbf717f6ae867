"""A flip to a place: the target's checks, the rest point against the flight model, every planner landing
at the target, and the refusals that name the reachable region (issue 14)."""

import math

import numpy as np
import pytest

from flipopt.box import Box, BoxPose
from flipopt.errors import InvalidValueError, TargetOutOfReachError
from flipopt.physics import BoxState, FlipSpec, simulate_flight
from flipopt.physics.edge_impact import rest_point
from flipopt.placement import TABLE_HALF_SIZE_M, as_target, check_target
from flipopt.planners.base import CONTRACT, check_contract
from flipopt.problem import PlanRequest
from flipopt.planners.registry import get_planner

POSE = BoxPose(0.6, 0.1, 0.3)
TARGET = (0.5, 0.3)
"""0.22 m from the pick, towards the base and to the left: the release moves in and turns."""


@pytest.mark.parametrize("bad", [(0.5,), (0.5, math.nan), "here", (0.1, 0.2, 0.3), (math.inf, 0.0)])
def test_a_target_is_two_finite_numbers(bad):
    with pytest.raises(InvalidValueError, match="land_at"):
        as_target(bad)
    with pytest.raises(InvalidValueError, match="land_at"):
        PlanRequest(Box(), POSE, land_at=bad)


@pytest.mark.parametrize("target, reason", [
    ((TABLE_HALF_SIZE_M[0] - 0.01, 0.0), "off the table"),
    ((0.05, -0.1), "on the robot"),
    ((0.65, 0.1 + 0.65 * 0.0), "the box's start pose"),
])
def test_targets_where_the_box_cannot_stand_are_refused_by_name(target, reason):
    with pytest.raises(TargetOutOfReachError) as info:
        check_target(target, Box(), POSE)
    error = info.value
    assert error.reason == reason and error.binding == reason
    assert error.target_xy == target
    assert error.value is not None and error.limit is not None
    assert reason.split()[-1].strip("'s") in str(error) or reason in str(error)


def test_a_target_outside_the_start_footprint_passes():
    check_target((0.6, 0.2), Box(), POSE)  # 0.1 m across the box's 50 mm side


@pytest.fixture(scope="module")
def ik_plan(robot):
    return get_planner("ik")(robot).plan(PlanRequest(Box(), POSE, land_at=TARGET))


def test_the_rest_point_of_a_release_agrees_with_the_flight_model(robot, ik_plan, releases):
    # the release programme's symbolic rest point (ReleaseTarget.rest_xy) against the full flight
    # simulation's contact moved by rest_offset (flipopt.physics.edge_impact.rest_point)
    grasp = ik_plan.grasp
    target = releases.for_request(ik_plan.request, grasp, np.zeros(7))
    T = robot.frame_pose(target.q, robot.description.link7_frame) @ grasp.T_link7_box
    state = BoxState(T[:3, 3], T[:3, :3], target.centre_velocity, target.omega)
    numeric = rest_point(Box(), simulate_flight(Box(), state).contact_state, grasp.grip_axis)
    np.testing.assert_allclose(target.rest_xy, numeric, atol=1e-4)
    np.testing.assert_allclose(target.rest_xy, TARGET, atol=REST_STEP_M)


REST_STEP_M = 1e-3  # the release is solved at the target's radius rounded to 1 mm


@pytest.mark.parametrize("planner", ["ik", "ruckig", "opt"])
def test_every_planner_lands_the_box_at_the_target(robot, planner):
    plan = get_planner(planner)(robot).plan(PlanRequest(Box(), POSE, land_at=TARGET))
    rest = plan.predicted_landing.rest_xy
    assert rest is not None
    assert math.dist(rest, TARGET) <= CONTRACT.land_at_m
    assert math.dist(plan.predicted_landing.xy, TARGET) > 0.02  # it lands off the target and pivots onto it


def test_the_contract_refuses_a_plan_that_comes_to_rest_elsewhere(robot, ik_plan):
    moved = PlanRequest(Box(), POSE, land_at=(TARGET[0] + 0.01, TARGET[1]))
    report = check_contract(robot, moved, ik_plan.grasp, ik_plan.trajectory)
    clause = report["landing point"]
    assert not clause.passed and clause.value == pytest.approx(0.01, abs=2e-3)
    assert check_contract(robot, ik_plan.request, ik_plan.grasp, ik_plan.trajectory)["landing point"].passed


def test_without_a_target_the_plan_still_predicts_where_the_box_rests(robot):
    plan = get_planner("ik")(robot).plan(PlanRequest(Box(), POSE))
    rest = plan.predicted_landing.rest_xy
    # the quarter flip's box pivots 36 mm from its first contact onto its end face
    assert math.dist(rest, plan.predicted_landing.xy) == pytest.approx(0.036, abs=1e-3)


def test_a_target_beyond_the_throws_reach_names_the_reachable_band(robot):
    with pytest.raises(TargetOutOfReachError) as info:
        get_planner("ik")(robot).plan(PlanRequest(Box(), POSE, land_at=(0.95, 0.1)))
    error = info.value
    assert error.reason == "beyond the throw's reach"
    lo, hi = error.reachable_radius_m
    assert 0.25 < lo < 0.4 and 0.75 < hi < 0.9  # measured 0.31-0.835 m
    assert error.value == pytest.approx(math.hypot(0.95, 0.1)) and error.limit == hi
    assert f"{lo:.3f}-{hi:.3f} m" in str(error)


def test_a_target_behind_the_robot_is_beyond_joint_1s_range(robot, ik_plan, releases):
    from dataclasses import replace

    refused, reached = [], []
    for azimuth in np.radians(np.arange(-180.0, 180.0, 2.0)):
        request = replace(ik_plan.request, land_at=(0.55 * math.cos(azimuth), 0.55 * math.sin(azimuth)))
        try:
            target = releases.for_request(request, ik_plan.grasp, np.zeros(7))
        except TargetOutOfReachError as error:
            assert error.reason == "joint 1's range"
            refused.append((azimuth, error.reachable_azimuth_rad))
            continue
        reached.append(azimuth)
        turned = math.atan2(target.rest_xy[1], target.rest_xy[0]) - azimuth
        assert math.remainder(turned, 2 * math.pi) == pytest.approx(0.0, abs=1e-9)
    assert refused and len(reached) > 150  # joint 1 turns +-170 deg less the throw's own swing
    for azimuth, (lo, hi) in refused:
        assert hi - lo < 2 * math.pi
        assert not any(lo <= azimuth + 2 * math.pi * k <= hi for k in (-1, 0, 1))


def test_auto_passes_a_refused_target_on_at_once(robot):
    with pytest.raises(TargetOutOfReachError, match="on the robot"):
        get_planner("auto")(robot).plan(PlanRequest(Box(), POSE, land_at=(0.05, 0.0)))


def test_flip_json_keeps_the_target_and_the_point_at_rest(tmp_path, ik_plan):
    from flipopt.io.flipfile import read_flip

    ik_plan.write(tmp_path)
    _, record = read_flip(tmp_path)
    assert record.land_at == TARGET
    np.testing.assert_allclose(record.predicted_landing.rest_xy, ik_plan.predicted_landing.rest_xy)


@pytest.mark.slow
def test_a_simulated_flip_to_a_place_stands_near_the_target():
    from flipopt.run import run_flip

    run = run_flip(POSE, planner="auto", land_at=(0.45, -0.1), noise_sigma=0.001)
    assert run.success
    assert run.landing_error_m < 0.02
    assert run.sim_record()["landing_error_m"] == pytest.approx(run.landing_error_m)


def test_flipspec_is_untouched_by_a_target():
    assert PlanRequest(Box(), POSE, land_at=TARGET).flip == FlipSpec("quarter")
