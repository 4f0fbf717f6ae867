"""Does the MuJoCo landing tell the truth? Free flight against the physics model, a flat drop, an
upright box, the contact's stiffness, landings inside and outside the window, and (slow) the standing
range of first-contact tilt against PyBullet's."""

import math

import mujoco  # a dependency of flipopt: these tests never skip
import numpy as np
import pytest

from flipopt.box import Box
from flipopt.errors import InvalidValueError
from flipopt.physics import BoxState, FlipSpec, rotation_about_axis, simulate_flight, solve_release
from flipopt.sim.judge import judge_track, tilt_deg
from flipopt.sim.mujoco_landing import (
    MujocoConfig,
    box_state,
    build_model,
    judge_landing,
    land,
    penetration,
    set_box_state,
)


BOX = Box()


def ideal_release(aim=0.9, height=0.26, vz=0.46, spin_factor=1.0):
    """A quarter-flip release of the lying box landing at ``aim`` of the window top, its spin scaled."""
    s = solve_release(BOX, FlipSpec("quarter", aim=aim), height, np.eye(3), vertical_velocity=vz,
                      release_xy=(0.6, 0.3)).release_state
    return BoxState(s.position, s.R_world_box, s.velocity, s.omega_world * spin_factor)


def step(model, data, seconds):
    for _ in range(round(seconds / model.opt.timestep)):
        mujoco.mj_step(model, data)


def test_free_flight_of_a_spinning_box_matches_the_physics_model():
    """0.4 s of a box spinning about all three axes: RK4 keeps to the model's Euler-equation flight."""
    state = BoxState([0.6, 0.3, 1.0], rotation_about_axis([1, 2, 3], 0.7), [0.1, -0.05, 1.5], [0.3, 5.5, 0.5])
    model = build_model(BOX)
    data = mujoco.MjData(model)
    set_box_state(model, data, state)
    step(model, data, 0.4)
    sim, expected = box_state(data), simulate_flight(BOX, state).state_at(0.4)
    assert data.ncon == 0
    assert np.linalg.norm(sim.position - expected.position) < 1e-5  # 0.01 mm
    R = sim.R_world_box.T @ expected.R_world_box
    assert math.degrees(math.acos(min(1.0, (np.trace(R) - 1) / 2))) < 1e-3
    assert np.linalg.norm(sim.omega_world - expected.omega_world) < 1e-6


def test_euler_at_a_millisecond_would_drift_from_the_model():
    """Why the integrator is RK4: MuJoCo's default (semi-implicit Euler, 1 ms) is 2 mm off after 0.4 s."""
    state = BoxState([0.6, 0.3, 1.0], np.eye(3), [0.0, 0.0, 1.5], [0.0, 5.5, 0.0])
    config = MujocoConfig(time_step_s=1e-3, integrator="Euler", contact_time_constant_s=2e-3)
    model = build_model(BOX, config=config)
    data = mujoco.MjData(model)
    set_box_state(model, data, state)
    step(model, data, 0.4)
    error = np.linalg.norm(box_state(data).position - simulate_flight(BOX, state).state_at(0.4).position)
    assert error > 1.5e-3


def test_a_box_dropped_flat_stays_flat_and_rests_on_the_table():
    track = land(BOX, BoxState([0.6, 0.3, 0.2], np.eye(3)))
    verdict = judge_track(BOX, track)
    final = track.states[-1]
    assert tilt_deg(BOX, final.R_world_box) == pytest.approx(90.0, abs=0.1)
    assert final.position[2] == pytest.approx(0.04, abs=2e-4)
    assert verdict.at_rest and not verdict.bounced and not verdict.upright
    assert track.t[-1] < 1.5  # stopped once at rest, well before the 4 s cap


def test_an_upright_box_stays_upright():
    R = rotation_about_axis([0, 1, 0], math.pi / 2)  # the long (x) axis vertical
    verdict = judge_landing(BOX, BoxState([0.6, 0.3, 0.1005], R))
    assert verdict.upright and verdict.final_tilt_deg < 0.1


