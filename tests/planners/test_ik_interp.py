"""The ``ik`` planner (IK key poses + joint-space paths timed by TOPP-RA) against the planner contract
and its own promises: exact release state, phases in order, scaled limits at every sample, a held
release velocity (follow-through), rest at the end, determinism and typed errors."""

from __future__ import annotations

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
from flipopt.planners.ik_interp import _line, time_path
N_POSES = 8
REL_TOL = 1e-9  # round-off only


def _random_requests(n: int, seed: int) -> list[PlanRequest]:
    rng = np.random.default_rng(seed)
    requests = []
    for _ in range(n):
        radius, azimuth = rng.uniform(0.45, 0.75), rng.uniform(-2.0, 2.0)
        pose = BoxPose(radius * math.cos(azimuth), radius * math.sin(azimuth), rng.uniform(-math.pi, math.pi))
        requests.append(PlanRequest(Box(), pose, FlipSpec("quarter")))
    return requests


@pytest.fixture(scope="module")
def planner(robot):
    return get_planner("ik")(robot)


@pytest.fixture(scope="module")
def plans(planner) -> list[tuple[PlanRequest, FlipPlan]]:
    return [(request, planner.plan(request)) for request in _random_requests(N_POSES, seed=7)]


def _target(robot, request, plan):
    traj = plan.trajectory
    q_pick = traj.q[traj.phase.index("grasp")]
    return ReleaseTargets(robot).for_request(request, plan.grasp, q_pick)


def _indices(traj, phase):
    return [i for i, p in enumerate(traj.phase) if p == phase]


def test_registered_and_returns_checked_plans(plans):
    assert len(plans) == N_POSES
    for _, plan in plans:
        assert isinstance(plan, FlipPlan)  # verify_plan passed: limits, consistency, pick, landing
        assert plan.diagnostics.planner == "ik"
        assert plan.diagnostics.status == "ok"
        assert plan.landing.inside
        assert plan.diagnostics.residuals["velocity_consistency_rad_s"] < 1e-5


def test_release_sample_is_the_target(robot, plans):
    for request, plan in plans:
        target = _target(robot, request, plan)
        sample = plan.trajectory.release_sample
        np.testing.assert_allclose(sample.q, target.q, rtol=0, atol=1e-6)
        np.testing.assert_allclose(sample.qd, target.qd, rtol=0, atol=1e-6)
        assert sample.phase == "brake"


def test_phases_in_order(plans):
    for _, plan in plans:
        assert tuple(span[0] for span in plan.trajectory.phase_spans()) == PHASES


def test_every_sample_within_scaled_limits(robot, plans):
    for request, plan in plans:
        traj, lim = plan.trajectory, robot.limits
        vmax = request.velocity_margin * lim.velocity
        amax = request.acceleration_margin * lim.acceleration
        assert np.all(np.isfinite(traj.q)) and np.all(np.isfinite(traj.qd)) and np.all(np.isfinite(traj.qdd))
        assert np.all(np.abs(traj.qd) <= vmax * (1 + REL_TOL))
        assert np.all(np.abs(traj.qdd) <= amax * (1 + REL_TOL))
        assert np.all(traj.q >= lim.lower) and np.all(traj.q <= lim.upper)


def test_dense_sampling_and_rest_at_the_ends(plans, robot):
    for request, plan in plans:
        traj = plan.trajectory
        assert np.diff(traj.t).max() <= SAMPLE_STEP_S + 1e-12
        np.testing.assert_allclose(traj.q[0], request.start_of(robot), rtol=0, atol=1e-12)
        assert np.abs(traj.qd[0]).max() == 0.0
        assert np.abs(traj.qd[-1]).max() < 1e-9  # the brake phase ends at rest
        for phase in ("approach", "descend", "lift"):
            last = _indices(traj, phase)[-1]
            assert np.abs(traj.qd[last]).max() < 1e-9, phase
        assert np.abs(traj.qd[_indices(traj, "grasp")]).max() == 0.0


