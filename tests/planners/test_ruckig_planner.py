"""The ``ruckig`` planner against the planner contract, on seeded random reachable box poses.

Properties checked on every plan: the release sample is the release target (q_r, qd_r); phases come in
order; every sample lies within the velocity and acceleration limits Ruckig was given (the scaled ones,
raised by at most RELEASE_VELOCITY_HEADROOM where the release speed needs it, never above the published
ones), the jerk limits and the position limits; samples are at most 10 ms apart; the tcp stays on the
vertical line while descending and lifting; the arm ends at rest; planning is deterministic.
"""

import math

import numpy as np
import pytest

from flipopt.box import Box, BoxPose
from flipopt.errors import FailureKind, InfeasibleFlipError, PlanningError, SolverStatus, UnreachableError
from flipopt.physics import FlipSpec
from flipopt.planners.base import PHASES, FlipPlan
from flipopt.problem import PlanRequest
from flipopt.planners.registry import get_planner
from flipopt.release.targets import ReleaseTargets
from flipopt.segment import SAMPLE_STEP_S
from flipopt.planners.ruckig_planner import (
    RELEASE_VELOCITY_HEADROOM, RuckigPlanner, ruckig_limits,
)

N_POSES = 8
LIMIT_TOL = 1e-9  # relative, round-off of Ruckig's profiles
JERK_TOL = 1e-6  # relative: finite-difference jerk of the samples over the jerk limit


def random_request(rng: np.random.Generator) -> PlanRequest:
    """A box pose in the reachable ring: radius 0.45-0.75 m, azimuth within +-2 rad, any yaw."""
    radius, azimuth = rng.uniform(0.45, 0.75), rng.uniform(-2.0, 2.0)
    pose = BoxPose(radius * math.cos(azimuth), radius * math.sin(azimuth), rng.uniform(-math.pi, math.pi))
    return PlanRequest(box=Box(), box_pose=pose, flip=FlipSpec("quarter"))


@pytest.fixture(scope="module")
def planner(robot):
    return get_planner("ruckig")(robot)


@pytest.fixture(scope="module")
def requests():
    rng = np.random.default_rng(20261214)
    return [random_request(rng) for _ in range(N_POSES)]


@pytest.fixture(scope="module")
def plans(planner, requests):
    return [planner.plan(request) for request in requests]


def _release_target(planner, plan):
    grasp_samples = [i for i, p in enumerate(plan.trajectory.phase) if p == "grasp"]
    q_pick = plan.trajectory.q[grasp_samples[0]]
    return ReleaseTargets(planner.robot).for_request(plan.request, plan.grasp, q_pick)


def test_registered_under_its_name():
    assert get_planner("ruckig") is RuckigPlanner


def test_plans_every_pose(plans):
    for plan in plans:
        assert isinstance(plan, FlipPlan)
        assert plan.diagnostics.planner == "ruckig"
        assert plan.landing.inside
        assert np.all(np.isfinite(plan.trajectory.q)) and np.all(np.diff(plan.trajectory.t) > 0)


def test_release_sample_is_the_release_target(planner, plans):
    for plan in plans:
        target = _release_target(planner, plan)
        sample = plan.trajectory.release_sample
        np.testing.assert_allclose(sample.q, target.q, atol=1e-6, rtol=0)
        np.testing.assert_allclose(sample.qd, target.qd, atol=1e-6, rtol=0)
        np.testing.assert_allclose(sample.qdd, target.window.qdd, atol=1e-6)  # the release window's
        assert plan.trajectory.phase[plan.trajectory.release_index] == "brake"


def test_phases_in_order(plans):
    for plan in plans:
        order = [p for k, p in enumerate(plan.trajectory.phase) if k == 0 or p != plan.trajectory.phase[k - 1]]
        assert tuple(order) == PHASES


def test_velocity_and_acceleration_within_the_limits_given_to_ruckig(robot, planner, plans):
    lim = robot.limits
    for plan in plans:
        req = plan.request
        given = ruckig_limits(robot, req, _release_target(planner, plan).qd)
        scaled_v = lim.velocity * req.velocity_margin
        assert np.all(given.velocity <= lim.velocity)
        assert np.all(given.velocity <= scaled_v * RELEASE_VELOCITY_HEADROOM * (1 + LIMIT_TOL))
        np.testing.assert_allclose(given.acceleration, lim.acceleration * req.acceleration_margin)
        traj = plan.trajectory
        assert np.all(np.abs(traj.qd) <= given.velocity * (1 + LIMIT_TOL))
        assert np.all(np.abs(traj.qdd) <= given.acceleration * (1 + LIMIT_TOL))


def test_jerk_and_position_limits_hold(robot, plans):
    """Jerk-limited up to the release; the brake is the release programme's (its acceleration steps)."""
    for plan in plans:
        traj = plan.trajectory
        before = np.array([p != "brake" for p in traj.phase[1:]])  # intervals that end before the release
        jerk = np.abs(traj.jerk()) / robot.limits.jerk
        assert jerk[before].max() <= 1 + JERK_TOL
        q = plan.trajectory.q
        assert np.all(q >= robot.limits.lower) and np.all(q <= robot.limits.upper)


