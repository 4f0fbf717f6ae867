"""Does the harness tell the truth? Free flight against the physics model, landings inside and
outside the window, the motors' limits, the judge, determinism."""

import math

import numpy as np
import pytest

from flipopt.box import Box, BoxPose
from flipopt.physics import BoxState, FlipSpec, evaluate_landing, simulate_flight, solve_release
from flipopt.errors import TrackingError
from flipopt.sim.executor import ExecutionConfig, execute
from flipopt.sim.judge import judge, tilt_deg
from flipopt.sim.scene import Scene, SimConfig
from tools.standing_band import edge_landing_state
from flipopt.trajectory import Trajectory

BOX = Box()


@pytest.fixture(scope="module")
def scene(robot):
    with Scene(BOX, robot) as s:
        s.reset_arm(s.robot.description.perception_q)
        yield s


def settle(scene, seconds=3.5):
    scene.step(int(seconds / scene.config.time_step_s))
    return scene.box_state()


def ideal_release(aim, height=0.26, vz=0.46):
    """A release of the lying box (long axis horizontal) that lands at ``aim`` of the window top."""
    return solve_release(BOX, FlipSpec("quarter", aim=aim), height, np.eye(3), vertical_velocity=vz,
                         release_xy=(0.6, 0.3)).release_state


def test_a_box_dropped_without_spin_stays_flat(scene):
    scene.set_box_state(BoxState([0.6, 0.3, 0.2], np.eye(3)))
    final = settle(scene, 1.0)
    assert tilt_deg(BOX, final.R_world_box) == pytest.approx(90.0, abs=0.1)
    assert final.position[2] == pytest.approx(0.04, abs=1e-3)


def test_free_flight_matches_the_physics_model(scene):
    """Before first contact PyBullet's box follows the model's Euler-equation flight."""
    state = ideal_release(0.9)
    scene.set_box_state(state)
    flight = simulate_flight(BOX, state)
    steps = int(0.8 * flight.contact_time / scene.config.time_step_s)
    scene.step(steps)
    sim = scene.box_state()
    model = flight.state_at(steps * scene.config.time_step_s)
    assert np.allclose(sim.position, model.position, atol=2e-3)
    assert np.allclose(sim.omega_world, model.omega_world, atol=1e-3)


@pytest.mark.parametrize("height, vz", [(0.26, 0.46), (0.30, 0.9), (0.40, 1.2)])
@pytest.mark.parametrize("aim", [0.8, 0.9, 1.0])
def test_ideal_releases_inside_the_measured_range_land_upright(scene, height, vz, aim):
    state = ideal_release(aim, height, vz)
    flight = simulate_flight(BOX, state)
    scene.set_box_state(state)
    scene.step(int(flight.contact_time / scene.config.time_step_s) - 5)
    # first contact tilt: the model's prediction and the simulator agree within half a degree
    while not scene.box_touches("table"):
        scene.step()
    sim_tilt = tilt_deg(BOX, scene.box_state().R_world_box)
    assert sim_tilt == pytest.approx(math.degrees(evaluate_landing(BOX, flight.contact_state).tilt), abs=0.5)
    assert tilt_deg(BOX, settle(scene).R_world_box) < 10.0


@pytest.mark.parametrize("aim", [0.3, 0.5])
def test_releases_far_below_the_window_top_over_rotate_and_fall(scene, aim):
    scene.set_box_state(ideal_release(aim))
    assert tilt_deg(BOX, settle(scene).R_world_box) > 45.0


def test_a_release_that_lands_above_the_window_tips_back(scene):
    """Landing tilted well beyond atan(W/H): the box falls back onto its side."""
    state = ideal_release(1.0)
    slower = BoxState(state.position, state.R_world_box, state.velocity, 0.75 * state.omega_world)
    scene.set_box_state(slower)
    assert tilt_deg(BOX, settle(scene).R_world_box) > 45.0


@pytest.mark.parametrize("spin, impact", [(0.0, 3.0), (4.8, 2.9)])
def test_an_edge_landing_gains_no_speed_along_the_edge(scene, spin, impact):
    """By symmetry nothing pushes the box along the edge it lands on. With PyBullet's plane as the
    table, Bullet found one corner a step and the box gained 0.4-0.56 m/s along the edge at 3 m/s, and
    whether it stood depended on where in a 1 ms step it touched (docs/simulation.md); the table is a box."""
    for phase in (0.0, 0.5):
        scene.set_box_state(edge_landing_state(BOX, math.radians(20.0), spin, impact,
                                               0.03 + phase * scene.config.time_step_s))
        along = 0.0
        for _ in range(60):
            scene.step()
            along = max(along, abs(float(scene.box_state().velocity[1])))
        assert along < 0.01, phase
        assert tilt_deg(BOX, settle(scene).R_world_box) < 5.0, phase


