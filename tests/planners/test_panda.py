"""All four planners plan the Panda's quarter flip (issue 30), within Franka's published limits.

The Panda with the Franka Hand (robots/panda, from example-robot-data) is a robot flipopt was not shaped on:
joints 4 and 6 have ranges far from symmetric about zero, its hand sits turned -45 deg on the flange, and its
fingers open at 0.05 m/s each (the WSG-50's: 0.42). Every plan here is checked against the planner contract
and, sample by sample, against Franka's published limits as numbers written in this file (not the
description's), and the grasp's joint 7 against the hand's home. A few poses run by default (one release
solve, shared by the planners); more behind ``slow``.
"""

import math

import numpy as np
import pytest

from flipopt.box import Box, BoxPose
from flipopt.grasp import GripperGeometry, plan_grasp
from flipopt.held_box import box_state_at
from flipopt.physics import FlipSpec
from flipopt.planners.base import PlanRequest, check_contract
from flipopt.planners.registry import get_planner
from flipopt.release.brake import (
    COAST_S, FINGER_CHECK_S, SLOW_HAND_COAST_S, finger_check_times, fingers_clear_s, release_coast_s,
)
from flipopt.release.programme import seed_range
from flipopt.release.targets import ReleaseTargets
from flipopt.robot.model import RobotDescription, RobotModel

FRANKA_VELOCITY = (2.175, 2.175, 2.175, 2.175, 2.61, 2.61, 2.61)  # rad/s, Franka's "limits in the joint space"
FRANKA_ACCELERATION = (15.0, 7.5, 10.0, 12.5, 15.0, 20.0, 20.0)  # rad/s^2
FRANKA_JERK = (7500.0, 3750.0, 5000.0, 6250.0, 7500.0, 10000.0, 10000.0)  # rad/s^3
FRANKA_LOWER = (-2.8973, -1.7628, -2.8973, -3.0718, -2.8973, -0.0175, -2.8973)  # rad
FRANKA_UPPER = (2.8973, 1.7628, 2.8973, -0.0698, 2.8973, 3.7525, 2.8973)  # rad
ROUND_OFF = 1e-6
"""The contract's round-off on a limit [-] (flipopt.planners.base.CONTRACT.limit_round_off is the same)."""

PLANNERS = ("ik", "ruckig", "opt", "auto")
POSES = (BoxPose(0.5, 0.0, 0.3), BoxPose(0.45, 0.35, 0.9))
"""Poses whose grasps hold the box alike in the hand (its yaw within 90 deg of the arm's plane, the same
way round): one release solve for all of them."""
SLOW_POSES = (BoxPose(0.45, 0.35, -1.2), BoxPose(0.6, -0.3, 2.5), BoxPose(0.35, -0.55, 0.9),
              BoxPose(-0.3, 0.55, -2.7))


@pytest.fixture(scope="module")
def panda():
    return RobotModel(RobotDescription.load("panda"))


@pytest.fixture(scope="module")
def panda_planners(panda):
    releases = ReleaseTargets(panda)  # one release solve for every planner
    return {name: get_planner(name)(panda, releases) for name in PLANNERS}


def within_franka_limits(plan):
    traj = plan.trajectory
    q, qd, qdd = (np.asarray(a) for a in (traj.q, traj.qd, traj.qdd))
    assert np.all(q >= np.array(FRANKA_LOWER) - ROUND_OFF) and np.all(q <= np.array(FRANKA_UPPER) + ROUND_OFF)
    assert np.all(np.abs(qd) <= np.array(FRANKA_VELOCITY) * (1 + ROUND_OFF))
    assert np.all(np.abs(qdd) <= np.array(FRANKA_ACCELERATION) * (1 + ROUND_OFF))


def jerk_within_franka_limits(plan):
    """Ruckig's motions: jerk-limited up to the release (the brake is the release programme's, its
    acceleration steps), within Franka's published jerk."""
    traj = plan.trajectory
    before = np.array([p != "brake" for p in traj.phase[1:]])  # intervals that end before the release
    jerk = np.abs(traj.jerk()) / np.array(FRANKA_JERK)
    assert jerk[before].max() <= 1 + ROUND_OFF


def plan_and_check(panda, panda_planners, name, pose):
    plan = panda_planners[name].plan(PlanRequest(Box(), pose, flip=FlipSpec("quarter")))
    contract = check_contract(panda, plan.request, plan.grasp, plan.trajectory)
    assert contract.passed, (name, pose, contract.summary())
    within_franka_limits(plan)
    if plan.diagnostics.planner == "ruckig":
        jerk_within_franka_limits(plan)
    return plan


@pytest.mark.parametrize("name", PLANNERS)
@pytest.mark.parametrize("pose", POSES, ids=lambda p: f"{p.x}-{p.y}-{p.yaw}")
def test_every_planner_plans_the_panda_quarter_flip(panda, panda_planners, name, pose):
    plan_and_check(panda, panda_planners, name, pose)


@pytest.mark.slow
@pytest.mark.parametrize("name", PLANNERS)
@pytest.mark.parametrize("pose", SLOW_POSES, ids=lambda p: f"{p.x}-{p.y}-{p.yaw}")
def test_every_planner_plans_the_panda_quarter_flip_at_more_poses(panda, panda_planners, name, pose):
    plan_and_check(panda, panda_planners, name, pose)