def test_sampled_densely_and_consistently(plans):
    for plan in plans:
        assert np.diff(plan.trajectory.t).max() <= SAMPLE_STEP_S + 1e-12
        assert plan.trajectory.velocity_consistency().within(1e-5)


def test_tcp_stays_on_the_vertical_line_while_descending_and_lifting(robot, plans):
    for plan in plans:
        xy_pick = plan.grasp.T_world_tcp_pick[:2, 3]
        for i, phase in enumerate(plan.trajectory.phase):
            if phase in ("descend", "lift"):
                tcp = robot.frame_pose(plan.trajectory.q[i], robot.description.tcp_frame)
                assert np.linalg.norm(tcp[:2, 3] - xy_pick) < 1e-3


def test_brake_ends_at_rest(robot, plans):
    for plan in plans:
        traj = plan.trajectory
        assert traj.phase[-1] == "brake"
        np.testing.assert_allclose(traj.qd[-1], 0.0, atol=1e-9)
        # the brake's deceleration steps to zero there (the last sample carries its value from the left)
        assert np.all(np.abs(traj.qdd[-1]) <= robot.limits.acceleration)


def test_deterministic(planner, requests, plans):
    again = planner.plan(requests[0])
    for name in ("t", "q", "qd", "qdd", "gripper"):
        np.testing.assert_array_equal(getattr(again.trajectory, name), getattr(plans[0].trajectory, name))
    assert again.trajectory.phase == plans[0].trajectory.phase


def test_unreachable_pose_raises(planner):
    request = PlanRequest(box=Box(), box_pose=BoxPose(1.2, 0.0, 0.0), flip=FlipSpec("quarter"))
    with pytest.raises(UnreachableError):
        planner.plan(request)


@pytest.mark.slow
def test_three_quarter_flip_is_infeasible(planner):
    request = PlanRequest(box=Box(), box_pose=BoxPose(0.6, 0.1, 0.3), flip=FlipSpec("three-quarter"))
    with pytest.raises(InfeasibleFlipError):
        planner.plan(request)


def test_ruckig_limits_raise_velocity_only_at_the_release_speed(robot):
    request = PlanRequest(box=Box(), box_pose=BoxPose(0.6, 0.0, 0.0))
    scaled = robot.limits.velocity * request.velocity_margin
    qd_r = np.zeros(7)
    qd_r[2] = -scaled[2]  # on the scaled limit: raised by the headroom
    qd_r[4] = 0.5 * scaled[4]  # well below: unchanged
    given = ruckig_limits(robot, request, qd_r)
    assert given.velocity[2] == pytest.approx(RELEASE_VELOCITY_HEADROOM * scaled[2])
    np.testing.assert_array_equal(np.delete(given.velocity, 2), np.delete(scaled, 2))
    full = PlanRequest(box=Box(), box_pose=BoxPose(0.6, 0.0, 0.0), velocity_margin=1.0)
    assert np.all(ruckig_limits(robot, full, robot.limits.velocity).velocity <= robot.limits.velocity)


def test_motion_errors_are_typed(robot, planner):
    request = PlanRequest(box=Box(), box_pose=BoxPose(0.6, 0.0, 0.0))
    limits = ruckig_limits(robot, request)
    q0, zero = np.zeros(7), np.zeros(7)
    too_fast = zero.copy()
    too_fast[0] = 2.0 * limits.velocity[0]
    with pytest.raises(PlanningError) as rejected:
        planner.motion("throw", limits, q0, zero, q0, too_fast)
    assert rejected.value.status == "ErrorInvalidInput" and rejected.value.solver_status is SolverStatus.INVALID_INPUT
    assert rejected.value.kind is FailureKind.SOLVER_FAILURE
    beyond = q0.copy()
    beyond[3] = robot.limits.upper[3] + 0.2
    with pytest.raises(PlanningError) as outside:
        planner.motion("approach", limits, q0, zero, beyond, zero)
    error = outside.value
    assert error.kind is FailureKind.LIMIT_EXCEEDED
    assert (error.joint, error.quantity) == (robot.limits.names[3], "position")
    assert error.value > error.limit == pytest.approx(robot.limits.upper[3])


def test_motion_reaches_its_target_exactly(robot, planner):
    request = PlanRequest(box=Box(), box_pose=BoxPose(0.6, 0.0, 0.0))
    limits = ruckig_limits(robot, request)
    q0, q1 = np.zeros(7), np.array([0.3, -0.2, 0.4, -0.5, 0.2, 0.3, -0.4])
    qd1 = 0.5 * limits.velocity * np.sign(q1)
    seg = planner.motion("throw", limits, q0, np.zeros(7), q1, qd1)
    np.testing.assert_array_equal(seg.q[-1], q1)
    np.testing.assert_array_equal(seg.qd[-1], qd1)
    assert np.diff(seg.t).max() <= SAMPLE_STEP_S + 1e-12
    assert np.all(np.abs(seg.qd) <= limits.velocity * (1 + LIMIT_TOL))
