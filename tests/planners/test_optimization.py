"""The ``opt`` planner's own promises: the follow-through held into the release, the release programme's
brake after it (along the release line, then to rest), and, for every planner that brakes so, the hand
out of the flying box from the moment the fingers have opened to the box's first contact."""

from __future__ import annotations

import math

import numpy as np
import pytest

from flipopt.box import Box, BoxPose
from flipopt.grasp import SQUEEZE_M, GripperGeometry
from flipopt.physics import FlipSpec, simulate_flight
from flipopt.planners.base import FlipPlan
from flipopt.problem import PlanRequest
from flipopt.planners.registry import get_planner
from flipopt.planners.optimization import BRAKE_MIN_S, DURATION_BOUNDS_S
from flipopt.release.window import AFTER_S, BEFORE_S
from flipopt.release.brake import BRAKE_TIME_S, COAST_S, LINE_BRAKE_S

POSES = (BoxPose(0.55, 0.0, 0.0), BoxPose(0.5, 0.3, 2.2), BoxPose(0.62, -0.2, -0.9))
OPENED_S = 0.03
"""From this long after the release the fingers are clear of the box's faces (they open at 0.42 m/s)."""


@pytest.fixture(scope="module")
def plans(robot) -> dict[str, list[FlipPlan]]:
    return {name: [get_planner(name)(robot).plan(PlanRequest(Box(), pose, FlipSpec("quarter"))) for pose in POSES]
            for name in ("opt", "ik")}


def test_opt_keeps_one_acceleration_through_the_release_window_then_brakes_along_it(plans):
    for plan in plans["opt"]:
        traj = plan.trajectory
        k, t_rel = traj.release_index, traj.release_time
        qd0, qdd = traj.qd[k], traj.qdd[k]
        speed = float(np.linalg.norm(qd0))
        window = (traj.t >= t_rel - BEFORE_S - 1e-9) & (traj.t <= t_rel + AFTER_S + 1e-9)
        assert window.sum() >= 2  # the window's start and the release at least
        dt = traj.t[window] - t_rel
        np.testing.assert_allclose(traj.qd[window], qd0 + np.outer(dt, qdd), atol=1e-6 * speed)
        start = int(np.flatnonzero(window)[-1])
        qd1 = traj.qd[start]
        line = (traj.t >= traj.t[start]) & (traj.t <= traj.t[start] + LINE_BRAKE_S)
        qd_line = traj.qd[line]
        # parallel to the window's end velocity and slowing
        along = qd_line @ (qd1 / np.linalg.norm(qd1))
        np.testing.assert_allclose(qd_line, np.outer(along, qd1 / np.linalg.norm(qd1)), atol=1e-7 * speed)
        assert np.all(np.diff(along) <= 1e-9)
        assert traj.phase[-1] == "brake"
        np.testing.assert_allclose(traj.qd[-1], 0.0, atol=1e-9)


def test_opt_phase_durations_are_free_within_their_bounds(plans):
    """Each phase's duration is a variable within DURATION_BOUNDS_S (an argument-order slip once bounded them
    below by 1 s instead): the 0.1 m descent and lift take well under a second at 0.9 of the limits."""
    for plan in plans["opt"]:
        spans = plan.trajectory.phase_spans()
        durations = {name: end - before for (name, _, end), (_, _, before) in zip(spans[1:], spans[:-1], strict=True)}
        durations[spans[0][0]] = spans[0][2] - spans[0][1]
        for name in ("approach", "descend", "lift"):
            assert DURATION_BOUNDS_S[0] - 1e-9 <= durations[name] <= DURATION_BOUNDS_S[1] + 1e-9, name
        assert durations["descend"] < 0.6 and durations["lift"] < 0.6, durations


def test_opt_brake_is_free_down_to_its_own_least_duration(plans):
    """``opt`` minimises the time and checks its own brake's clearance, so its Hermite may be shorter than the
    release programme's 1 s (``ik`` keeps that): it lies within [BRAKE_MIN_S, BRAKE_TIME_S[1]] and, the
    duration being in the cost, under 1 s, which makes the whole motion shorter than ``ik``'s."""
    for opt, ik in zip(plans["opt"], plans["ik"], strict=True):
        traj = opt.trajectory
        brake = traj.t[-1] - traj.release_time - AFTER_S - COAST_S - LINE_BRAKE_S
        assert BRAKE_MIN_S - 1e-6 <= brake <= BRAKE_TIME_S[1] + 1e-6
        assert brake < BRAKE_TIME_S[0]
        ik_brake = ik.trajectory.t[-1] - ik.trajectory.release_time - AFTER_S - COAST_S - LINE_BRAKE_S
        assert ik_brake >= BRAKE_TIME_S[0] - 1e-6
        assert traj.duration < ik.trajectory.duration


def _outside_box(box: Box, state, point: np.ndarray) -> float:
    """Distance of ``point`` from the box's surface, negative inside (approximate inside: the deepest
    face distance) [m]."""
    local = state.R_world_box.T @ (point - state.position)
    excess = np.abs(local) - box.half_extents
    outside = np.linalg.norm(np.maximum(excess, 0.0))
    return float(outside if outside > 0 else excess.max())


@pytest.mark.parametrize("planner", ["opt", "ik"])
def test_the_hand_stays_out_of_the_flying_box(robot, plans, planner):
    gripper = GripperGeometry.of(robot)
    for plan in plans[planner]:
        box = plan.request.box
        flight = simulate_flight(box, plan.box_state)
        traj = plan.trajectory
        width = float(box.size[plan.grasp.grip_axis])
        times = np.linspace(OPENED_S, flight.contact_time, 40)
        samples = traj.at_times(traj.release_time + times)
        worst = math.inf
        for t, q in zip(times, np.asarray(samples.q), strict=True):
            state = flight.state_at(float(t))
            T_tcp = robot.frame_pose(q, robot.description.tcp_frame)
            p, R = T_tcp[:3, 3], T_tcp[:3, :3]
            p7 = robot.frame_pose(q, robot.description.link7_frame)[:3, 3]
            half_gap = 0.5 * min(gripper.stroke, width - SQUEEZE_M + 2 * gripper.finger_speed * t)
            points = [p7, p - gripper.palm_behind_tcp * R[:, 2]]  # the tcp lies between the pads, inside the box
            for y in (half_gap, -half_gap):
                for z in (-gripper.palm_behind_tcp, 0.0, gripper.fingertip_beyond_tcp):
                    points.append(p + R @ np.array([0.0, y, z]))
            worst = min(worst, *(_outside_box(box, state, point) for point in points))
        assert worst > 0.0, f"{planner}: the hand is {-worst * 1000:.1f} mm inside the flying box"
