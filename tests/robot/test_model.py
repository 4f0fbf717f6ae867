"""The Pinocchio wrapper: names, errors, Jacobians and frame velocities against finite differences."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from flipopt.errors import InvalidValueError, RobotDescriptionError, UnknownNameError
from flipopt.robot.limits import JointLimits
from flipopt.robot.model import RobotDescription, RobotModel


def test_unknown_frame_lists_the_frames(robot):
    with pytest.raises(UnknownNameError) as info:
        robot.frame_pose(np.zeros(7), "gripper_tip")
    message = str(info.value)
    assert "gripper_tip" in message and "tcp" in message and "iiwa_link_7" in message
    assert "tcp" in info.value.available


def test_bad_configuration_is_refused(robot):
    with pytest.raises(InvalidValueError, match="7 finite joint angles"):
        robot.frame_pose(np.zeros(6), "tcp")
    with pytest.raises(InvalidValueError):
        robot.frame_pose([np.nan] * 7, "tcp")


def test_finger_gap_outside_stroke_is_refused():
    with pytest.raises(InvalidValueError, match=r"finger_gap must lie in \[0, 0.11"):
        RobotModel(finger_gap=0.2)


def test_missing_robot_lists_available():
    with pytest.raises(RobotDescriptionError, match="iiwa14_wsg50"):
        RobotDescription.load("ur5")


def _fd_twist(robot, q, qd, frame, h=1e-6):
    """Finite-difference twist of a frame along the motion q + t qd."""
    T_plus, T_minus = robot.frame_pose(q + h * qd, frame), robot.frame_pose(q - h * qd, frame)
    v = (T_plus[:3, 3] - T_minus[:3, 3]) / (2 * h)
    dR = (T_plus[:3, :3] - T_minus[:3, :3]) / (2 * h)
    W = dR @ robot.frame_pose(q, frame)[:3, :3].T
    return v, np.array([W[2, 1], W[0, 2], W[1, 0]])


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), frame=st.sampled_from(["iiwa_link_7", "flange", "tcp", "iiwa_link_4"]))
def test_frame_velocity_is_the_derivative_of_the_pose(robot, seed, frame):
    rng = np.random.default_rng(seed)
    q, qd = robot.random_configuration(rng), rng.uniform(-1, 1, 7) * robot.limits.velocity
    v, w = robot.frame_velocity(q, qd, frame)
    v_fd, w_fd = _fd_twist(robot, q, qd, frame)
    assert np.allclose(v, v_fd, atol=1e-7) and np.allclose(w, w_fd, atol=1e-7)
    J = robot.jacobian(q, frame)
    assert J.shape == (6, 7)
    assert np.allclose(J @ qd, np.concatenate([v, w]), atol=1e-12)


def test_point_velocity_of_an_offset_point(robot, rng):
    q, qd = robot.random_configuration(rng), rng.uniform(-1, 1, 7)
    offset = np.array([0.01, -0.02, 0.2])
    # A point 0.2 m along link 7's z at link 7 with zero x/y offset lies near the tcp.
    h = 1e-6
    def p(qq):
        return (robot.frame_pose(qq, "iiwa_link_7") @ np.append(offset, 1.0))[:3]
    v_fd = (p(q + h * qd) - p(q - h * qd)) / (2 * h)
    assert np.allclose(robot.point_velocity(q, qd, "iiwa_link_7", offset), v_fd, atol=1e-7)


def test_base_transform_moves_every_frame(rng):
    T_world_base = np.eye(4)
    c, s = np.cos(0.3), np.sin(0.3)
    T_world_base[:3, :3] = [[c, -s, 0], [s, c, 0], [0, 0, 1]]
    T_world_base[:3, 3] = [0.5, -0.2, 0.75]
    moved, origin = RobotModel(T_world_base=T_world_base), RobotModel()
    q = origin.random_configuration(rng)
    for frame in ("iiwa_link_0", "iiwa_link_7", "tcp"):
        assert np.allclose(moved.frame_pose(q, frame), T_world_base @ origin.frame_pose(q, frame), atol=1e-12)


def test_limits_scaled_and_validated(robot):
    half = robot.limits.scaled(velocity=0.5)
    assert np.allclose(half.velocity, 0.5 * robot.limits.velocity)
    assert np.allclose(half.acceleration, robot.limits.acceleration)
    with pytest.raises(InvalidValueError, match="velocity factor"):
        robot.limits.scaled(velocity=1.5)
    with pytest.raises(InvalidValueError, match="lower must be below upper"):
        JointLimits(("a",), [1.0], [0.0], [1.0], [1.0], [1.0])


def test_limits_file_missing_a_joint_says_which(tmp_path, robot):
    bad = tmp_path / "robot.toml"
    bad.write_text("[joints.iiwa_joint_1]\nacceleration = 1.0\njerk = 10.0\n")
    with pytest.raises(RobotDescriptionError, match="iiwa_joint_2"):
        JointLimits.from_files(robot.description.urdf_path, bad, robot.description.arm_joints)


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), frame=st.sampled_from(["iiwa_link_4", "iiwa_link_7", "tcp"]))
def test_the_shoulder_mirror_is_the_same_motion_turned_half_a_turn_about_the_base(robot, seed, frame):
    from flipopt.robot.model import SHOULDER_MIRROR_SIGNS

    rng = np.random.default_rng(seed)
    q, qd = robot.random_configuration(rng), rng.uniform(-1, 1, 7) * robot.limits.velocity
    mirror = robot.shoulder_mirror(q)
    if mirror is None:  # joint 3 within pi - 170 deg of zero has no room either way
        assert abs(q[2]) < np.pi - robot.limits.upper[2] + 1e-12
        return
    half_turn = np.diag([-1.0, -1.0, 1.0, 1.0])
    assert np.allclose(robot.frame_pose(mirror, frame), half_turn @ robot.frame_pose(q, frame), atol=1e-12)
    v, w = robot.frame_velocity(q, qd, frame)
    vm, wm = robot.frame_velocity(mirror, qd * SHOULDER_MIRROR_SIGNS, frame)
    assert np.allclose(vm, half_turn[:3, :3] @ v, atol=1e-12) and np.allclose(wm, half_turn[:3, :3] @ w, atol=1e-12)
    assert np.sign(mirror[1]) == -np.sign(q[1]) and robot.within_position_limits(mirror)


def test_the_shoulder_mirror_shifts_joint_3_one_way_for_a_whole_motion(robot):
    motion = np.zeros((3, 7))
    motion[:, 2] = (-0.5, 0.0, 0.3)  # +pi leaves the limits at 0.3, -pi at -0.5: no single shift fits
    assert robot.shoulder_mirror(motion) is None
    motion[:, 2] = (0.3, 0.5, 1.0)
    mirrored = robot.shoulder_mirror(motion)
    assert mirrored is not None and np.allclose(mirrored[:, 2], motion[:, 2] - np.pi)
    with pytest.raises(InvalidValueError, match="7 joints"):
        robot.shoulder_mirror(np.zeros(6))
