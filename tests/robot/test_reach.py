"""The reach band measured with the IK: the planners' own IK reaches its edges from just inside and the
check refuses just outside, for the iiwa at the origin and on a moved, turned base and for the Panda; the
band is kept per robot and heights in memory and on disk; every shipped problem set lies inside it."""

from __future__ import annotations

import math
import shutil
from types import SimpleNamespace

import numpy as np
import pytest

from flipopt.box import Box, BoxPose
from flipopt.errors import UnreachableError
from flipopt.grasp import plan_grasp, reference_closing_direction
from flipopt.planners.keyposes import key_configurations
from flipopt.problemsets import MEASURED_REACH_M
from flipopt.resources import data_dir
from flipopt.robot import reach
from flipopt.robot.ik import PoseIK
from flipopt.robot.model import RobotDescription, RobotModel
from flipopt.robot.reach import ReachBand, ReachBands, band_key, check_top_down_reach, measure_band
from flipopt.scenario import load_problem_set



def _turn(yaw: float, xyz=(0.0, 0.0, 0.0)) -> np.ndarray:
    T = np.eye(4)
    T[:2, :2] = [[math.cos(yaw), -math.sin(yaw)], [math.sin(yaw), math.cos(yaw)]]
    T[:3, 3] = xyz
    return T


def _heights(grasp) -> tuple[float, float]:
    return float(grasp.T_world_tcp_pick[2, 3]), float(grasp.T_world_tcp_above[2, 3])


def _planners_ik_reaches(robot: RobotModel, ik: PoseIK, radius: float, azimuth: float, turn: float,
                         heights: tuple[float, float]) -> bool:
    """Whether the planners' key poses (flipopt.planners.keyposes, seeded from the home posture) reach a
    top-down pick ``radius`` [m] from the base axis at ``azimuth`` [rad] about it (from the base's x axis),
    the pads closing ``turn`` [rad] from across the arm's plane, at tcp heights (pick, above) [m]."""
    return _planners_ik_error(robot, ik, radius, azimuth, turn, heights) is None


def _planners_ik_error(robot: RobotModel, ik: PoseIK, radius: float, azimuth: float, turn: float,
                       heights: tuple[float, float]) -> UnreachableError | None:
    """The key poses' refusal of the pick of :func:`_planners_ik_reaches`, or None when they reach it."""
    base = robot.T_world_base
    world_azimuth = azimuth + math.atan2(base[1, 0], base[0, 0])
    x, y = base[0, 3] + radius * math.cos(world_azimuth), base[1, 3] + radius * math.sin(world_azimuth)
    closing = reference_closing_direction(x - base[0, 3], y - base[1, 3])
    c, s = math.cos(turn), math.sin(turn)
    closing = np.array([c * closing[0] - s * closing[1], s * closing[0] + c * closing[1], 0.0])
    approach = np.array([0.0, 0.0, -1.0])
    pick = np.eye(4)
    pick[:3, :3] = np.column_stack([np.cross(closing, approach), closing, approach])
    pick[:3, 3] = [x, y, heights[0]]
    above = pick.copy()
    above[2, 3] = heights[1]
    grasp = SimpleNamespace(box_pose=BoxPose(x, y, 0.0), T_world_tcp_pick=pick, T_world_tcp_above=above)
    try:
        key_configurations(robot, ik, grasp, np.array(robot.description.home_q))  # type: ignore[arg-type]
    except UnreachableError as exc:
        return exc
    return None


def _assert_refused(robot: RobotModel, x: float, y: float, heights, band: ReachBand, end: str) -> None:
    with pytest.raises(UnreachableError) as info:
        check_top_down_reach(robot, x, y, heights)
    error = info.value
    distance = math.hypot(x - robot.T_world_base[0, 3], y - robot.T_world_base[1, 3])
    assert (error.status, error.binding) == ("out_of_reach", "reach")
    assert error.value == pytest.approx(distance, abs=1e-12)
    assert error.limit == (band.inner_m if end == "inner" else band.outer_m)
    assert f"top-down picks reach {band.describe()} from the base axis (measured with the IK" in str(error)


