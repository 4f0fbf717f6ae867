"""A can in the cells (issue 13): PyBullet's collision shape and inertia, the pads' line contact, MuJoCo's
shape, and a can that neither engine lets stand where it cannot."""

from __future__ import annotations

import math

import numpy as np
import pytest

from flipopt.box import Box, BoxPose
from flipopt.physics import BoxState, rotation_about_axis
from flipopt.sim.judge import tilt_deg
from flipopt.sim.scene import PAD_LINE_M, Scene

CAN = Box.cylinder(0.066, 0.101, 0.349)  # the can of the can_scene fixture (tests/conftest.py)
Y = np.array([0.0, 1.0, 0.0])


def test_the_can_lies_on_its_side_at_its_radius_and_stays(can_scene):
    can_scene.place_box(BoxPose(0.6, 0.1, 0.3))
    can_scene.step(500)
    state = can_scene.box_state()
    assert state.position[2] == pytest.approx(0.033, abs=3e-4)
    assert state.position[:2] == pytest.approx([0.6, 0.1], abs=1e-3)  # it does not roll away from rest
    assert tilt_deg(CAN, state.R_world_box) == pytest.approx(90.0, abs=0.1)


def test_the_cell_gives_the_can_its_inertia_not_its_boxes(can_scene):
    info = can_scene.pb.getDynamicsInfo(can_scene.box_id, -1, physicsClientId=can_scene.client)
    assert info[0] == pytest.approx(0.349) and info[2] == pytest.approx(tuple(np.diag(CAN.inertia)), rel=1e-6)


def test_only_a_cell_with_a_can_gives_the_pads_the_torsion_of_their_line_contact(can_scene):
    def spinning(scene: Scene) -> list[float]:
        return [scene.pb.getDynamicsInfo(scene.robot_id, i, physicsClientId=scene.client)[7]
                for i in scene.finger_joints]

    assert spinning(can_scene) == pytest.approx([can_scene.pad_friction * PAD_LINE_M / 4] * 2)
    with Scene(Box()) as box_scene:
        assert spinning(box_scene) == [0.0, 0.0]


def test_the_can_dropped_upright_stands_in_both_engines(can_scene):
    from flipopt.sim.mujoco_landing import land

    upright = rotation_about_axis(Y, -math.pi / 2)  # the can's axis along world +z
    state = BoxState([0.6, 0.0, 0.0505 + 0.02], upright)
    can_scene.set_box_state(state)
    can_scene.step(800)
    assert can_scene.box_state().position[2] == pytest.approx(0.0505, abs=3e-4)
    track = land(CAN, state)
    final = track.states[-1]
    assert final.position[2] == pytest.approx(0.0505, abs=3e-4) and tilt_deg(CAN, final.R_world_box) < 0.1


@pytest.mark.slow
def test_a_held_can_keeps_no_stale_pad_contacts_and_leaves_the_fingers_on_its_spin(robot, monkeypatch):
    """random100_tomato_soup_can o003, planned for the pose turned by 180.1 deg (the same can; perception
    reports a lying can's yaw modulo a half turn). With Bullet's 2 cm breaking threshold kept in the hand,
    cached pad contacts whose normals lie along the can's axis held it as the pads opened: it left at
    3-8 rad/s about its other axes and landed on its side. With 1 mm while it is held it leaves within
    0.1 rad/s of a spin about the grip axis alone, and stands."""
    from flipopt.objects import catalogue_box
    from flipopt.planning import plan_flip
    from flipopt.sim.executor import execute
    from flipopt.sim.judge import judge
    from flipopt.sim.scene import SimConfig

    can = catalogue_box("ycb-tomato-soup-can")
    truth = BoxPose(0.39709, 0.276262, -3.030137)
    plan = plan_flip(BoxPose(truth.x, truth.y, truth.yaw + math.radians(180.1)), box=can, planner="ik")
    off_spin, stood, thresholds = {}, {}, []
    for held in (None, SimConfig().held_cylinder_breaking_threshold_m):
        with Scene(can, robot, SimConfig(held_cylinder_breaking_threshold_m=held)) as scene:
            real = scene.pb.setPhysicsEngineParameter

            def recording(held=held, real=real, **kw):
                thresholds.append((held, kw.get("contactBreakingThreshold")))
                return real(**kw)

            monkeypatch.setattr(scene.pb, "setPhysicsEngineParameter", recording)
            ex = execute(scene, plan.trajectory, truth)
            monkeypatch.undo()
            w_can = ex.release_state.R_world_box.T @ ex.release_state.omega_world
            off_spin[held] = float(np.hypot(w_can[0], w_can[2]))  # about the can's axis (x) and the third (z)
            stood[held] = judge(can, ex, math.degrees(plan.landing.window_top)).upright
            if held is not None:
                assert abs(w_can[1]) == pytest.approx(plan.spin, rel=0.01)
    assert SimConfig().held_cylinder_breaking_threshold_m == 0.001
    assert off_spin[None] > 2.0 and not stood[None], (off_spin, stood)
    assert off_spin[0.001] < 0.1 and stood[0.001], (off_spin, stood)
    # held: 1 mm once placed and in the hand, Bullet's 2 cm again from the separation on (the landing)
    assert [t for h, t in thresholds if h is not None] == [0.02, 0.001, 0.02]
    assert [t for h, t in thresholds if h is None] == []


def test_the_held_threshold_applies_to_cylinders_only_and_is_validated(monkeypatch):
    from flipopt.sim.scene import SimConfig

    calls: list[dict] = []
    with Scene(Box()) as box_scene:
        monkeypatch.setattr(box_scene.pb, "setPhysicsEngineParameter", lambda **kw: calls.append(kw))
        box_scene.hold_contacts(True)
        box_scene.hold_contacts(False)
        monkeypatch.undo()
        assert calls == []  # a box's contacts keep Bullet's default throughout
    for bad in (0.0, 0.1, math.nan):
        with pytest.raises(Exception, match="held_cylinder_breaking_threshold_m"):
            SimConfig(held_cylinder_breaking_threshold_m=bad)
    with pytest.raises(Exception, match="contact_breaking_threshold_m"):
        SimConfig(contact_breaking_threshold_m=-1.0)
