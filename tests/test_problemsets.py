"""The generated problem sets: the generator reproduces the shipped files byte for byte, and each set is
what its header says."""

import math

import numpy as np
import pytest

from flipopt.problemsets import GENERATED, MEASURED_REACH_M, main
from flipopt.resources import data_dir
from flipopt.scenario import load_problem_set


@pytest.mark.parametrize("generate", GENERATED, ids=[g.__name__ for g in GENERATED])
def test_generator_reproduces_the_shipped_file(generate):
    problem_set = generate()
    assert problem_set.toml() == (data_dir("problems") / f"{problem_set.name}.toml").read_text()


def test_command_writes_every_generated_set(tmp_path, capsys):
    assert main(["--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    for generate in GENERATED:
        path = tmp_path / f"{generate().name}.toml"
        assert path.read_bytes() == (data_dir("problems") / path.name).read_bytes() and f"wrote {path}\n" in out


def test_random_sets_are_the_seeded_draws():
    rng = np.random.default_rng(0)
    r, a, yaw = rng.uniform(0.45, 0.78, 200), rng.uniform(-2.36, 2.36, 200), rng.uniform(-math.pi, math.pi, 200)
    random200, random100 = load_problem_set("random200"), load_problem_set("random100")
    assert [p for p, _ in random200.poses] == [f"r{i:03d}" for i in range(200)]
    for i, (_, pose) in enumerate(random200.poses):
        assert (pose.x, pose.y, pose.yaw) == pytest.approx((r[i] * math.cos(a[i]), r[i] * math.sin(a[i]), yaw[i]),
                                                           abs=5e-7)
    assert random100.poses == random200.poses[:100]


def test_axis_aligned_yaws_lie_along_the_world_axes():
    poses = load_problem_set("axis_aligned").poses
    assert len(poses) == 40
    off = [math.remainder(pose.yaw, math.pi / 2) for _, pose in poses]
    assert sum(o == 0.0 for o in off) == 24  # exactly 0, pi/2, pi, -pi/2
    assert sorted(round(abs(o), 9) for o in off if o != 0.0) == [1e-3] * 16
    quarter = [round(pose.yaw / (math.pi / 2)) % 4 for _, pose in poses]
    assert [quarter.count(q) for q in range(4)] == [10, 10, 10, 10]
    assert all(0.45 <= math.hypot(p.x, p.y) <= 0.78 and abs(math.atan2(p.y, p.x)) <= 2.36 for _, p in poses)


def test_hard_poses_lie_at_the_edge_but_inside_the_measured_reach():
    poses = dict(load_problem_set("hard").poses)
    assert len(poses) == 40
    radius = {pid: math.hypot(p.x, p.y) for pid, p in poses.items()}
    azimuth = {pid: abs(math.atan2(p.y, p.x)) for pid, p in poses.items()}
    assert all(MEASURED_REACH_M[0] + 0.005 < r < MEASURED_REACH_M[1] - 0.005 for r in radius.values())
    inner = [pid for pid in poses if pid.startswith("inner") or pid in {f"corner0{i}" for i in range(5)}]
    outer = [pid for pid in poses if pid.startswith("outer") or pid in {f"corner0{i}" for i in range(5, 10)}]
    assert len(inner) == len(outer) == 15
    assert all(radius[p] <= 0.45 for p in inner) and all(radius[p] >= 0.78 for p in outer)
    assert all(2.30 <= azimuth[p] <= 2.36 for p in poses if p.startswith(("side", "corner")))


def test_hard_set_extremes_are_planned():
    from flipopt.planning import plan_flip

    poses = dict(load_problem_set("hard").poses)
    for pick in (min, max):
        pose = poses[pick(poses, key=lambda pid: math.hypot(poses[pid].x, poses[pid].y))]
        assert plan_flip(pose, planner="ik").trajectory.duration > 0


def test_place_targets_lie_where_the_header_says():
    from flipopt.problemsets import AZIMUTH_RAD, PLACE_DISTANCE_M, PLACE_RADIUS_M

    place, random200 = load_problem_set("place100"), load_problem_set("random200")
    assert place.poses == random200.poses[:100] and set(place.land_at) == {p for p, _ in place.poses}
    for pid, pose in place.poses:
        tx, ty = place.land_at[pid]
        assert PLACE_DISTANCE_M[0] <= math.hypot(tx - pose.x, ty - pose.y) <= PLACE_DISTANCE_M[1]
        assert PLACE_RADIUS_M[0] <= math.hypot(tx, ty) <= PLACE_RADIUS_M[1]
        assert abs(math.atan2(ty, tx)) <= AZIMUTH_RAD


def test_every_catalogue_object_the_gripper_holds_has_a_set():
    from flipopt.problemsets import OBJECT_SETS, held_objects

    assert OBJECT_SETS == held_objects()
    assert "ycb-master-chef-can" not in OBJECT_SETS  # too wide for the stroke


@pytest.mark.parametrize("name", ["ycb-sugar-box", "ycb-gelatin-box", "ycb-tomato-soup-can"])
def test_an_object_set_holds_its_object_at_poses_it_can_be_picked_from(name):
    from flipopt.objects import catalogue_box
    from flipopt.problemsets import AZIMUTH_RAD, PICK_MARGIN_M, object_set_name, pick_radius_band

    problems = load_problem_set(object_set_name(name))
    assert problems.base.box == catalogue_box(name) and len(problems.poses) == 100
    inner, outer = pick_radius_band(name)
    assert MEASURED_REACH_M[0] - 0.02 < inner - PICK_MARGIN_M < outer + PICK_MARGIN_M < MEASURED_REACH_M[1] + 0.02
    radius = [math.hypot(p.x, p.y) for _, p in problems.poses]
    assert inner <= min(radius) < inner + 0.02 and outer - 0.02 < max(radius) <= outer
    assert all(abs(math.atan2(p.y, p.x)) <= AZIMUTH_RAD for _, p in problems.poses)
    # its own poses: none is one of random100's
    random100 = {(round(p.x, 6), round(p.y, 6)) for _, p in load_problem_set("random100").poses}
    assert not random100 & {(round(p.x, 6), round(p.y, 6)) for _, p in problems.poses}


def test_an_object_sets_nearest_and_farthest_poses_are_planned():
    from flipopt.planning import plan_flip

    problems = load_problem_set("random100_tomato_soup_can")
    poses = dict(problems.poses)
    for pick in (min, max):
        pose = poses[pick(poses, key=lambda pid: math.hypot(poses[pid].x, poses[pid].y))]
        assert plan_flip(pose, box=problems.base.box, planner="ik").trajectory.duration > 0