def _step_trajectory(jump_rad: float, duration: float) -> Trajectory:
    t = np.array([0.0, duration, duration + 0.5])
    q = np.zeros((3, 7))
    q[1:] = jump_rad
    return Trajectory(t=t, q=q, qd=np.zeros((3, 7)), qdd=np.zeros((3, 7)), gripper=np.full(3, 0.08),
                      phase=("approach", "approach", "brake"), release_time=float(t[-1]))


def test_motors_are_held_to_the_published_velocity_limits(robot):
    """Commands far ahead are followed at most at the published speed (maxVelocity on every command);
    where PyBullet's motor overshoots (up to 4 % on joint 2 under gravity), the run is refused."""
    with Scene(BOX, robot) as s:
        peak = np.zeros(7)

        def watch(_, sc):
            peak[:] = np.maximum(peak, np.abs(sc.arm_state()[1]))

        execute(s, _step_trajectory(0.3, 0.4), BoxPose(0.6, 0.3, 0.0),
                ExecutionConfig(settle_s=0.2, tracking_bound_rad=10.0), on_step=watch)
        assert np.all(peak <= robot.limits.velocity * (1 + 1e-3))
        assert np.any(peak > 0.5 * robot.limits.velocity)
        with pytest.raises(TrackingError) as refused:
            execute(s, _step_trajectory(1.0, 0.5), BoxPose(0.6, 0.3, 0.0),
                    ExecutionConfig(settle_s=0.2, tracking_bound_rad=10.0))
        error = refused.value
        assert error.quantity == "velocity" and error.value > error.bound == pytest.approx(1 + 1e-3)
        assert error.joint in robot.limits.names


def test_a_trajectory_the_arm_cannot_follow_fails_with_the_figure(robot):
    t = np.array([0.0, 0.1])
    q = np.zeros((2, 7))
    q[1, 0] = 1.0  # 10 rad/s asked of joint 1
    traj = Trajectory(t=t, q=q, qd=np.zeros((2, 7)), qdd=np.zeros((2, 7)), gripper=np.full(2, 0.08),
                      phase=("approach", "brake"), release_time=0.1)
    with Scene(BOX, robot) as s, pytest.raises(TrackingError) as refused:
        execute(s, traj, BoxPose(0.6, 0.3, 0.0))
    error = refused.value
    assert error.quantity == "tracking error" and error.value > error.bound == ExecutionConfig().tracking_bound_rad
    assert 0 < error.time_s <= 0.1


def test_a_planned_flip_lands_upright_deterministically(robot):
    from flipopt.planning import plan_flip

    plan = plan_flip((0.55, 0.1, 0.3), planner="ruckig")
    verdicts = []
    for _ in range(2):
        with Scene(BOX, robot) as s:
            ex = execute(s, plan.trajectory, plan.request.box_pose)
            verdicts.append(judge(BOX, ex, math.degrees(plan.landing.window_top)))
            # the box left the fingers within 10 ms of the planned instant with the planned spin
            assert 0 < ex.separation_time - plan.release_time < 0.010
            assert np.linalg.norm(ex.release_state.omega_world) == pytest.approx(plan.spin, rel=0.02)
            assert ex.max_tracking_error_rad < 1e-3
    assert verdicts[0] == verdicts[1]
    v = verdicts[0]
    assert v.upright and v.at_rest and not v.bounced
    assert v.first_contact_tilt_deg == pytest.approx(plan.predicted_landing.tilt_deg, abs=1.5)


@pytest.mark.parametrize("truth, seen", [
    # random200's r063 and the pose perception reported for it (0.4 mm and 0.007 deg off)
    (BoxPose(0.173797, -0.617519, 0.856295), BoxPose(0.173618, -0.617206, 0.856165)),
    (BoxPose(0.6, -0.2, 0.7), BoxPose(0.6, -0.2, 0.7 + math.radians(0.2))),
])
def test_a_box_gripped_slightly_askew_leaves_the_soft_pads_cleanly(robot, truth, seen):
    """Perception leaves the gripper a little off the box. With rigid pads the first case's box was
    held on the pad edges and left 18 ms late with 88 % too much spin; the soft pads
    (robots/iiwa14_wsg50/robot.toml) let it go within 10 ms with the planned spin."""
    from flipopt.planning import plan_flip

    plan = plan_flip(seen, planner="ik")
    with Scene(BOX, robot) as s:
        info = s.pb.getDynamicsInfo(s.robot_id, s.finger_joints[0], physicsClientId=s.client)
        assert (info[9], info[8]) == (s.pad_stiffness, s.pad_damping) == (1.0e5, 300.0)
        ex = execute(s, plan.trajectory, truth)
    assert 0 < ex.separation_time - plan.release_time < 0.010
    assert np.linalg.norm(ex.release_state.omega_world) == pytest.approx(plan.spin, rel=0.02)


