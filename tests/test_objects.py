"""The catalogue of built-in objects: names, the published figures, what the grasp and the flip derive from
each shape, and the objects refused by name (issue 13)."""

import json
import math
from dataclasses import replace

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from flipopt.box import Box, BoxPose
from flipopt.cli import main
from flipopt.errors import GraspError, UnknownNameError
from flipopt.grasp import CLEARANCE_M, GripperGeometry, plan_grasp
from flipopt.objects import CATALOGUE, catalogue_box, catalogue_object
from flipopt.planning import plan_flip

BOXES = [n for n, o in CATALOGUE.items() if o.shape == "box" and n != "ycb-cracker-box"]
POSE = BoxPose(0.6, 0.05, 0.4)

PUBLISHED = {  # the YCB table (Calli et al. 2015): edges [mm] and mass [g]
    "ycb-cracker-box": ({60, 158, 210}, 411), "ycb-sugar-box": ({38, 89, 175}, 514),
    "ycb-pudding-box": ({35, 110, 89}, 187), "ycb-gelatin-box": ({28, 85, 73}, 97),
    "ycb-potted-meat-can": ({50, 97, 82}, 370), "ycb-tomato-soup-can": ({66, 101}, 349),
    "ycb-master-chef-can": ({102, 139}, 414),
}


@pytest.mark.parametrize("name", sorted(PUBLISHED))
def test_the_catalogue_holds_the_published_figures(name):
    obj = catalogue_object(name)
    edges, grams = PUBLISHED[name]
    assert {round(s * 1000) for s in obj.size if s} == edges and round(obj.mass * 1000) == grams
    assert "Calli" in obj.source


def test_an_unknown_object_lists_the_names_that_exist():
    with pytest.raises(UnknownNameError) as info:
        catalogue_object("ycb-banana")
    assert "ycb-sugar-box" in str(info.value) and info.value.available == tuple(CATALOGUE)


def test_the_cans_are_cylinders_lying_on_their_side():
    soup = catalogue_box("ycb-tomato-soup-can")
    assert soup.is_cylinder and soup.size == (0.101, 0.066, 0.066) and soup.mass == 0.349


def test_the_soup_can_is_gripped_across_its_diameter_and_spins_about_it(robot):
    can = catalogue_box("ycb-tomato-soup-can")
    grasp = plan_grasp(can, POSE, robot)
    assert grasp.grip_axis == 1 and grasp.width == pytest.approx(0.066)  # across the diameter
    assert can.longest_axis == 0  # it stands on an end face
    plan = plan_flip(POSE, box=can, planner="ik")
    assert plan.landing.inside and plan.landing.width == pytest.approx(0.066)
    assert plan.landing.window_top == pytest.approx(math.atan2(0.066, 0.101))


def test_the_master_chef_can_is_refused_naming_its_diameter_and_the_stroke(robot):
    with pytest.raises(GraspError, match=r"cylinder 102 mm across.*its diameter, 0.102 m.*at most 0.090 m"):
        plan_grasp(catalogue_box("ycb-master-chef-can"), POSE, robot)


def test_the_cracker_box_is_held_above_its_centre_with_the_palm_clear_of_its_top(robot):
    """The paper's object, 158 mm tall: the WSG-50's palm (83 mm behind the tcp) would touch its top at
    its centre height, so the grasp rises until the palm clears it."""
    box = catalogue_box("ycb-cracker-box")
    grasp = plan_grasp(box, POSE, robot)
    gripper = GripperGeometry.of(robot)
    tcp_z, top_z = grasp.T_world_tcp_pick[2, 3], box.size[2]
    assert tcp_z + gripper.palm_behind_tcp == pytest.approx(top_z + CLEARANCE_M)
    assert tcp_z > 0.5 * box.size[2]  # above its centre: the centre of mass hangs below the grasp
    assert grasp.T_tcp_box[2, 3] == pytest.approx(tcp_z - 0.5 * box.size[2])  # the centre beyond the tcp (z down)


@settings(max_examples=60, deadline=None)
@given(height=st.floats(0.02, 0.25), width=st.floats(0.02, 0.08))
def test_a_grasp_clears_the_table_and_the_palm_and_holds_at_the_centre_where_that_fits(robot, height, width):
    box = Box(size=(0.26, width, height), mass=0.2)  # lying: its length the largest
    gripper = GripperGeometry.of(robot)
    grasp = plan_grasp(box, POSE, robot)
    tcp_z = grasp.T_world_tcp_pick[2, 3]
    assert tcp_z - gripper.fingertip_beyond_tcp >= CLEARANCE_M - 1e-12  # the fingertips above the table
    assert tcp_z + gripper.palm_behind_tcp >= height + CLEARANCE_M - 1e-12  # the palm above the top
    centre_fits = (0.5 * height >= gripper.fingertip_beyond_tcp + CLEARANCE_M
                   and 0.5 * height + gripper.palm_behind_tcp >= height + CLEARANCE_M)
    assert (tcp_z == pytest.approx(0.5 * height)) == centre_fits


@pytest.mark.parametrize("name", BOXES)
def test_the_grasp_and_the_flip_follow_from_each_shape(robot, name):
    box = catalogue_box(name)
    grasp = plan_grasp(box, POSE, robot)
    horizontal = box.size[:2]
    assert box.size[grasp.grip_axis] == min(horizontal) <= GripperGeometry.of(robot).stroke
    assert box.longest_axis != grasp.grip_axis  # it stands on the face normal to its longest edge


