"""The release pipeline: both landing ends in the programme, the envelope against fixed-rotation solves at
its boundary, continuation across margins, and the programme against the closed-form release solver."""

import math

import numpy as np
import pytest

from flipopt.box import Box, BoxPose
from flipopt.errors import FailureKind, InfeasibleFlipError, InvalidValueError, SolverStatus
from flipopt.grasp import plan_grasp
from flipopt.physics import BoxState, FlipSpec, evaluate_landing, simulate_flight, solve_release
from flipopt.release import (
    ReleaseProgramme,
    envelope,
    largest_rotation,
    largest_turn,
)
from flipopt.problem import FlipProblem, RobotIdentity
from flipopt.planners.clearance import lowest_box_height
from flipopt.release.brake import TABLE_CLEARANCE_M, add_brake

BOX = Box()


@pytest.fixture(scope="module")
def grasp(robot):
    return plan_grasp(BOX, BoxPose(0.55, 0.0, 0.0), robot)


def problem_of(robot, grasp, flip: FlipSpec, **margins) -> FlipProblem:
    return FlipProblem.of_grasp(RobotIdentity.of(robot), grasp, flip, **margins)


def box_state(robot, grasp, target) -> BoxState:
    """The box at release from forward kinematics of the target (not from the programme's expressions)."""
    link7 = robot.description.link7_frame
    T7 = robot.frame_pose(target.q, link7)
    T = T7 @ grasp.T_link7_box
    v7, w = robot.frame_velocity(target.q, target.qd, link7)
    return BoxState(T[:3, 3], T[:3, :3], v7 + np.cross(w, T[:3, 3] - T7[:3, 3]), w)


def landing_of(robot, grasp, target):
    flight = simulate_flight(BOX, box_state(robot, grasp, target))
    return evaluate_landing(BOX, flight.contact_state)


def test_each_landing_end_lands_the_quarter_flip_on_its_own_end(robot, grasp):
    programme = ReleaseProgramme(robot, problem_of(robot, grasp, FlipSpec("quarter")))
    plus, minus = (programme.solve(n_starts=3, ends=(end,)) for end in (1, -1))
    assert (plus.end, minus.end) == (1, -1)
    landings = [landing_of(robot, grasp, t) for t in (plus, minus)]
    assert all(landing.inside for landing in landings)
    # the full flight simulation sees the two classes bring down opposite end faces
    assert landings[0].bottom_sign == -landings[1].bottom_sign
    # solving both keeps the cheaper one
    both = programme.solve(n_starts=3)
    assert both.cost == pytest.approx(min(plus.cost, minus.cost), rel=1e-6)


def test_the_half_flip_lands_only_on_the_end_the_old_condition_refused(robot, grasp, releases):
    programme = ReleaseProgramme(robot, problem_of(robot, grasp, FlipSpec("half")))
    with pytest.raises(InfeasibleFlipError) as refused:
        programme.solve(n_starts=4, ends=(1,))
    assert refused.value.kind is FailureKind.INFEASIBLE_FLIP and refused.value.velocity_margin == 0.9
    assert refused.value.solver_status is not SolverStatus.SOLVED
    target = releases.best(problem_of(robot, grasp, FlipSpec("half")))
    assert target.end == -1
    landing = landing_of(robot, grasp, target)
    assert landing.inside
    assert math.degrees(landing.tilt) == pytest.approx(FlipSpec("half").aim * math.degrees(landing.window_top), abs=0.5)
    # within the planning margin, and the box's horizontal speed cancelled
    assert np.all(np.abs(target.qd) <= 0.9 * robot.limits.velocity * (1 + 1e-9))
    assert np.all(np.abs(target.centre_velocity[:2]) <= 0.01 + 1e-6)


def test_run_up_and_brake_keep_the_box_above_the_table(robot, grasp, releases):
    target = releases.best(problem_of(robot, grasp, FlipSpec("half")))
    q_in, qd_in = target.window.start
    run_up = 0.5 * target.run_up_time * qd_in
    run_up_line = [q_in - f * run_up for f in np.linspace(0.0, 1.0, 21)]
    brake = target.brake.state(np.linspace(0.0, target.brake.total_s, 81))[0]
    for q in [*run_up_line, *brake]:
        # imposed at samples; between them the box may dip a few millimetres below the 2 cm clearance
        assert lowest_box_height(robot, q, grasp.T_link7_box, BOX) >= TABLE_CLEARANCE_M - 0.01