# ----- the iiwa ---------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def iiwa_heights(robot):
    return _heights(plan_grasp(Box(), BoxPose(0.6, 0.0, 0.0), robot))


def test_the_iiwa_band_is_the_one_the_planners_ik_reaches(robot, iiwa_heights):
    band = ReachBands.of(robot).band(robot, iiwa_heights)
    assert band.inner_m == pytest.approx(0.418, abs=0.002) and band.outer_m == pytest.approx(0.817, abs=0.002)
    assert band.describe() == "0.418-0.817 m"  # each end rounded into the band
    assert band.describe() == "{:.3f}-{:.3f} m".format(*MEASURED_REACH_M)  # what every planner plans (the sweep)
    ik = PoseIK(robot)
    for azimuth, turn in [(0.0, 0.0), (1.2, 0.7), (-2.3, -1.5), (2.36, math.pi / 2)]:
        for radius in (band.inner_m + 0.0015, band.outer_m - 0.0015):
            assert _planners_ik_reaches(robot, ik, radius, azimuth, turn, iiwa_heights), (radius, azimuth, turn)
    for azimuth in (0.0, 1.2, -2.3):
        for end, radius in (("inner", band.inner_m - 0.002), ("outer", band.outer_m + 0.002)):
            _assert_refused(robot, radius * math.cos(azimuth), radius * math.sin(azimuth), iiwa_heights, band, end)


def test_plan_grasp_refuses_just_outside_and_grasps_just_inside(robot, iiwa_heights):
    band = ReachBands.of(robot).band(robot, iiwa_heights)
    for yaw in (0.0, 1.0, -2.0):
        plan_grasp(Box(), BoxPose(band.inner_m + 0.001, 0.0, yaw), robot)
        plan_grasp(Box(), BoxPose(0.0, -(band.outer_m - 0.001), yaw), robot)
        with pytest.raises(UnreachableError, match="closer than the arm can reach"):
            plan_grasp(Box(), BoxPose(band.inner_m - 0.002, 0.0, yaw), robot)
        with pytest.raises(UnreachableError, match="beyond the arm's reach"):
            plan_grasp(Box(), BoxPose(0.0, -(band.outer_m + 0.002), yaw), robot)


@pytest.mark.parametrize("T_world_base", [_turn(2.0, (0.35, -0.25, 0.0)), _turn(-0.8, (-0.2, 0.4, 0.06))],
                         ids=["turned", "turned-and-raised"])
def test_a_moved_turned_base_has_its_own_band_and_the_ik_agrees(robot, iiwa_heights, T_world_base):
    moved = robot.at_base(T_world_base)
    band = ReachBands.of(moved).band(moved, iiwa_heights)
    default = ReachBands.of(robot).band(robot, iiwa_heights)
    if T_world_base[2, 3] == 0.0:  # the same problem in the base frame: the same band
        assert (band.inner_m, band.outer_m) == pytest.approx((default.inner_m, default.outer_m), abs=1e-3)
    else:  # the tcp 6 cm lower relative to the shoulder: a band of its own (the outer end 3 mm nearer)
        assert band.outer_m < default.outer_m - 0.002
    ik = PoseIK(moved)
    yaw = math.atan2(T_world_base[1, 0], T_world_base[0, 0])
    for azimuth, turn in [(0.0, 0.0), (-1.4, 1.1)]:
        for radius in (band.inner_m + 0.0015, band.outer_m - 0.0015):
            assert _planners_ik_reaches(moved, ik, radius, azimuth, turn, iiwa_heights), (radius, azimuth)
        for end, radius in (("inner", band.inner_m - 0.002), ("outer", band.outer_m + 0.002)):
            a = yaw + azimuth
            _assert_refused(moved, T_world_base[0, 3] + radius * math.cos(a), T_world_base[1, 3] + radius * math.sin(a),
                            iiwa_heights, band, end)