@pytest.mark.parametrize("robot_name", ["panda", "iiwa14_wsg50"])
def test_the_grasp_leaves_joint_7_near_its_home_value(robot_name, rng):
    """The closing direction is the one the robot's own tcp has at home: the pick's joint 7 lies within 90 deg
    (and the IK's slack) of the home joint 7 (the Panda's hand is turned -45 deg on its flange: 45 deg at home)."""
    from flipopt.planners.keyposes import key_configurations
    from flipopt.robot.ik import PoseIK

    robot = RobotModel(RobotDescription.load(robot_name))
    ik = PoseIK(robot)
    home = np.array(robot.description.home_q)
    for _ in range(6):
        radius, azimuth, yaw = rng.uniform(0.45, 0.7), rng.uniform(-1.5, 1.5), rng.uniform(-math.pi, math.pi)
        grasp = plan_grasp(Box(), BoxPose(radius * math.cos(azimuth), radius * math.sin(azimuth), yaw), robot)
        pick = key_configurations(robot, ik, grasp, home).pick
        assert abs(pick[6] - home[6]) <= math.pi / 2 + 0.35, (robot_name, radius, azimuth, yaw, pick)


def test_seeds_lie_about_each_joint_s_middle():
    """Seeded release configurations: 0.6 of each range about its middle; for a range symmetric about zero
    exactly 0.6 of its limits (the iiwa's seeds as before)."""
    lower, upper = np.array(FRANKA_LOWER), np.array(FRANKA_UPPER)
    lo, hi = seed_range(lower, upper)
    np.testing.assert_allclose(0.5 * (lo + hi), 0.5 * (lower + upper), atol=1e-15)
    np.testing.assert_allclose(hi - lo, 0.6 * (upper - lower), atol=1e-15)
    assert np.all((lo > lower) & (hi < upper))
    symmetric = np.array([2.96705973, 2.0943951, 3.05432619])
    lo, hi = seed_range(-symmetric, symmetric)
    assert np.array_equal(lo, 0.6 * -symmetric) and np.array_equal(hi, 0.6 * symmetric)


def test_a_slow_hand_s_finger_checks_start_once_its_fingers_can_clear_the_box():
    """The WSG-50's fingers clear a 50 mm box's faces in 14 ms: checked at FINGER_CHECK_S as they always were,
    none sliding. The Franka Hand's need 0.12 s: as many checks, from the first 10 ms after, and before them
    the hand slides along the faces."""
    width = Box().size[1]
    iiwa, panda = (GripperGeometry.of(RobotModel(RobotDescription.load(n))) for n in ("iiwa14_wsg50", "panda"))
    assert fingers_clear_s(iiwa, width) == pytest.approx(0.012 / 0.84)
    assert finger_check_times(iiwa, width) == ((), FINGER_CHECK_S)
    assert fingers_clear_s(panda, width) == pytest.approx(0.12)
    sliding, clear = finger_check_times(panda, width)
    assert len(clear) == len(FINGER_CHECK_S) and clear[0] >= 0.12 and clear[0] - 0.12 <= 0.01 + 1e-9
    assert np.allclose(np.diff(clear), np.diff(FINGER_CHECK_S))
    assert sliding == tuple(t for t in FINGER_CHECK_S if t < clear[0]) and sliding[0] == FINGER_CHECK_S[0]


def test_a_slow_hand_coasts_at_the_release_velocity_before_braking():
    """The WSG-50's brake starts at the release; the Franka Hand's joints first coast SLOW_HAND_COAST_S at
    the release velocity, so that the hand turns with the box while its pads unload."""
    width = Box().size[1]
    iiwa, panda = (RobotModel(RobotDescription.load(n)) for n in ("iiwa14_wsg50", "panda"))
    assert release_coast_s(iiwa, width) == COAST_S == 0.0
    assert release_coast_s(panda, width) == SLOW_HAND_COAST_S > 0


@pytest.mark.parametrize("name", ("ik", "opt"))
def test_the_panda_turns_with_the_box_while_the_pads_unload(panda, panda_planners, name):
    """Over the coast the joints keep the release velocity and the hand turns about the grip axis within 2 %
    of the box's spin (the pads still touching it do not drag it round); after it the brake slows it."""
    plan = plan_and_check(panda, panda_planners, name, POSES[0])
    traj, r = plan.trajectory, plan.release_time
    release = traj.at_time(r)
    start = box_state_at(panda, traj, plan.T_link7_box, r)
    spin = float(np.linalg.norm(start.omega_world))
    axis = start.omega_world / spin
    for dt in np.linspace(0.0, SLOW_HAND_COAST_S, 5)[1:]:
        np.testing.assert_allclose(traj.at_time(r + dt).qd, release.qd, rtol=0, atol=1e-9)
        turning = float(box_state_at(panda, traj, plan.T_link7_box, r + dt).omega_world @ axis)
        assert abs(turning / spin - 1) < 0.02, (name, dt, turning, spin)
    braked = float(box_state_at(panda, traj, plan.T_link7_box, r + SLOW_HAND_COAST_S + 0.02).omega_world @ axis)
    assert braked / spin < 0.98