def test_the_brake_is_continuous_consistent_within_the_limits_and_ends_at_rest(robot, grasp, releases):
    target = releases.best(problem_of(robot, grasp, FlipSpec("half")))
    brake = target.brake
    t = np.linspace(0.0, brake.total_s + 0.1, 4001)
    q, qd, qdd = brake.state(t)
    q_out, qd_out = target.window.end  # the brake starts where the release window ends
    assert brake.start_s == target.window.after_s
    assert np.allclose(q[0], q_out) and np.allclose(qd[0], qd_out)
    assert np.allclose(q[-1], brake.q_rest) and np.allclose(qd[-1], 0.0) and np.allclose(qdd[-1], 0.0)
    # positions continuous, velocities their derivative (central differences), accelerations theirs
    dt = t[1] - t[0]
    assert np.abs(np.diff(q, axis=0)).max() < 0.9 * robot.limits.velocity.max() * dt * 1.01
    assert np.allclose(np.gradient(q, dt, axis=0)[1:-1], qd[1:-1], atol=2e-3)
    # the coast holds the window's end velocity; the line brake slows along it
    coast = t < brake.coast_s
    assert np.allclose(qd[coast], qd_out)
    line = (t > brake.coast_s) & (t < brake.coast_s + brake.line_s)
    unit = qd_out / np.linalg.norm(qd_out)
    assert np.allclose(qd[line] - np.outer(qd[line] @ unit, unit), 0.0, atol=1e-9)
    lim = robot.limits
    assert np.all(np.abs(qd) <= 0.9 * lim.velocity * (1 + 1e-3))
    assert np.all(np.abs(qdd) <= 0.9 * lim.acceleration * (1 + 1e-3))
    assert np.all((q >= lim.lower) & (q <= lim.upper))


def hand_points(robot, q, gripper):
    T = robot.frame_pose(q, robot.description.tcp_frame)
    return T[:3, 3], T[:3, :3]


def test_the_hand_stays_clear_of_the_box_in_flight(robot, grasp, releases):
    """Between the programme's samples too: the palm plane, the fingers' slab and the fall column,
    checked every 5 ms of the half flip's flight against the box's ballistic, steadily spinning flight."""
    from flipopt.grasp import GripperGeometry
    from flipopt.physics import rotation_about_axis

    gripper = GripperGeometry.of(robot)
    target = releases.best(problem_of(robot, grasp, FlipSpec("half")))
    state = box_state(robot, grasp, target)
    n = state.omega_world / np.linalg.norm(state.omega_world)
    width = BOX.size[grasp.grip_axis]
    g = np.array([0.0, 0.0, -9.81])
    for t in np.arange(0.03, target.flight_time, 0.005):
        q = target.brake.state([t])[0][0]
        p, R = hand_points(robot, q, gripper)
        centre = state.position + state.velocity * t + 0.5 * g * t**2
        Rt = rotation_about_axis(n, target.spin * t) @ state.R_world_box
        if t <= 0.24:
            extent = float(np.sum(BOX.half_extents * np.abs(Rt.T @ R[:, 2])))
            palm = p - gripper.palm_behind_tcp * R[:, 2]
            assert (centre - palm) @ R[:, 2] - extent >= -0.002, t
            side = np.sign(R[:, 1] @ n)
            half_gap = 0.5 * min(width + 0.03, width - 0.004 + 2 * gripper.finger_speed * t)
            for y in (half_gap, -half_gap):
                for x in (-0.015, 0.015):
                    for z in (-gripper.palm_behind_tcp, gripper.fingertip_beyond_tcp):
                        point = p + R @ np.array([x, y, z])
                        assert side * np.sign(y) * ((point - centre) @ n) >= 0.5 * width - 0.002, t
    rest = target.brake.q_rest
    p, _ = hand_points(robot, rest, gripper)
    assert np.hypot(*(p[:2] - state.position[:2])) >= 0.5 * np.linalg.norm(BOX.size)


def test_the_programme_agrees_with_the_closed_form_release_solver(robot, grasp, releases):
    """Two solvers, one answer: given the programme's release height, orientation and velocity, the
    closed-form inverse (steady spin, Brent's method on the lowest corner) needs the same spin."""
    for turn in ("quarter", "half"):
        target = releases.best(problem_of(robot, grasp, FlipSpec(turn)))
        state = box_state(robot, grasp, target)
        closed = solve_release(BOX, FlipSpec(turn), float(state.position[2]), state.R_world_box,
                               spin_axis=grasp.grip_axis, horizontal_velocity=tuple(state.velocity[:2]),
                               vertical_velocity=float(state.velocity[2]), release_xy=tuple(state.position[:2]))
        assert np.linalg.norm(closed.omega_world) == pytest.approx(target.spin, rel=2e-3), turn
        assert closed.flight_time == pytest.approx(target.flight_time, rel=5e-3), turn