def test_415_mm_is_refused_by_the_check_before_any_planners_ik(robot, iiwa_heights, monkeypatch):
    from flipopt.planning import plan_flip
    from stubs import replace

    ReachBands.of(robot).band(robot, iiwa_heights)  # measured (and stored) before the IK is stubbed

    def no_ik(*args, **kwargs):
        raise AssertionError("the planner's IK ran")

    replace(monkeypatch, "flipopt.robot.ik.PoseIK.solve", no_ik)
    with pytest.raises(UnreachableError) as info:
        plan_flip((0.415, 0.0, 0.0), planner="ik")
    assert (info.value.status, info.value.binding, info.value.limit) == (
        "out_of_reach", "reach", ReachBands.of(robot).band(robot, iiwa_heights).inner_m)


def test_every_shipped_problem_set_lies_inside_the_band(robot):
    """Each set's poses, for the robot the set names."""
    names = sorted(path.stem for path in data_dir("problems").glob("*.toml"))
    assert len(names) >= 13
    models = {robot.name: robot}
    for name in names:
        problems = load_problem_set(name)
        if problems.base.robot not in models:
            models[problems.base.robot] = RobotModel(RobotDescription.load(problems.base.robot))
        arm = models[problems.base.robot]
        for _, pose in problems.poses:
            plan_grasp(problems.base.box, pose, arm, table_height=problems.base.table_height)  # no UnreachableError


def test_new_object_sets_are_drawn_inside_the_measured_band(robot):
    from flipopt.objects import catalogue_box
    from flipopt.problemsets import PICK_MARGIN_M, STORED_RADII_M, pick_radius_band

    for name, stored in STORED_RADII_M.items():
        assert pick_radius_band(name) == stored  # the shipped sets, as drawn
        grasp = plan_grasp(catalogue_box(name), BoxPose(0.6, 0.0, 0.0), robot)
        band = ReachBands.of(robot).band(robot, _heights(grasp))
        assert band.inner_m < stored[0] and stored[1] < band.outer_m
        assert pick_radius_band(name, robot) == (band.inner_m + PICK_MARGIN_M, band.outer_m - PICK_MARGIN_M)


# ----- the Panda --------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def panda() -> RobotModel:
    """The Franka Panda with its hand (robots/panda: example-robot-data's URDF, Franka's published limits)."""
    return RobotModel(RobotDescription.load("panda"))


def test_placo_loads_the_panda_with_its_package_meshes_resolved(panda):
    assert "package://" not in panda.description.urdf_path.read_text()  # flipopt.robot.urdf resolved them
    PoseIK(panda)  # placo loads the meshes


def test_the_panda_band_is_not_empty_and_the_ik_reaches_its_edges(panda, iiwa_heights):
    band = ReachBands.of(panda).band(panda, iiwa_heights)
    assert not band.empty
    assert band.inner_m == pytest.approx(0.29, abs=0.03) and band.outer_m == pytest.approx(0.80, abs=0.02)
    ik = PoseIK(panda)
    for radius in (band.inner_m + 0.0015, band.outer_m - 0.0015):  # where it is measured
        assert _planners_ik_reaches(panda, ik, radius, 0.0, 0.0, iiwa_heights), radius
    # the outer end holds at other azimuths and closing directions; the inner end moves with them (from the
    # home posture the IK's walk near the base axis takes other branches: reach.py's docstring)
    for azimuth, turn in [(1.5, -math.pi / 4), (-1.5, math.pi / 2), (2.36, -math.pi / 2)]:
        assert _planners_ik_reaches(panda, ik, band.outer_m - 0.0015, azimuth, turn, iiwa_heights), (azimuth, turn)
    for end, radius in (("inner", band.inner_m - 0.002), ("outer", band.outer_m + 0.002)):
        _assert_refused(panda, radius, 0.0, iiwa_heights, band, end)
    # inside the band, a closing direction turned 45 deg: the check passes, the IK refuses with its own message
    check_top_down_reach(panda, 0.44, 0.0, iiwa_heights)
    error = _planners_ik_error(panda, ik, 0.44, 0.0, math.pi / 4, iiwa_heights)
    assert error is not None and error.status == "ik_not_converged"
    assert "IK cannot place 'panda_hand_tcp'" in str(error)
    assert f"Top-down picks reach {band.describe()} from the base axis (measured with the IK" in str(error)
    assert ReachBands.of(panda).band(panda, iiwa_heights).outer_m < ReachBands.of(reach_robot := RobotModel()).band(
        reach_robot, iiwa_heights).outer_m  # the Panda's reach is its own, not the iiwa's


