"""Every planner against the same contract, on 20 seeded random reachable box poses.

Checked here directly (not through verify_plan): limits at every sample, velocities the derivative of
positions, the pick pose reached, the launch state reached (the box's release state from forward
kinematics, spin about the grip axis, horizontal speed cancelled) and the landing predicted by an
independent flight simulation inside the window; time increasing, no NaN, phases in order, rest at
the end.
"""

import math

import numpy as np
import pytest

from flipopt.box import Box, BoxPose
from flipopt.errors import GraspError, InfeasibleFlipError, PlanningError, UnreachableError
from flipopt.physics import BoxState, FlipSpec, evaluate_landing, simulate_flight
from flipopt.planners.base import PHASES, PlanRequest, available_planners, get_planner
from flipopt.release.condition import MAX_HORIZONTAL_SPEED_M_S
from flipopt.robot.ik import pose_error

PLANNERS = ["opt", "ik", "ruckig", "auto"]
N_POSES = 20


def random_poses(n=N_POSES, seed=7):
    rng = np.random.default_rng(seed)
    radius = rng.uniform(0.45, 0.78, n)
    azimuth = rng.uniform(-2.0, 2.0, n)
    yaw = rng.uniform(-math.pi, math.pi, n)
    return [BoxPose(r * math.cos(a), r * math.sin(a), w) for r, a, w in zip(radius, azimuth, yaw)]


@pytest.fixture(scope="module", params=PLANNERS)
def plans(request, robot):
    planner = get_planner(request.param)(robot)
    return request.param, [planner.plan(PlanRequest(Box(), pose)) for pose in random_poses()]


def test_registry_lists_every_planner():
    assert set(PLANNERS) <= set(available_planners())


def test_every_sample_within_the_published_limits(plans, robot):
    name, flips = plans
    for plan in flips:
        report = plan.trajectory.limits_report(robot.limits)
        for quantity in ("position", "velocity", "acceleration"):
            assert report.ratios(quantity).max() <= 1.0 + 1e-9, (name, quantity, str(report))
        # and within the planning margin for velocity (room for a controller)
        assert report.ratios("velocity").max() <= plan.request.velocity_margin * (1 + 2e-3), name


def test_time_increases_no_nan_velocities_are_derivatives(plans):
    name, flips = plans
    for plan in flips:
        traj = plan.trajectory
        assert np.all(np.diff(traj.t) > 0) and np.all(np.isfinite(traj.as_table()))
        assert np.diff(traj.t).max() <= 0.0100001, name
        assert traj.velocity_consistency().max_error_rad_s < 1e-3, name


def test_phases_in_order_rest_at_both_ends_gripper_opens_at_release(plans):
    name, flips = plans
    for plan in flips:
        traj = plan.trajectory
        order = [p for i, p in enumerate(traj.phase) if i == 0 or traj.phase[i - 1] != p]
        assert tuple(order) == PHASES, name
        assert np.allclose(traj.qd[0], 0) and np.allclose(traj.qd[-1], 0, atol=1e-6)
        assert np.allclose(traj.q[0], plan.request.start)
        i = traj.release_index
        assert traj.gripper[i] == pytest.approx(plan.grasp.gap_open)
        assert traj.gripper[i - 1] == pytest.approx(plan.grasp.gap_closed)


def test_the_pick_pose_is_reached(plans, robot):
    name, flips = plans
    for plan in flips:
        traj = plan.trajectory
        for i in [k for k, p in enumerate(traj.phase) if p == "grasp"]:
            dp, dr = pose_error(robot.frame_pose(traj.q[i], "tcp"), plan.grasp.T_world_tcp_pick)
            assert dp <= 1e-3 and dr <= math.radians(1.0), (name, dp, dr)
            assert np.allclose(traj.qd[i], 0, atol=1e-9)


