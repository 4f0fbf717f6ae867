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