@pytest.mark.parametrize("speed", [2.0, 3.0, 4.0])
def test_a_corner_impact_sinks_at_most_a_millimetre(speed):
    """The box falling corner first, long axis 20 deg from vertical, arriving at every phase of a step."""
    R = rotation_about_axis([0, 1, 0], -math.radians(70.0))
    lowest = float(np.min((BOX.corners() @ R.T)[:, 2]))
    model = build_model(BOX)
    deepest = 0.0
    for phase in np.linspace(0.0, 1.0, 4, endpoint=False):
        data = mujoco.MjData(model)
        start = 0.002 + phase * speed * model.opt.timestep
        set_box_state(model, data, BoxState([0.5, 0.0, start - lowest], R, [0.0, 0.0, -speed]))
        for _ in range(round(0.1 / model.opt.timestep)):
            mujoco.mj_step(model, data)
            deepest = max(deepest, penetration(data))
    assert 0.0 < deepest <= 1.1e-3  # 0.53, 0.85 and 1.05 mm over eight phases (docs/simulation.md)


@pytest.mark.parametrize("aim", [0.8, 0.9, 1.0])
def test_releases_in_the_middle_of_the_window_stand(aim):
    verdict = judge_landing(BOX, ideal_release(aim), window_top_deg=math.degrees(math.atan(0.08 / 0.20)))
    assert verdict.upright, verdict.reason


@pytest.mark.parametrize("aim", [0.3, 0.5])
def test_releases_far_below_the_window_top_over_rotate_and_fall(aim):
    verdict = judge_landing(BOX, ideal_release(aim))
    assert not verdict.upright and verdict.final_tilt_deg > 45.0


def test_the_default_contact_stands_a_landing_the_stiff_one_does_not():
    """MuJoCo's default contact (solref 0.02 1) stands a box landing 8 deg from upright, which
    overrotates and falls in the stiff model (and in PyBullet): why the contact is stiffened."""
    state = ideal_release(spin_factor=1.155)
    flight = simulate_flight(BOX, state)
    assert tilt_deg(BOX, flight.contact_state.R_world_box) == pytest.approx(8.0, abs=1.5)
    lenient = MujocoConfig(time_step_s=1e-3, integrator="Euler", contact_time_constant_s=0.02,
                           contact_damping_ratio=1.0)
    assert judge_landing(BOX, state, config=lenient).upright
    assert not judge_landing(BOX, state).upright


def test_the_track_starts_at_the_hand_over_and_is_judged_at_the_cells_instant():
    state = BoxState([0.6, 0.3, 0.5], np.eye(3), [0.0, 0.0, 0.0], [0.0, 1.0, 0.0])  # never rests (spins)
    config = MujocoConfig(settle_s=0.5)
    track = land(BOX, state, config=config, start_time_s=2.004, release_time_s=2.0)
    assert track.t[0] == pytest.approx(2.006) and track.t[-1] == pytest.approx(2.5)
    assert not track.touching_robot.any() and track.on_table.any()


def test_a_contact_softer_than_the_step_allows_is_refused():
    with pytest.raises(InvalidValueError, match="at least two time steps"):
        MujocoConfig(time_step_s=1e-3, contact_time_constant_s=1e-3)
    with pytest.raises(InvalidValueError, match="integrator"):
        MujocoConfig(integrator="Verlet")


HALF_FLIP_RELEASE = BoxState(
    [-0.33926044084405094, -0.7793602255362665, 0.3536860667573526],
    [[-0.2762063393172776, -0.4275832882270591, 0.860745368706614],
     [-0.13064641135914795, 0.9039759574396522, 0.40713509253077224],
     [-0.9521772804052431, -2.1443630696630206e-16, -0.305546112199247]],
    [-0.0007905831805533614, -0.003048479036704868, 2.1477767512468082],
    [-1.9767906005130989, 4.179235309139584, -1.3561151138897356e-15])
"""The default planner's ideal half-flip release for random100's r001 (``flipopt bench --flip half``): it
lands on an edge, level to 1e-6 mm, at 3.07 m/s, 21.3 deg from upright."""


