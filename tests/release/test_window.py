"""The release window (flipopt.release.window): its free-flight mismatch against Pinocchio, the planned
windows against a joint-velocity hold, and what it buys: a landing that barely moves when the fingers
open early or late, in the flight model and in the PyBullet cell."""

import math
from dataclasses import replace

import numpy as np
import pytest

from flipopt.box import Box, BoxPose
from flipopt.physics import evaluate_landing, simulate_flight
from flipopt.held_box import box_state_at
from flipopt.planning import plan_flip
from flipopt.release.window import ReleaseWindow, mismatch_function
from flipopt.robot.symbolic import SymbolicKinematics

BOX = Box()
POSE = BoxPose(0.55, 0.1, 0.3)


def box_twist(robot, q, qd, T_link7_box):
    """The held box's centre velocity and angular velocity from Pinocchio (world frame)."""
    link7 = robot.description.link7_frame
    T7 = robot.frame_pose(q, link7)
    v7, w = robot.frame_velocity(q, qd, link7)
    return np.concatenate([v7 + np.cross(w, T7[:3, :3] @ T_link7_box[:3, 3]), w])


@pytest.fixture(scope="module")
def plans():
    return {name: plan_flip(POSE, planner=name) for name in ("ik", "ruckig", "opt")}


def test_the_mismatch_is_the_held_box_acceleration_minus_free_flight(robot):
    """Against central differences of Pinocchio's twist along the motion q + qd t + qdd t^2 / 2."""
    f = mismatch_function(SymbolicKinematics(robot))
    rng = np.random.default_rng(3)
    T = np.eye(4)
    T[:3, 3] = [0.01, -0.02, 0.2]
    for _ in range(5):
        q = robot.random_configuration(rng, margin=0.2)
        qd, qdd = rng.uniform(-1.5, 1.5, 7), rng.uniform(-8, 8, 7)
        h = 1e-5
        ahead = box_twist(robot, q + qd * h + 0.5 * qdd * h**2, qd + qdd * h, T)
        behind = box_twist(robot, q - qd * h + 0.5 * qdd * h**2, qd - qdd * h, T)
        expected = (ahead - behind) / (2 * h) - np.array([0.0, 0.0, -9.81, 0.0, 0.0, 0.0])
        np.testing.assert_allclose(np.asarray(f(q, qd, qdd, T)).ravel(), expected, atol=1e-5)


def test_a_window_keeps_one_acceleration_and_turns_with_joint_1():
    rng = np.random.default_rng(0)
    w = ReleaseWindow(rng.normal(size=7), rng.normal(size=7), rng.normal(size=7), before_s=0.01, after_s=0.015,
                      mismatch=np.arange(6.0))
    throw, brake = w.segments(dt=0.004)
    assert [s.phase for s in replace(w, after_s=0.0).segments()] == ["throw"]
    assert throw.phase == "throw" and brake.phase == "brake"
    np.testing.assert_allclose(throw.q[0], w.start[0]) and np.testing.assert_allclose(throw.qd[0], w.start[1])
    np.testing.assert_allclose(throw.q[-1], w.q) and np.testing.assert_allclose(brake.q[0], w.q)
    np.testing.assert_allclose(brake.q[-1], w.end[0]) and np.testing.assert_allclose(brake.qd[-1], w.end[1])
    assert throw.duration == pytest.approx(0.01) and brake.duration == pytest.approx(0.015)
    assert np.diff(throw.t).max() <= 0.004 + 1e-12
    np.testing.assert_allclose(np.gradient(brake.q, brake.t, axis=0, edge_order=2), brake.qd, atol=1e-9)
    turned = w.turned(0.5)
    assert turned.q[0] == pytest.approx(w.q[0] + 0.5) and np.array_equal(turned.q[1:], w.q[1:])
    assert np.linalg.norm(turned.mismatch[:3]) == pytest.approx(np.linalg.norm(w.mismatch[:3]))
    assert turned.mismatch[2] == w.mismatch[2] and turned.mismatch[5] == w.mismatch[5]


def test_every_planner_carries_the_box_nearer_free_flight_than_a_velocity_hold(robot, plans):
    f = mismatch_function(SymbolicKinematics(robot))
    for name, plan in plans.items():
        sample = plan.trajectory.release_sample
        T = plan.T_link7_box
        windowed = np.linalg.norm(np.asarray(f(sample.q, sample.qd, sample.qdd, T)).ravel())
        held = np.linalg.norm(np.asarray(f(sample.q, sample.qd, np.zeros(7), T)).ravel())
        assert windowed < 0.6 * held, (name, windowed, held)
        assert np.abs(sample.qdd).max() > 1.0, name  # a real acceleration, not a hold


def _contact_tilt(robot, plan, t: float) -> float:
    state = box_state_at(robot, plan.trajectory, plan.T_link7_box, t)
    contact = simulate_flight(BOX, state, table_height=0.0).contact_state
    return math.degrees(evaluate_landing(BOX, contact).tilt)


def test_a_release_5_ms_early_or_late_lands_within_half_a_degree_in_the_flight_model(robot, plans):
    """Before the window the joints held their velocity, and 5 ms early landed about 1.9 deg steeper."""
    for name, plan in plans.items():
        t = plan.release_time
        on_time = _contact_tilt(robot, plan, t)
        for dt in (-0.005, 0.005):
            assert abs(_contact_tilt(robot, plan, t + dt) - on_time) < 0.5, (name, dt)


def test_in_the_cell_an_early_or_late_opening_lands_within_a_degree_of_the_on_time_one():
    """PyBullet, true pose: the fingers opened 5 ms early, on time and 5 ms late (with the joint-velocity
    hold the early one landed 1.9 deg steeper, docs/simulation.md). Whether each then stands is the
    benchmark's to count: a landing well inside the band still tips now and then in the cell."""
    from tools.release_errors import timing_sweep

    early, on_time, late = timing_sweep("ik", POSE, (-0.005, 0.0, 0.005))
    assert abs(early.cell_contact_deg - on_time.cell_contact_deg) < 1.0, (early, on_time)
    assert abs(late.cell_contact_deg - on_time.cell_contact_deg) < 1.0, (late, on_time)
    # the flight model sees the same: within a degree of the cell's landing each time
    for point in (early, on_time, late):
        assert abs(point.cell_contact_deg - point.model_contact_deg) < 1.0, point