@pytest.mark.slow
def test_a_slow_grip_relaxation_lets_a_light_box_go_without_a_twist(robot):
    """The pads hold the 97 g gelatin box twisted about its own height (opposite shear at the two
    pads). Relaxed in the last 5 ms, the grip let that twist go as 0.3-0.45 rad/s about the box's
    height axis at the release (random100_gelatin_box o001, planned for its true pose: it landed on its
    side); relaxed over the default 80 ms it leaves within 0.1 rad/s of a spin about the grip axis alone."""
    from flipopt.objects import catalogue_box
    from flipopt.planning import plan_flip

    gelatin = catalogue_box("ycb-gelatin-box")
    pose = BoxPose(0.242064, -0.392415, -1.302343)
    plan = plan_flip(pose, box=gelatin, planner="ik")
    off_spin = {}
    with Scene(gelatin, robot) as s:
        for ramp in (0.005, ExecutionConfig().release_ramp_s):
            ex = execute(s, plan.trajectory, pose, ExecutionConfig(release_ramp_s=ramp))
            w_box = ex.release_state.R_world_box.T @ ex.release_state.omega_world
            assert abs(w_box[1]) == pytest.approx(plan.spin, rel=0.02)  # the spin, about the grip axis (y)
            off_spin[ramp] = abs(w_box[2])
    assert ExecutionConfig().release_ramp_s == 0.08
    assert off_spin[0.005] > 0.25 and off_spin[0.08] < 0.1, off_spin


def test_the_release_ramp_is_validated_and_must_follow_the_grip():
    for bad in ({"release_ramp_s": 0.0}, {"release_ramp_s": 0.6}, {"release_ramp_s": math.nan},
                {"release_grip_force_n": 0.0}):
        with pytest.raises(Exception, match=next(iter(bad))):
            ExecutionConfig(**bad)
    # the grip closes at 0.05 s and the release is at 0.1 s: an 80 ms relaxation would start before it
    short = Trajectory(np.array([0.0, 0.05, 0.1, 0.2]), np.zeros((4, 7)), np.zeros((4, 7)), np.zeros((4, 7)),
                       np.array([0.08, 0.06, 0.06, 0.08]), "test", 0.1)
    with Scene(BOX) as s, pytest.raises(Exception, match="before the fingers have closed on the box"):
        execute(s, short, BoxPose(0.6, 0.3, 0.0))


def test_sim_config_is_validated():
    with pytest.raises(Exception, match="time_step_s"):
        SimConfig(time_step_s=0.1)


@pytest.fixture(scope="module")
def half_flip_release(robot):
    from flipopt.problem import PlanRequest
    from flipopt.planners.registry import get_planner

    plan = get_planner("ik")(robot).plan(PlanRequest(BOX, BoxPose(0.55, 0.1, 0.3), flip=FlipSpec("half")))
    return plan.box_state


def stands(scene, state) -> bool:
    scene.set_box_state(state)
    return tilt_deg(BOX, settle(scene, 4.0).R_world_box) < 5.0


def test_the_planned_half_flip_released_ideally_stands_on_its_other_end(scene, half_flip_release):
    s = half_flip_release
    assert stands(scene, s)
    # a percent or so of spin either way still stands (about 19-23 deg of first-contact tilt)
    for factor in (0.99, 1.015):
        assert stands(scene, BoxState(s.position, s.R_world_box, s.velocity, factor * s.omega_world)), factor


def test_the_half_flip_tolerates_the_spin_and_drift_the_cells_releases_carry(scene, half_flip_release):
    """The cell's releases carry 0.002-0.04 rad/s about the other two axes and about 0.02 m/s sideways
    (docs/simulation.md). The half flip stands with 0.05 rad/s about a random other axis and 0.1 m/s of
    random horizontal speed; 0.4 rad/s topples some: the test can fail. (Before the table was a box,
    0.05 rad/s toppled 4-6 of 6: an artefact of the plane's one-corner-a-step contact. Before the release
    window, whose half-flip release leaves faster, 2.15 m/s up, the same directions stood 0.1 rad/s;
    now 0.1 rad/s with a vertical part topples 4 of the 6.)"""
    s = half_flip_release
    n = s.omega_world / np.linalg.norm(s.omega_world)
    rng = np.random.default_rng(3)
    toppled_far = 0
    for _ in range(6):
        d = rng.normal(size=3)
        d -= (d @ n) * n
        d /= np.linalg.norm(d)
        assert stands(scene, BoxState(s.position, s.R_world_box, s.velocity, s.omega_world + 0.05 * d))
        toppled_far += not stands(scene, BoxState(s.position, s.R_world_box, s.velocity, s.omega_world + 0.4 * d))
        h = rng.normal(size=3)
        h[2] = 0.0
        assert stands(scene, BoxState(s.position, s.R_world_box, s.velocity + 0.1 * h / np.linalg.norm(h),
                                      s.omega_world))
    assert toppled_far >= 2