def test_the_run_up_reaches_the_release_window_which_keeps_one_acceleration_then_the_brake(robot, plans):
    for request, plan in plans:
        traj = plan.trajectory
        target = _target(robot, request, plan)
        window = target.window
        q_in, qd_in = window.start
        speed = np.linalg.norm(qd_in)
        k = traj.release_index
        assert traj.phase[k - 1] == "throw"
        np.testing.assert_allclose(traj.q[k], target.q, rtol=0, atol=1e-9)
        np.testing.assert_allclose(traj.qd[k], target.qd, rtol=0, atol=1e-9)
        # the window: one acceleration from BEFORE_S before the release to AFTER_S after it
        t_rel = traj.release_time
        inside = (traj.t >= t_rel - window.before_s - 1e-9) & (traj.t <= t_rel + window.after_s + 1e-9)
        dt = traj.t[inside] - t_rel
        np.testing.assert_allclose(traj.qd[inside], target.qd + np.outer(dt, window.qdd), rtol=0, atol=1e-9)
        # the brake is the release programme's: it ends at rest where the programme chose
        np.testing.assert_allclose(traj.q[-1], target.brake.q_rest, rtol=0, atol=1e-9)
        np.testing.assert_allclose(traj.qd[-1], 0.0, atol=1e-9)
        # on the straight run-up to the window the joint speed peaks at its end
        first = int(np.flatnonzero(inside)[0])
        np.testing.assert_allclose(traj.q[first], q_in, rtol=0, atol=1e-9)
        speeds = np.linalg.norm(traj.qd, axis=1)
        rel = traj.q - q_in
        off_line = np.linalg.norm(rel - np.outer(rel @ (qd_in / speed), qd_in / speed), axis=1)
        on_line = off_line < 1e-9
        start = first
        while start > 0 and on_line[start - 1]:
            start -= 1
        assert traj.t[first] - traj.t[start] > 0.05  # a run-up, not just the window's first sample
        assert speeds[start:first + 1].max() <= speed * (1 + 1e-7)  # TOPP-RA round-off
        # after the window, slowed along its end velocity's line for the line brake
        _, qd_out = window.end
        t_out = t_rel + window.after_s
        line = (traj.t >= t_out - 1e-9) & (traj.t <= t_out + target.brake.coast_s + target.brake.line_s)
        unit = qd_out / np.linalg.norm(qd_out)
        np.testing.assert_allclose(traj.qd[line] - np.outer(traj.qd[line] @ unit, unit), 0.0, atol=1e-9)
        assert np.all(np.diff(speeds[line]) <= 1e-12)


def test_descent_follows_the_vertical_line(robot, plans):
    for _, plan in plans:
        traj = plan.trajectory
        pick_xy = plan.grasp.T_world_tcp_pick[:2, 3]
        for phase in ("descend", "lift"):
            for i in _indices(traj, phase):
                tcp = robot.frame_pose(traj.q[i], robot.description.tcp_frame)
                assert np.linalg.norm(tcp[:2, 3] - pick_xy) < 1e-3, phase


def test_deterministic(planner, plans):
    request, first = plans[0]
    second = planner.plan(request)
    for field in ("t", "q", "qd", "qdd", "gripper"):
        np.testing.assert_array_equal(getattr(first.trajectory, field), getattr(second.trajectory, field))
    assert first.trajectory.phase == second.trajectory.phase


def test_unreachable_pose_raises(planner):
    with pytest.raises(UnreachableError):
        planner.plan(PlanRequest(Box(), BoxPose(1.2, 0.0, 0.0), FlipSpec("quarter")))


@pytest.mark.slow
def test_three_quarter_flip_is_infeasible(planner):
    with pytest.raises(InfeasibleFlipError):
        planner.plan(PlanRequest(Box(), BoxPose(0.6, 0.0, 0.0), FlipSpec("three-quarter")))


def test_toppra_failure_is_a_planning_error_with_status(robot):
    limits = robot.limits.scaled(0.9, 0.9)
    path = _line(np.zeros(7), np.full(7, 0.1))
    with pytest.raises(PlanningError) as info:
        time_path(path, limits, "throw", sd_end=100.0)  # far beyond every velocity limit
    assert info.value.status and info.value.status != "Ok"
    assert info.value.kind is FailureKind.SOLVER_FAILURE and info.value.solver_status is not SolverStatus.SOLVED
    assert info.value.binding == "throw timing"