def landing_phases(state, n=5):
    """``state`` flown ahead by n fractions of a millisecond (the cell's step): the same landing,
    reaching the table at n different phases of a step."""
    flight = simulate_flight(BOX, state)
    return [flight.state_at(tau) for tau in np.arange(n) * 1e-3 / n]


def test_a_level_edge_lands_on_both_corners_at_once_at_every_phase_of_the_step():
    """MuJoCo's box-plane contact takes both corners of the landing edge in the same step and the half
    flip stands whatever the phase; PyBullet's plane takes one corner first (the slow test below)."""
    model = build_model(BOX)
    for state in landing_phases(HALF_FLIP_RELEASE):
        data = mujoco.MjData(model)
        set_box_state(model, data, state)
        while data.ncon == 0:
            mujoco.mj_step(model, data)
        assert data.ncon == 2
        assert judge_landing(BOX, state).upright


@pytest.mark.slow
def test_the_box_table_takes_a_level_edge_along_its_length_whatever_the_phase():
    """Why the cell's table is a box, not PyBullet's plane (docs/simulation.md): the plane reported one
    contact point at a level edge's first contact, which threw the box into an off-axis spin, and whether a
    half flip stood then depended on the phase of the step at which it arrived. The box table takes the edge
    at two points at every phase, and the half flip stands at every phase."""
    from flipopt.sim.scene import Scene

    first_points, stood = [], []
    with Scene(BOX) as scene:
        scene.reset_arm(scene.robot.description.perception_q)
        for state in landing_phases(HALF_FLIP_RELEASE, 10):
            scene.set_box_state(state)
            scene.step()  # contact points are those of the last step
            while not scene.box_touches("table"):
                scene.step()
            first_points.append(len(scene.pb.getContactPoints(scene.box_id, scene.table_id,
                                                                physicsClientId=scene.client)))
            scene.step(3500)
            stood.append(tilt_deg(BOX, scene.box_state().R_world_box) < 10.0)
    assert set(first_points) == {2}
    assert all(stood), stood


@pytest.mark.slow
@pytest.mark.parametrize("height, vz", [(0.26, 0.46), (0.40, 1.2)])
def test_the_standing_range_of_tilt_is_pybullets(height, vz):
    """Ideal releases whose spin is scaled 0.86-1.06 (first contact 15-30 deg) land in both engines:
    the verdicts agree on every release but at most one at the edges of the standing range."""
    from flipopt.sim.scene import Scene

    factors = np.round(np.arange(0.86, 1.061, 0.01), 3)
    states = [ideal_release(0.9, height, vz, f) for f in factors]
    with Scene(BOX) as scene:
        scene.reset_arm(scene.robot.description.perception_q)
        pybullet = []
        for s in states:
            scene.set_box_state(s)
            scene.step(3000)
            pybullet.append(tilt_deg(BOX, scene.box_state().R_world_box) < 10.0)
    mujoco_verdicts = [judge_landing(BOX, s).upright for s in states]
    assert sum(pybullet) >= 5  # a range, not a point
    assert sum(a != b for a, b in zip(pybullet, mujoco_verdicts, strict=True)) <= 1


def benchmark_task(engine):
    from flipopt.bench.tasks import BenchTask
    from flipopt.box import BoxPose

    return BenchTask("one", "ik", BoxPose(0.55, 0.05, 0.2), simulate=True, perceive=False, engine=engine)


def test_a_benchmark_task_is_judged_by_both_engines():
    """One simulated flip (planned for the true pose): PyBullet's cell plays it and judges it; MuJoCo
    lands the box from the release PyBullet measured and from the plan's."""
    from flipopt.bench.tasks import run_task

    row = run_task(benchmark_task("both"))
    assert row.solved and (row.sim_success, row.mujoco_success, row.mujoco_ideal_success) == ("true", "true", "true")
    with pytest.raises(InvalidValueError, match="engine"):
        benchmark_task("bullet")


@pytest.mark.slow
def test_with_mujoco_alone_pybullets_verdict_is_left_empty():
    from flipopt.bench.tasks import run_task

    row = run_task(benchmark_task("mujoco"))
    assert (row.sim_success, row.final_tilt_deg) == ("", "")
    assert (row.mujoco_success, row.mujoco_ideal_success) == ("true", "true")
