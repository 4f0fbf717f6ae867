"""A robot whose base is not at the world's origin: moved 0.1 m and turned 30 deg about z, it plans a
flip to a place with ``ik``, ``ruckig`` and ``opt`` from an empty store, whether the default robot planned
the same request before it or after it (a result of one robot is never handed to the other); it plans
exactly what the default robot plans for the same request seen from its base; and the cell flies it.
The planner contract (limits, pick, landing window and the point at rest within 3 mm of the target, by
an independent flight model in the world frame) is what each plan is checked against."""

from __future__ import annotations

import math

import numpy as np
import pytest

from flipopt.box import Box, BoxPose
from flipopt.errors import FlipoptError, InvalidValueError
from flipopt.planners.registry import get_planner
from flipopt.problem import PlanRequest
from flipopt.problem import FlipProblem, RobotIdentity
from flipopt.release.targets import ReleaseTargets

PLANNERS = ("ik", "ruckig", "opt")
REQUEST = PlanRequest(box=Box(), box_pose=BoxPose(0.65, 0.0, 0.0), land_at=(0.45, 0.3))


def moved_base(dx: float = 0.1, yaw_deg: float = 30.0, dz: float = 0.0) -> np.ndarray:
    c, s = math.cos(math.radians(yaw_deg)), math.sin(math.radians(yaw_deg))
    T = np.eye(4)
    T[:3, :3] = [[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]
    T[:3, 3] = dx, 0.0, dz
    return T


def plan_all(robot, request=REQUEST) -> dict:
    """Plans of ``request`` by every planner for ``robot``, sharing one ReleaseTargets."""
    releases = ReleaseTargets(robot)
    return {name: get_planner(name)(robot, releases).plan(request) for name in PLANNERS}


def assert_lands_at_the_target(plans: dict, request=REQUEST) -> None:
    for name, plan in plans.items():
        rest = np.asarray(plan.predicted_landing.rest_xy)
        assert np.hypot(*(rest - request.land_at)) <= 3e-3, name  # the contract's bound, in the world


@pytest.mark.slow  # six plans from an empty store, twice (opt's programme built for each base)
@pytest.mark.parametrize("first", ["moved", "default"])
def test_a_moved_base_plans_in_either_order_from_an_empty_store(robot, first, tmp_path, monkeypatch):
    """The base 0.1 m behind the origin and turned 30 deg: seen from the base 0.1 m in front, the pose is
    one ``ruckig``'s jerk-limited run-up refuses for the default robot too (the next test shows it)."""
    monkeypatch.setenv("FLIPOPT_CACHE_DIR", str(tmp_path))  # an empty store of its own
    moved = robot.at_base(moved_base(dx=-0.1))
    order = (moved, robot) if first == "moved" else (robot, moved)
    plans = {model is moved: plan_all(model) for model in order}
    for planned in plans.values():
        assert_lands_at_the_target(planned)
    # the same target reached from two bases: two different motions, neither the other's
    for name in PLANNERS:
        q_moved, q_default = plans[True][name].trajectory.q, plans[False][name].trajectory.q
        assert q_moved.shape != q_default.shape or np.abs(q_moved - q_default).max() > 0.1, name


def seen_from_the_base(T_world_base: np.ndarray, request: PlanRequest = REQUEST) -> PlanRequest:
    """``request`` for the robot at ``T_world_base``, expressed as one for the default robot: the box's pose
    and the target in the base frame."""
    from dataclasses import replace

    T_base_world = np.linalg.inv(T_world_base)
    x, y, _, _ = T_base_world @ [request.box_pose.x, request.box_pose.y, 0.0, 1.0]
    yaw = request.box_pose.yaw - math.atan2(T_world_base[1, 0], T_world_base[0, 0])
    land = None if request.land_at is None else tuple((T_base_world @ [*request.land_at, 0.0, 1.0])[:2])
    return replace(request, box_pose=BoxPose(float(x), float(y), yaw), land_at=land)


@pytest.mark.parametrize("dx", [0.1, -0.1])
@pytest.mark.parametrize("name", ["ik", "ruckig", pytest.param("opt", marks=pytest.mark.slow)])
def test_a_moved_robot_plans_what_the_default_robot_plans_seen_from_its_base(robot, releases, name, dx):
    """Planning is invariant under moving the base over the floor and turning it about z: the same joint
    motion (opt's to its solver's tolerance), or the same refusal (ruckig's run-up at dx = 0.1)."""
    moved = robot.at_base(moved_base(dx=dx))
    outcomes = []
    for planner, request in ((get_planner(name)(moved), REQUEST),
                             (get_planner(name)(robot, releases), seen_from_the_base(moved.T_world_base))):
        try:
            outcomes.append(planner.plan(request))
        except FlipoptError as error:
            outcomes.append(str(error))
    there, here = outcomes
    if isinstance(there, str) or isinstance(here, str):
        assert there == here
        return
    # ik and ruckig to round-off; opt to IPOPT's tolerance: the two programmes differ in round-off (the base
    # pose is inside one's kinematics), so IPOPT takes another path to the same optimum and stops within
    # its tolerances (1.2e-3 rad, 0.4 ms and 0.16 mm at the release apart measured)
    q_tol, duration_tol, position_tol = (5e-3, 2e-3, 1e-3) if name == "opt" else (1e-9, 1e-9, 1e-9)
    assert there.trajectory.q.shape == here.trajectory.q.shape
    np.testing.assert_allclose(there.trajectory.q, here.trajectory.q, atol=q_tol)
    assert there.trajectory.duration == pytest.approx(here.trajectory.duration, abs=duration_tol)
    T = moved.T_world_base
    np.testing.assert_allclose(there.release.position, T[:3, :3] @ here.release.position + T[:3, 3],
                               atol=position_tol)


def test_the_release_is_solved_in_the_base_frame_and_carried_into_the_world(robot, releases):
    """The best release of the moved robot is the default robot's (the same problem seen from the base)
    carried by the base pose: joint states equal, the box's centre, velocity and spin moved and turned."""
    from flipopt.grasp import plan_grasp

    moved = robot.at_base(moved_base())
    grasp = plan_grasp(REQUEST.box, REQUEST.box_pose, robot)
    at_origin = releases.best(releases.problem(REQUEST, grasp))
    moved_releases = ReleaseTargets(moved)
    problem = moved_releases.problem(REQUEST, grasp)
    assert problem.key() != releases.problem(REQUEST, grasp).key()
    assert problem.in_base_frame().key() == releases.problem(REQUEST, grasp).key()
    there = moved_releases.best(problem)
    T = moved_base()
    np.testing.assert_array_equal(there.q, at_origin.q)
    np.testing.assert_allclose(there.centre, T[:3, :3] @ at_origin.centre + T[:3, 3], atol=1e-12)
    np.testing.assert_allclose(there.omega, T[:3, :3] @ at_origin.omega, atol=1e-12)
    # and it is where the moved robot's own kinematics put the box
    T_world_box = moved.frame_pose(there.q, moved.description.link7_frame) @ grasp.T_link7_box
    np.testing.assert_allclose(T_world_box[:3, 3], there.centre, atol=1e-9)


def test_a_base_higher_than_the_table_is_a_problem_of_its_own(robot):
    grasp_frame = tuple(np.eye(4).ravel())
    raised = RobotIdentity.of(robot.at_base(moved_base(dz=0.05)))
    problem = FlipProblem(raised, Box(), REQUEST.flip, grasp_frame, 1, table_height=0.0)
    seen = problem.in_base_frame()
    assert seen.table_height == pytest.approx(-0.05) and seen.robot.base_at_origin
    assert seen.key() != FlipProblem(RobotIdentity.of(robot), Box(), REQUEST.flip, grasp_frame, 1).key()


def test_a_leaning_base_is_refused_by_name(robot):
    T = np.eye(4)
    T[:3, :3] = [[1.0, 0.0, 0.0], [0.0, math.cos(0.1), -math.sin(0.1)], [0.0, math.sin(0.1), math.cos(0.1)]]
    leaning = FlipProblem(RobotIdentity.of(robot.at_base(T)), Box(), REQUEST.flip, tuple(np.eye(4).ravel()), 1)
    with pytest.raises(InvalidValueError, match=r"leans 5\.73 deg"):
        leaning.in_base_frame()


def test_a_problem_of_another_robot_is_refused(robot, releases):
    from flipopt.grasp import plan_grasp

    moved = robot.at_base(moved_base())
    problem = ReleaseTargets(moved).problem(REQUEST, plan_grasp(REQUEST.box, REQUEST.box_pose, robot))
    with pytest.raises(InvalidValueError, match="another base"):
        releases.best(problem)


@pytest.mark.slow
def test_the_cell_flies_a_moved_robot(robot):
    from flipopt.run import run_flip

    # the base of the orders test (at dx = +0.1 the flip's landing fails in the cell for the default robot
    # too, seen from its base: 0.169 m off the target either way)
    moved = robot.at_base(moved_base(dx=-0.1))
    run = run_flip(REQUEST.box_pose, planner=get_planner("ik")(moved), perceive=True, land_at=REQUEST.land_at)
    assert run.success, run.verdict
    assert run.landing_error_m < 0.01
    # the cell held the robot where the plan stood it: the box left the fingers where the plan released it
    released = run.execution.release_state
    assert released is not None
    assert np.linalg.norm(released.position - run.plan.release.position) < 5e-3
