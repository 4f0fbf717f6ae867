"""A box whose centre of mass is off its centre in both engines: PyBullet's inertial frame and MuJoCo's
inertial element put the mass where the model does, the states read back are the centre's, free flight
follows the physics model's, and an upright box on its heavy end stands where its light end would fall."""

from __future__ import annotations

import math

import mujoco  # a dependency of flipopt: these tests never skip
import numpy as np
import pytest

from flipopt.box import Box
from flipopt.physics import BoxState, rotation_about_axis, simulate_flight, window_top_upright
from flipopt.sim.judge import tilt_deg
from flipopt.sim.mujoco_landing import box_state, build_model, set_box_state
from flipopt.sim.scene import Scene

SIZE, MASS = (0.20, 0.05, 0.08), 0.2
OFFSET = (0.02, 0.005, 0.01)  # a product of inertia on each pair of axes but one
BOX = Box(SIZE, MASS, com_offset=OFFSET)
Y = np.array([0.0, 1.0, 0.0])
FAR = [3.0, 3.0, 1.5]  # in the air, far from the arm and above the table


def _spinning(position=FAR) -> BoxState:
    return BoxState(position, rotation_about_axis([0.3, 1.0, 0.2], 0.7), [0.1, -0.2, 0.5], [0.5, 4.0, -1.0])


@pytest.fixture(scope="module")
def offset_scene():
    with Scene(BOX) as scene:
        yield scene


def test_pybullet_holds_the_mass_at_the_centre_of_mass_with_the_principal_moments(offset_scene):
    pb = offset_scene.pb
    info = pb.getDynamicsInfo(offset_scene.box_id, -1, physicsClientId=offset_scene.client)
    assert info[0] == pytest.approx(MASS)
    assert info[2] == pytest.approx(tuple(np.linalg.eigvalsh(BOX.inertia)), rel=1e-9)
    assert info[3] == pytest.approx(OFFSET, abs=1e-12)  # the inertial frame's position in the box frame


def test_pybullet_reads_back_the_centre_it_was_given(offset_scene):
    state = _spinning()
    offset_scene.set_box_state(state)
    back = offset_scene.box_state()
    assert np.allclose(back.position, state.position, atol=1e-12)
    assert np.allclose(back.R_world_box, state.R_world_box, atol=1e-9)
    assert np.allclose(back.velocity, state.velocity, atol=1e-12)
    assert np.allclose(back.omega_world, state.omega_world, atol=1e-12)
    lo, hi = offset_scene.pb.getAABB(offset_scene.box_id, -1, physicsClientId=offset_scene.client)
    assert np.allclose(0.5 * (np.array(lo) + np.array(hi)), state.position, atol=1e-6)  # the shape is at the centre


def test_pybullet_flies_the_box_about_its_centre_of_mass(offset_scene):
    """0.3 s in the air: within Bullet's semi-implicit step of gravity (g dt t / 2 = 1.5 mm) of the model's
    flight, which is more than a centimetre from the same box's flight at uniform density."""
    state = _spinning()
    offset_scene.set_box_state(state)
    offset_scene.step(300)
    expected = simulate_flight(BOX, state).state_at(0.3)
    uniform = simulate_flight(Box(SIZE, MASS), state).state_at(0.3)
    sim = offset_scene.box_state()
    assert np.linalg.norm(sim.position - expected.position) < 2e-3
    assert np.linalg.norm(sim.omega_world - expected.omega_world) < 5e-3
    assert np.linalg.norm(uniform.position - expected.position) > 1e-2


def test_mujoco_flies_the_box_about_its_centre_of_mass():
    state = _spinning()
    model = build_model(BOX)
    data = mujoco.MjData(model)
    set_box_state(model, data, state)
    for _ in range(round(0.3 / model.opt.timestep)):
        mujoco.mj_step(model, data)
    sim, expected = box_state(data), simulate_flight(BOX, state).state_at(0.3)
    assert data.ncon == 0
    assert np.linalg.norm(sim.position - expected.position) < 1e-6
    assert np.linalg.norm(sim.omega_world - expected.omega_world) < 1e-6


@pytest.mark.parametrize("engine", ["pybullet", "mujoco"])
def test_tilted_within_the_heavy_ends_window_it_stands_the_light_ends_it_falls(engine):
    """Set down at rest on an edge, tilted 25 deg: inside the heavy end's window (about 30 deg, centre of
    mass 70 mm over the face) and outside the light end's (about 15 deg): only the heavy end stands."""
    box = Box(SIZE, MASS, com_offset=(0.03, 0.0, 0.0))
    tilt = math.radians(25.0)
    final = {}
    for up in (-1, 1):  # box x down (the heavy end on the table), box x up
        R_up = rotation_about_axis(Y, -up * math.pi / 2)
        assert (window_top_upright(box, R_up, Y) > tilt) == (up == -1)
        R = rotation_about_axis(Y, -tilt) @ R_up
        state = BoxState([0.6, 0.2, 0.0], R)
        lowest = float((state.corners_world(box)[:, 2]).min())
        state = BoxState([0.6, 0.2, 1e-4 - lowest], R)
        if engine == "pybullet":
            with Scene(box) as scene:
                scene.set_box_state(state)
                scene.step(1500)
                final[up] = scene.box_state()
        else:
            model = build_model(box)
            data = mujoco.MjData(model)
            set_box_state(model, data, state)
            for _ in range(round(1.5 / model.opt.timestep)):
                mujoco.mj_step(model, data)
            final[up] = box_state(data)
    assert tilt_deg(box, final[-1].R_world_box) < 2.0
    assert tilt_deg(box, final[1].R_world_box) > 80.0


def test_a_flip_from_the_cameras_estimate_plans_without_the_unseen_offset_and_the_cell_keeps_it(tmp_path):
    """Perception in the loop: the plan drops the horizontal part of the offset (the camera cannot tell
    the ends apart), the cell flies the box as it is, and flip.json says which was which."""
    import json

    from flipopt.box import BoxPose
    from flipopt.run import run_flip

    heavy = Box(SIZE, MASS, com_offset=(0.025, 0.0, 0.005))
    run = run_flip(BoxPose(0.6, 0.1, 0.3), box=heavy, planner="ik", out_dir=tmp_path)
    assert run.plan.request.box.com_offset == (0.0, 0.0, 0.005)
    doc = json.loads((tmp_path / "flip.json").read_text())
    assert doc["box"]["com_offset_m"] == [0.0, 0.0, 0.005]
    assert doc["sim"]["cell"]["com_offset_m"] == [0.025, 0.0, 0.005]


@pytest.mark.slow
@pytest.mark.parametrize("planner", ["ik", "opt"])
def test_a_box_heavy_at_one_end_planned_for_it_lands_that_end_at_its_aim_and_stands(planner):
    """From the true pose (no camera), the plan lands the heavy end at 0.9 of its 28 deg window; the cell
    shows that first contact and the box standing."""
    from flipopt.box import BoxPose
    from flipopt.run import run_flip

    heavy = Box(SIZE, MASS, com_offset=(0.025, 0.0, 0.0))
    run = run_flip(BoxPose(0.435172, -0.496473, -1.871333), box=heavy, planner=planner, perceive=False)  # r000
    assert run.plan.predicted_landing.window_deg[1] == pytest.approx(math.degrees(math.atan2(0.04, 0.075)), abs=1e-6)
    assert run.verdict.first_contact_tilt_deg == pytest.approx(run.plan.predicted_landing.tilt_deg, abs=1.0)
    assert run.verdict.upright