# ----- keeping bands ---------------------------------------------------------------------------------


def test_a_band_is_measured_once_per_robot_and_heights(robot, monkeypatch, tmp_path):
    monkeypatch.setenv("FLIPOPT_CACHE_DIR", str(tmp_path))
    calls = []
    measure = reach.measure_band

    def counted(*args, **kwargs):
        calls.append(args[1])
        return measure(*args, **kwargs)

    monkeypatch.setattr(reach, "measure_band", counted)
    bands = ReachBands()
    first = bands.band(robot, (0.05, 0.15))
    assert bands.band(robot, (0.15, 0.05)) is first and len(calls) == 1  # in memory, heights in any order
    assert len(list((tmp_path / "reach-bands").glob("*.json"))) == 1
    again = ReachBands().band(robot, (0.05, 0.15))  # another holder: read from the disk
    assert (again.inner_m, again.outer_m) == (first.inner_m, first.outer_m) and len(calls) == 1
    ReachBands(store=False).band(robot, (0.05, 0.15))
    assert len(calls) == 2
    assert ReachBands.of(robot) is ReachBands.of(robot) and ReachBands.of(robot) is not ReachBands.of(RobotModel())


def test_a_band_is_keyed_by_the_robots_identity_base_and_heights(robot, tmp_path):
    key = band_key(robot, (0.04, 0.14))
    assert band_key(robot.at_base(_turn(1.0, (0.3, 0.2, 0.0))), (0.04, 0.14)) == key  # upright: the same problem
    assert band_key(robot.at_base(_turn(0.0, (0.0, 0.0, 0.1))), (0.14, 0.24)) == key  # heights above the base
    assert band_key(robot.at_base(_turn(0.0, (0.0, 0.0, 0.1))), (0.04, 0.14)) != key
    tilted = np.eye(4)
    tilted[:3, :3] = [[1, 0, 0], [0, math.cos(0.1), -math.sin(0.1)], [0, math.sin(0.1), math.cos(0.1)]]
    assert band_key(robot.at_base(tilted), (0.04, 0.14)) != key
    assert band_key(robot, (0.04, 0.15)) != key
    assert band_key(robot, (0.04, 0.14), seed=(0.0, 0.3, 0.0, -1.5, 0.0, 1.4, 0.0)) != key
    assert band_key(robot, (0.04, 0.14), limit_margin=0.03) != key
    folder = tmp_path / "copy"  # the same robot under other files: another acceleration limit
    shutil.copytree(robot.description.urdf_path.parent, folder)
    limits = folder / robot.description.toml_path.name
    limits.write_text(limits.read_text().replace("acceleration = 8.57", "acceleration = 8.5", 1))
    other = RobotModel(RobotDescription.load(folder))
    assert band_key(other, (0.04, 0.14)) != key


def test_measuring_costs_a_fraction_of_a_second_and_a_kept_band_nothing(robot):
    import time

    started = time.perf_counter()
    band = measure_band(robot, (0.04, 0.14))
    cold = time.perf_counter() - started
    bands = ReachBands(store=False)
    bands.band(robot, (0.04, 0.14))
    started = time.perf_counter()
    kept = bands.band(robot, (0.04, 0.14))
    warm = time.perf_counter() - started
    assert (kept.inner_m, kept.outer_m) == (band.inner_m, band.outer_m)
    assert cold < 5.0 and warm < 0.01


def test_heights_no_pick_reaches_give_an_empty_band_and_a_refusal_that_says_so(robot):
    band = ReachBands.of(robot).band(robot, (2.0, 2.1))  # the tcp pointing down 2 m above the floor
    assert band.empty and band.describe() == "no distance" and not band.contains(0.6)
    with pytest.raises(UnreachableError) as info:
        check_top_down_reach(robot, 0.6, 0.0, (2.0, 2.1))
    assert "no top-down pick reaches tcp heights 2.100 and 2.000 m at any distance" in str(info.value)
    assert (info.value.status, info.value.binding, info.value.value) == ("out_of_reach", "reach", 0.6)
