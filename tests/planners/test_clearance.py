"""Transfer paths that keep the held box off the table (flipopt.planners.clearance)."""

from itertools import pairwise

import numpy as np
import pytest

from flipopt.box import Box, BoxPose
from flipopt.errors import FailureKind, PlanningError
from flipopt.grasp import plan_grasp
from flipopt.physics import FlipSpec
from flipopt.planners.clearance import CHECK_STEP_RAD, clear_waypoints, lowest_box_height, table_clearance
from flipopt.planners.keyposes import key_configurations
from flipopt.problem import PlanRequest
from flipopt.robot.ik import PoseIK

BOX = Box()


@pytest.fixture(scope="module")
def half_flip_transfer(robot, releases):
    """Above the pick -> the half flip's run-up start: a straight joint line that drags the box on the table
    (the first such pose of random200; r001 was one before the release window moved the run-up)."""
    from flipopt.scenario import load_problem_set

    for _, pose in load_problem_set("random200").poses[:40]:
        grasp = plan_grasp(BOX, pose, robot)
        request = PlanRequest(BOX, pose, flip=FlipSpec("half"))
        keys = key_configurations(robot, PoseIK(robot), grasp, request.start_of(robot))
        target = releases.for_request(request, grasp, keys.pick)
        q_in, qd_in = target.window.start
        q_b = q_in - 0.5 * target.run_up_time * qd_in
        if line_minimum(robot, keys.above, q_b, grasp) < 0:
            return grasp, keys.above, q_b
    pytest.fail("no pose of random200's first 40 has a straight half-flip transfer that dips")


def line_minimum(robot, a, b, grasp):
    n = int(np.ceil(np.linalg.norm(b - a) / (0.25 * CHECK_STEP_RAD))) + 2
    return min(table_clearance(robot, (1 - s) * a + s * b, grasp.T_link7_box, BOX) for s in np.linspace(0, 1, n))


def test_lowest_box_height_is_the_lowest_corner(robot):
    grasp = plan_grasp(BOX, BoxPose(0.55, 0.0, 0.0), robot)
    q = np.array([0.0, 0.5, 0.0, -1.2, 0.0, 1.0, 0.0])
    T = robot.frame_pose(q, robot.description.link7_frame) @ grasp.T_link7_box
    corners = [(T @ np.array([*c, 1.0]))[2] for c in BOX.corners()]
    assert lowest_box_height(robot, q, grasp.T_link7_box, BOX) == pytest.approx(min(corners), abs=1e-12)


def test_a_dipping_line_is_lifted_clear(robot, half_flip_transfer):
    grasp, above, q_b = half_flip_transfer
    assert line_minimum(robot, above, q_b, grasp) < 0  # the straight line dips
    waypoints = clear_waypoints(robot, above, q_b, grasp.T_link7_box, BOX)
    assert np.array_equal(waypoints[0], above) and np.array_equal(waypoints[-1], q_b) and len(waypoints) > 2
    for a, b in pairwise(waypoints):
        assert line_minimum(robot, a, b, grasp) >= -2e-3
    lim = robot.limits
    assert all(np.all((w >= lim.lower) & (w <= lim.upper)) for w in waypoints)


def test_a_clear_line_is_left_alone(robot):
    grasp = plan_grasp(BOX, BoxPose(0.55, 0.0, 0.0), robot)
    a = np.array([0.0, 0.2, 0.0, -1.5, 0.0, 1.4, 0.0])
    b = np.array([0.3, 0.1, 0.0, -1.6, 0.0, 1.3, 0.2])
    assert [w.tolist() for w in clear_waypoints(robot, a, b, grasp.T_link7_box, BOX)] == [a.tolist(), b.tolist()]


def test_an_end_that_cannot_be_lifted_is_refused(robot, half_flip_transfer):
    grasp, above, _ = half_flip_transfer
    pose = grasp.box_pose
    request = PlanRequest(BOX, pose)
    pick = key_configurations(robot, PoseIK(robot), grasp, request.start_of(robot)).pick  # the box on the table
    assert table_clearance(robot, pick, grasp.T_link7_box, BOX) < 0
    with pytest.raises(PlanningError) as refused:
        clear_waypoints(robot, above, pick, grasp.T_link7_box, BOX)
    assert refused.value.kind is FailureKind.NO_CLEAR_PATH and refused.value.value < refused.value.limit == 0.0