def test_a_catalogue_box_flips_within_the_contract():
    plan = plan_flip(POSE, box="ycb-sugar-box", planner="ik")
    assert plan.request.box == catalogue_box("ycb-sugar-box")
    assert plan.landing.inside and plan.diagnostics.residuals["max_velocity_ratio"] <= 0.9 * 1.002


AT_TARGET = {"default-box": "random200", "ycb-sugar-box": "random100_sugar_box"}
"""The boxes that stand at least 90 % of their own problem set in the cell (docs/objects.md; the default
box 194/200, the sugar box 100/100), by that set: the others fall short, so for them the test asks for the
landing the plan promised, not the outcome."""


@pytest.mark.slow
@pytest.mark.parametrize("name", [*BOXES, "ycb-tomato-soup-can"])
def test_every_catalogue_box_lands_as_planned_in_the_cell(name):
    from flipopt.run import run_flip

    run = run_flip(POSE, box=catalogue_box(name), noise_sigma=0.001)
    assert run.verdict.first_contact_tilt_deg == pytest.approx(run.plan.predicted_landing.tilt_deg, abs=1.0)
    assert not run.verdict.bounced


@pytest.mark.slow
@pytest.mark.parametrize("name", sorted(AT_TARGET))
def test_the_boxes_that_stand_most_often_stand_on_most_of_their_first_ten_poses(name):
    """A rate, not one pose: a landing at the edge of the standing band goes either way (the default box
    at POSE lands as planned, first contact 19.7 deg against 19.6, and tips, as 6 of random200's 200 do), so
    one pose cannot tell a regression from a marginal landing. At least 8 of the first 10 poses of the box's
    own set stand (a box that stands 90 % of the time does so with probability 0.93)."""
    from flipopt.run import run_flip
    from flipopt.scenario import load_problem_set

    poses = [pose for _, pose in load_problem_set(AT_TARGET[name]).poses[:10]]
    stood = [run_flip(pose, box=catalogue_box(name), noise_sigma=0.001).success for pose in poses]
    assert sum(stood) >= 8, stood


def test_the_flip_command_takes_an_object_by_name(tmp_path, capsys):
    # the sugar box's release is solved once for the test above (the store is shared)
    assert main(["flip", "--x", "0.6", "--y", "0.05", "--yaw", "0.4", "--object", "ycb-sugar-box", "--planner",
                 "ruckig", "--out", str(tmp_path)]) == 0
    assert json.loads((tmp_path / "flip.json").read_text())["box"]["size_m"] == [0.175, 0.038, 0.089]
    assert main(["flip", "--x", "0.6", "--y", "0.05", "--object", "ycb-soup", "--out", str(tmp_path)]) == 2
    assert "object 'ycb-soup' does not exist" in capsys.readouterr().err


def test_the_flip_command_moves_the_centre_of_mass_of_any_object(tmp_path, capsys):
    from flipopt.cli.common import object_of as _object_of
    from flipopt.cli.parser import build_parser

    def parsed(*extra):
        return _object_of(build_parser().parse_args(["flip", "--x", "0.6", "--y", "0.05", *extra]))

    assert parsed("--com-offset=-0.02,0,-0.01").com_offset == (-0.02, 0.0, -0.01)  # the default box
    assert parsed("--object", "ycb-sugar-box", "--com-offset", "0.02,0,0") == replace(
        catalogue_box("ycb-sugar-box"), com_offset=(0.02, 0.0, 0.0))
    assert parsed("--box", "0.2,0.05,0.08", "--mass", "0.3", "--com-offset", "0,0,0.01").has_com_offset
    assert main(["flip", "--x", "0.6", "--y", "0.05", "--com-offset", "0.3,0,0", "--out", str(tmp_path)]) == 2
    assert "puts the centre of mass outside the box 200 x 50 x 80 mm" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        main(["flip", "--x", "0.6", "--y", "0.05", "--com-offset", "0.02,0"])
    assert "must be 3 lengths" in capsys.readouterr().err


def test_the_flip_command_takes_a_custom_box_or_cylinder(tmp_path, capsys):
    assert main(["flip", "--x", "0.6", "--y", "0.05", "--yaw", "0.4", "--cylinder", "0.066,0.101", "--mass", "0.349",
                 "--planner", "ruckig", "--out", str(tmp_path)]) == 0
    box = json.loads((tmp_path / "flip.json").read_text())["box"]
    assert box["shape"] == "cylinder" and box["size_m"] == [0.101, 0.066, 0.066] and box["mass_kg"] == 0.349
    capsys.readouterr()
    assert main(["flip", "--x", "0.6", "--y", "0.05", "--box", "0.2,0.05,0.08", "--out", str(tmp_path)]) == 2
    assert "--box needs --mass KG" in capsys.readouterr().err
    assert main(["flip", "--x", "0.6", "--y", "0.05", "--mass", "0.3", "--out", str(tmp_path)]) == 2
    assert "give them with --box L,W,H or --cylinder D,L" in capsys.readouterr().err
    assert main(["flip", "--x", "0.6", "--y", "0.05", "--cylinder", "0.09,0.07", "--mass", "0.3",
                 "--out", str(tmp_path)]) == 2
    assert "no longer than it is wide" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        main(["flip", "--x", "0.6", "--y", "0.05", "--cylinder", "0.066", "--mass", "0.3"])
    assert "must be 2 lengths" in capsys.readouterr().err
