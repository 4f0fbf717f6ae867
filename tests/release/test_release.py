"""The release pipeline: both landing ends in the programme, the envelope against fixed-rotation solves at
its boundary, continuation across margins, and the programme against the closed-form release solver."""

import math

import numpy as np
import pytest

from flipopt.box import Box, BoxPose
from flipopt.errors import InfeasibleFlipError
from flipopt.grasp import plan_grasp
from flipopt.physics import BoxState, FlipSpec, evaluate_landing, simulate_flight, solve_release
from flipopt.release import (
    ReleaseProgramme,
    envelope,
    largest_rotation,
    largest_turn,
    release_for_flip,
)
from flipopt.release.programme import TABLE_CLEARANCE_M, RUN_UP_SAMPLES

BOX = Box()


@pytest.fixture(scope="module")
def grasp(robot):
    return plan_grasp(BOX, BoxPose(0.55, 0.0, 0.0), robot)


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
    programme = ReleaseProgramme(robot, BOX, FlipSpec("quarter"), grasp.T_link7_box, grasp.grip_axis)
    plus, minus = (programme.solve(n_starts=3, ends=(end,)) for end in (1, -1))
    assert (plus.end, minus.end) == (1, -1)
    landings = [landing_of(robot, grasp, t) for t in (plus, minus)]
    assert all(landing.inside for landing in landings)
    # the full flight simulation sees the two classes bring down opposite end faces
    assert landings[0].bottom_sign == -landings[1].bottom_sign
    # solving both keeps the cheaper one
    both = programme.solve(n_starts=3)
    assert both.cost == pytest.approx(min(plus.cost, minus.cost), rel=1e-6)


def test_the_half_flip_lands_only_on_the_end_the_old_condition_refused(robot, grasp):
    programme = ReleaseProgramme(robot, BOX, FlipSpec("half"), grasp.T_link7_box, grasp.grip_axis)
    with pytest.raises(InfeasibleFlipError, match="either end"):
        programme.solve(n_starts=4, ends=(1,))
    target = release_for_flip(robot, BOX, FlipSpec("half"), grasp.T_link7_box, grasp.grip_axis)
    assert target.end == -1
    landing = landing_of(robot, grasp, target)
    assert landing.inside
    assert math.degrees(landing.tilt) == pytest.approx(0.9 * math.degrees(landing.window_top), abs=0.5)
    # within the planning margin, and the box's horizontal speed cancelled
    assert np.all(np.abs(target.qd) <= 0.9 * robot.limits.velocity * (1 + 1e-9))
    assert np.all(np.abs(target.centre_velocity[:2]) <= 0.01 + 1e-6)


def test_run_up_and_follow_through_keep_the_box_above_the_table(robot, grasp):
    target = release_for_flip(robot, BOX, FlipSpec("half"), grasp.T_link7_box, grasp.grip_axis)
    run_up = 0.5 * target.run_up_time * target.qd
    for f in np.linspace(0.0, 1.0, 21):
        for q in (target.q - f * run_up, target.q + f * run_up):
            T = robot.frame_pose(q, robot.description.link7_frame) @ grasp.T_link7_box
            lowest = min((T[:3, :3] @ corner + T[:3, 3])[2] for corner in BOX.corners())
            # imposed at RUN_UP_SAMPLES; between them the sampled line may dip a few millimetres
            assert lowest >= TABLE_CLEARANCE_M - 0.01, (f, lowest)
    assert RUN_UP_SAMPLES[-1] == 1.0


def test_the_programme_agrees_with_the_closed_form_release_solver(robot, grasp):
    """Two solvers, one answer: given the programme's release height, orientation and velocity, the
    closed-form inverse (steady spin, Brent's method on the lowest corner) needs the same spin."""
    for turn in ("quarter", "half"):
        target = release_for_flip(robot, BOX, FlipSpec(turn), grasp.T_link7_box, grasp.grip_axis)
        state = box_state(robot, grasp, target)
        closed = solve_release(BOX, FlipSpec(turn), float(state.position[2]), state.R_world_box,
                               spin_axis=grasp.grip_axis, horizontal_velocity=tuple(state.velocity[:2]),
                               vertical_velocity=float(state.velocity[2]), release_xy=tuple(state.position[:2]))
        assert np.linalg.norm(closed.omega_world) == pytest.approx(target.spin, rel=2e-3), turn
        assert closed.flight_time == pytest.approx(target.flight_time, rel=5e-3), turn


def test_the_envelope_reaches_the_measured_rotation_and_continuation_helps(robot, grasp):
    full, planning = envelope(robot, BOX, grasp.T_link7_box, grasp.grip_axis, margins=(1.0, 0.9))
    assert full.rotation >= 3.77
    assert 3.55 <= planning.rotation <= full.rotation
    assert any("velocity" in b for b in full.binding)
    seeded = largest_rotation(robot, BOX, grasp.T_link7_box, grasp.grip_axis, velocity_margin=0.9,
                              continue_from=None)
    assert planning.rotation >= seeded.rotation - 1e-6
    for limit in (full, planning):
        assert landing_of(robot, grasp, limit.target).inside
        assert limit.target.rotation == pytest.approx(limit.rotation)


def test_the_envelope_boundary_against_fixed_rotation_solves(robot, grasp):
    """Just inside the largest turn the flip's own programme lands it; just outside it refuses with the figures."""
    limit = largest_rotation(robot, BOX, grasp.T_link7_box, grasp.grip_axis, velocity_margin=0.9)
    aimed = FlipSpec("half").aimed_tilt(math.atan2(BOX.size[2], BOX.size[0]))
    edge = largest_turn(limit, aimed)
    inside = release_for_flip(robot, BOX, FlipSpec(edge - 0.03), grasp.T_link7_box, grasp.grip_axis)
    assert landing_of(robot, grasp, inside).inside
    assert inside.rotation == pytest.approx(limit.rotation - 0.03, abs=0.02)
    with pytest.raises(InfeasibleFlipError, match=r"largest rotation 3\.\d{3} rad.*within reach"):
        release_for_flip(robot, BOX, FlipSpec(edge + 0.05), grasp.T_link7_box, grasp.grip_axis)