def test_the_launch_state_is_reached_and_lands_in_the_window(plans, robot):
    name, flips = plans
    for plan in flips:
        s = plan.trajectory.release_sample
        T_box = robot.frame_pose(s.q, "iiwa_link_7") @ plan.grasp.T_link7_box
        v7, w = robot.frame_velocity(s.q, s.qd, "iiwa_link_7")
        v = v7 + np.cross(w, T_box[:3, 3] - robot.frame_pose(s.q, "iiwa_link_7")[:3, 3])
        assert np.allclose(T_box[:3, 3], plan.release.position, atol=1e-9)
        assert np.allclose(v, plan.release.velocity, atol=1e-9)
        assert np.allclose(w, plan.release.angular_velocity, atol=1e-9)
        # spin about the grip axis, which is horizontal; the horizontal speed cancelled
        n = T_box[:3, plan.grasp.grip_axis]
        assert np.linalg.norm(np.cross(w, n)) < 1e-4 * np.linalg.norm(w) and abs(n[2]) < 1e-4
        assert np.abs(v[:2]).max() <= MAX_HORIZONTAL_SPEED_M_S + 1e-4
        flight = simulate_flight(plan.request.box, BoxState(T_box[:3, 3], T_box[:3, :3], v, w))
        landing = evaluate_landing(plan.request.box, flight.contact_state)
        assert landing.inside and landing.turning_to_upright, name
        assert math.degrees(landing.tilt) == pytest.approx(plan.predicted_landing.tilt_deg, abs=1e-6)
        aim = plan.request.flip.aimed_tilt(landing.window_top)
        assert landing.tilt == pytest.approx(aim, abs=math.radians(1.0)), name


def test_auto_records_which_planner_produced_the_plan(plans):
    name, flips = plans
    if name == "auto":
        assert all(p.diagnostics.notes[0].startswith("auto: ik produced") for p in flips)


# --- error paths ---------------------------------------------------------------------------------


@pytest.mark.parametrize("name", PLANNERS)
def test_unreachable_pose_says_where_and_why(robot, name):
    with pytest.raises(UnreachableError, match=r"1\.300 m from the base axis") as info:
        get_planner(name)(robot).plan(PlanRequest(Box(), BoxPose(1.3, 0.0, 0.0)))
    assert info.value.binding == "reach"


def test_box_too_wide_for_the_gripper(robot):
    with pytest.raises(GraspError, match=r"too wide for the gripper.*at most 0\.090 m"):
        get_planner("ik")(robot).plan(PlanRequest(Box(size=(0.20, 0.12, 0.12)), BoxPose(0.55, 0.0, 0.0)))


@pytest.mark.parametrize("turn", ["three-quarter", 5.0])
def test_infeasible_flip_names_the_binding_limits_and_the_largest_rotation(robot, turn):
    with pytest.raises(InfeasibleFlipError) as info:
        get_planner("auto")(robot).plan(PlanRequest(Box(), BoxPose(0.55, 0.0, 0.0), flip=FlipSpec(turn)))
    message = str(info.value)
    assert "largest rotation" in message and "binding: " in message and "velocity" in message
    assert "within reach" in message and "--flip" in message


@pytest.mark.parametrize("name", ["ik", "ruckig", "opt"])
def test_every_planner_plans_the_half_flip_within_the_limits_and_the_window(robot, name):
    """The half flip through the same contract: within the limits at every sample, the release (from
    forward kinematics) landing the other end of the box inside the window in an independent flight."""
    planner = get_planner(name)(robot)
    planned = 0
    for pose in random_poses(3, seed=11):
        try:
            plan = planner.plan(PlanRequest(Box(), pose, flip=FlipSpec("half")))
        except PlanningError as exc:
            # Ruckig does not enforce position limits: where its jerk-limited run-up needs more room than
            # the release programme left, it says which joint and limit (ik and opt must plan every pose)
            assert name == "ruckig" and "beyond its position limit" in str(exc), (name, str(exc))
            continue
        planned += 1
        report = plan.trajectory.limits_report(robot.limits)
        for quantity in ("position", "velocity", "acceleration"):
            assert report.ratios(quantity).max() <= 1.0 + 1e-9, (name, quantity)
        state = plan.box_state
        assert np.all(np.abs(state.velocity[:2]) <= MAX_HORIZONTAL_SPEED_M_S + 1e-4), name
        landing = evaluate_landing(plan.request.box, simulate_flight(plan.request.box, state).contact_state)
        assert landing.inside, name
        # half a turn: the box leaves the hand with its long axis near vertical and lands on the end
        # that was on top at release
        u = plan.request.box.longest_axis
        assert abs(state.R_world_box[2, u]) >= math.cos(math.radians(21.0)), name
        top_end = 1 if state.R_world_box[2, u] > 0 else -1
        assert landing.bottom_sign == top_end, name
    assert planned == 3 or name == "ruckig", name