@pytest.mark.slow
def test_the_envelope_reaches_the_measured_rotation_and_continuation_helps(robot, grasp):
    full, planning = envelope(robot, problem_of(robot, grasp, FlipSpec()), margins=(1.0, 0.9))
    assert full.rotation >= 3.77
    assert 3.55 <= planning.rotation <= full.rotation
    assert any("velocity" in b for b in full.binding)
    seeded = largest_rotation(robot, problem_of(robot, grasp, FlipSpec()), continue_from=None)
    # the better of seeded starts and the continuation from the full limits
    assert planning.rotation >= seeded.rotation - 1e-9 and planning.rotation >= 3.6
    for limit in (full, planning):
        assert landing_of(robot, grasp, limit.target).inside
        assert limit.target.rotation == pytest.approx(limit.rotation)


@pytest.mark.slow
def test_the_envelope_boundary_against_fixed_rotation_solves(robot, grasp, releases):
    """Just inside the largest turn the flip's own programme lands it; just outside it refuses with the figures."""
    limit = releases.largest_rotation(problem_of(robot, grasp, FlipSpec()))  # the memo the refusal reads
    aimed = FlipSpec("half").aimed_tilt(math.atan2(BOX.size[2], BOX.size[0]))
    edge = largest_turn(limit, aimed)
    inside = releases.best(problem_of(robot, grasp, FlipSpec(edge - 0.03)))
    assert landing_of(robot, grasp, inside).inside
    assert inside.rotation == pytest.approx(limit.rotation - 0.03, abs=0.02)
    with pytest.raises(InfeasibleFlipError) as refused:
        releases.best(problem_of(robot, grasp, FlipSpec(edge + 0.05)))
    error = refused.value
    assert error.largest_rotation_rad == pytest.approx(limit.rotation) and error.velocity_margin == 0.9
    assert error.asked_rotation_rad > error.largest_rotation_rad and error.binding_limits == limit.binding
    assert error.largest_turn_rad == pytest.approx(edge)


def test_the_mirrored_release_is_the_same_release_turned_half_a_turn(robot, grasp, releases):
    from flipopt.release.programme import POSITION_MARGIN_RAD, posture_cost

    target = releases.best(problem_of(robot, grasp, FlipSpec()))
    mirror = target.mirrored(robot)
    assert mirror is not None
    half_turn = np.diag([-1.0, -1.0, 1.0])
    state, state_m = box_state(robot, grasp, target), box_state(robot, grasp, mirror)
    assert np.allclose(state_m.position, half_turn @ state.position, atol=1e-12)
    assert np.allclose(state_m.velocity, half_turn @ state.velocity, atol=1e-12)
    assert np.allclose(state_m.omega_world, half_turn @ state.omega_world, atol=1e-12)
    assert np.allclose(mirror.centre, half_turn @ target.centre) and np.allclose(mirror.omega, half_turn @ target.omega)
    # the same landing, the same window and brake turned: every sample of the brake's hand turned
    assert landing_of(robot, grasp, mirror).tilt == pytest.approx(landing_of(robot, grasp, target).tilt, abs=1e-9)
    t = np.linspace(0.0, target.brake.total_s, 50)
    tcp = robot.description.tcp_frame
    for qa, qb in zip(target.brake.state(t)[0], mirror.brake.state(t)[0], strict=True):
        assert np.allclose(robot.frame_pose(qb, tcp)[:3, 3], half_turn @ robot.frame_pose(qa, tcp)[:3, 3], atol=1e-9)
    window_q, _, _ = mirror.window.state(np.array([-mirror.window.before_s, 0.0, mirror.window.after_s]))
    lim = robot.limits
    assert np.all((window_q >= lim.lower + POSITION_MARGIN_RAD) & (window_q <= lim.upper - POSITION_MARGIN_RAD))
    home = robot.description.home_q
    assert mirror.cost - target.cost == pytest.approx(posture_cost(mirror.q, home) - posture_cost(target.q, home))


def test_the_release_leans_forward_for_either_grasp_frame(robot, grasp, releases):
    """Joint 2 >= 0 at the release for both grasp frames (the box's x axis with or against link 7's) and
    both flips: the search's posture leaning back over the base is replaced by its mirror."""
    other = plan_grasp(BOX, BoxPose(0.55, 0.0, math.pi), robot)
    assert np.sign(other.T_link7_box[0, 0]) == -np.sign(grasp.T_link7_box[0, 0])  # the two grasp frames
    for g in (grasp, other):
        for spec in (FlipSpec(), FlipSpec("half")):
            target = releases.best(problem_of(robot, g, spec))
            assert target.q[1] >= 0.0, (spec, target.q)
            mirror = target.mirrored(robot)
            assert mirror is None or mirror.q[1] <= 0.0


@pytest.mark.parametrize("least", [0.0, -0.3, 2.0, math.nan])
def test_a_brake_least_duration_outside_its_range_is_refused_by_name(least):
    with pytest.raises(InvalidValueError, match=r"min_duration_s must lie in \(0, 2.0\) s"):
        add_brake(None, None, None, None, None, 0, None, None, min_duration_s=least)
