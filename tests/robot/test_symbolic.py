"""CasADi kinematics against Pinocchio, and CasADi's derivatives against finite differences."""

import casadi as ca
import numpy as np
import pytest

from flipopt.robot.symbolic import SymbolicKinematics

FRAMES = ["iiwa_link_7", "flange", "tcp", "iiwa_link_3"]


@pytest.fixture(scope="module")
def kin(robot):
    return SymbolicKinematics(robot)


@pytest.mark.parametrize("frame", FRAMES)
def test_pose_jacobian_and_twist_match_pinocchio(robot, kin, rng, frame):
    q_sym = ca.SX.sym("q", 7)
    p, R = kin.frame_pose(q_sym, frame)
    J = kin.frame_jacobian(q_sym, frame)
    f = ca.Function("f", [q_sym], [p, R, J])
    for _ in range(100):
        q = robot.random_configuration(rng)
        p_num, R_num, J_num = (np.array(x) for x in f(q))
        T = robot.frame_pose(q, frame)
        assert np.abs(p_num.ravel() - T[:3, 3]).max() < 1e-9
        assert np.abs(R_num - T[:3, :3]).max() < 1e-9
        assert np.abs(J_num - robot.jacobian(q, frame)).max() < 1e-9


def test_casadi_derivatives_match_finite_differences(kin, robot, rng):
    q_sym = ca.SX.sym("q", 7)
    p, R = kin.frame_pose(q_sym, "tcp")
    dp_dq = ca.Function("dp", [q_sym], [ca.jacobian(p, q_sym)])
    dR_dq = ca.Function("dR", [q_sym], [ca.jacobian(ca.vec(R), q_sym)])
    pose = ca.Function("pose", [q_sym], [p, ca.vec(R)])
    h = 1e-6
    for _ in range(20):
        q = robot.random_configuration(rng)
        fd_p = np.zeros((3, 7))
        fd_R = np.zeros((9, 7))
        for i in range(7):
            e = np.zeros(7)
            e[i] = h
            (pp, Rp), (pm, Rm) = pose(q + e), pose(q - e)
            fd_p[:, i] = (np.array(pp) - np.array(pm)).ravel() / (2 * h)
            fd_R[:, i] = (np.array(Rp) - np.array(Rm)).ravel() / (2 * h)
        assert np.allclose(np.array(dp_dq(q)), fd_p, atol=1e-8)
        assert np.allclose(np.array(dR_dq(q)), fd_R, atol=1e-8)
        # The linear rows of the analytic Jacobian are CasADi's derivative of the position.
        assert np.allclose(np.array(dp_dq(q)), robot.jacobian(q, "tcp")[:3], atol=1e-12)


def test_twist_derivative_matches_finite_differences(kin, robot, rng):
    """d(v, w)/dq from CasADi (what the optimiser uses for launch-velocity constraints)."""
    q_sym, qd_sym = ca.SX.sym("q", 7), ca.SX.sym("qd", 7)
    v, w = kin.frame_velocity(q_sym, qd_sym, "tcp")
    twist = ca.Function("twist", [q_sym, qd_sym], [ca.vertcat(v, w)])
    dtwist = ca.Function("dtwist", [q_sym, qd_sym], [ca.jacobian(ca.vertcat(v, w), q_sym)])
    h = 1e-6
    q, qd = robot.random_configuration(rng), rng.uniform(-1, 1, 7)
    fd = np.column_stack([
        (np.array(twist(q + h * e, qd)) - np.array(twist(q - h * e, qd))).ravel() / (2 * h) for e in np.eye(7)
    ])
    assert np.allclose(np.array(dtwist(q, qd)), fd, atol=1e-7)


def test_function_and_mx_agree(kin, robot, rng):
    f = kin.function("tcp")
    q_mx = ca.MX.sym("q", 7)
    p_mx, _ = kin.frame_pose(q_mx, "tcp")
    g = ca.Function("g", [q_mx], [p_mx])
    q, qd = robot.random_configuration(rng), rng.uniform(-1, 1, 7)
    p, _R, v, w = (np.array(x).ravel() for x in f(q, qd))
    assert np.allclose(np.array(g(q)).ravel(), p, atol=1e-14)
    v_pin, w_pin = robot.frame_velocity(q, qd, "tcp")
    assert np.allclose(v, v_pin, atol=1e-12) and np.allclose(w, w_pin, atol=1e-12)
