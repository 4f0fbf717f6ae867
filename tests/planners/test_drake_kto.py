"""The ``drake-kto`` comparator (Drake KinematicTrajectoryOptimization + SNOPT).

With drake installed (``@pytest.mark.drake``): Drake's model of the URDF agrees with Pinocchio (also
with mesh URIs Drake cannot resolve); on paper Table I poses that SNOPT solves within its limits, every
plan obeys the contract checked directly here (limits at every sample, samples <= 10 ms apart, the
pick reached at rest, the launch state reached within the programme's tolerances, a landing inside
the window, phases in order, rest at the end); a programme SNOPT cannot finish raises PlanningError
with SNOPT's exit. Without drake (always run): the planner is registered without importing pydrake,
and building it says how to install the extra.
"""

import math
import subprocess
import sys

import numpy as np
import pytest

from flipopt.errors import FailureKind, MissingExtraError, PlanningError, SolverStatus
from flipopt.physics import BoxState, evaluate_landing, simulate_flight
from flipopt.planners.base import PHASES
from flipopt.problem import PlanRequest
from flipopt.planners.registry import available_planners, get_planner
from flipopt.planners.keyposes import key_configurations
from flipopt.robot.ik import pose_error
from flipopt.scenario import load_problem_set

SOLVED_POSES = ("paper02", "paper05", "paper07", "paper08")
"""paper_table1.toml poses SNOPT solves within SNOPT_OPTIONS (paper01 and paper04 need 637 and 849
major iterations; docs/drake-comparator.md)."""


def test_registered_without_importing_pydrake():
    code = ("import sys; from flipopt.planners.registry import available_planners; "
            "print('drake-kto' in available_planners(), 'pydrake' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.split()
    assert out == ["True", "False"]
    assert "drake-kto" in available_planners()


def test_without_drake_building_the_planner_says_how_to_install_it(monkeypatch, robot):
    monkeypatch.setitem(sys.modules, "pydrake", None)  # `import pydrake` now raises ImportError
    with pytest.raises(MissingExtraError, match=r"drake-kto planner needs Drake \(pydrake\).*"
                                                r"pip install -e '\.\[drake\]'.*pip install 'flipopt\[drake\]'"):
        get_planner("drake-kto")(robot)


# --- with drake ----------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def planner(robot):
    pytest.importorskip("pydrake")
    return get_planner("drake-kto")(robot)


@pytest.fixture(scope="module")
def problems():
    return load_problem_set("problems/paper_table1.toml")


def request_for(problems, pose_id):
    base = problems.base
    return PlanRequest(box=base.box, box_pose=dict(problems.poses)[pose_id], flip=base.flip_spec(),
                       table_height=base.table_height)


@pytest.fixture(scope="module")
def plans(planner, problems):
    return [planner.plan(request_for(problems, pid)) for pid in SOLVED_POSES]


@pytest.mark.drake
def test_snopt_is_the_solver(planner):
    assert planner.solver.available() and planner.solver.solver_id().name() == "SNOPT"


@pytest.mark.drake
def test_drake_kinematics_equal_pinocchio(planner, robot, rng):
    arm = planner.arm
    for _ in range(5):
        q = robot.random_configuration(rng)
        for drake_frame, name in ((arm.tcp, "tcp"), (arm.link7, "iiwa_link_7")):
            assert np.allclose(arm.frame_pose(q, drake_frame), robot.frame_pose(q, name), atol=1e-12)


@pytest.mark.drake
def test_urdf_with_unresolvable_meshes_and_mimic_joints_parses(robot, tmp_path, rng):
    pytest.importorskip("pydrake")
    from flipopt.planners.drake_kto import DrakeArm
    import dataclasses

    from flipopt.robot.model import RobotModel

    text = robot.description.urdf_path.read_text().replace(
        '<link name="iiwa_link_7">',
        '<link name="iiwa_link_7"><visual><geometry><mesh filename="package://no_such_pkg/link_7.obj"/>'
        '</geometry></visual><collision><geometry><mesh filename="meshes/link_7.stl"/></geometry></collision>', 1)
    assert "package://" in text and "<mimic" in text
    urdf = tmp_path / "iiwa14_wsg50.urdf"
    urdf.write_text(text)
    description = dataclasses.replace(robot.description, urdf_path=urdf, urdf_source=urdf)
    arm = DrakeArm(RobotModel(description))
    q = robot.random_configuration(rng)
    assert np.allclose(arm.frame_pose(q, arm.tcp), robot.frame_pose(q, "tcp"), atol=1e-12)


@pytest.mark.drake
def test_every_sample_within_the_scaled_limits(plans, robot):
    for plan in plans:
        traj = plan.trajectory
        report = traj.limits_report(robot.limits)
        assert report.ratios("position").max() <= 1.0
        for quantity, margin in (("velocity", plan.request.velocity_margin),
                                 ("acceleration", plan.request.acceleration_margin)):
            assert report.ratios(quantity).max() <= margin * (1 + 1e-6), (quantity, str(report))
        assert np.diff(traj.t).max() <= 0.0100001 and np.all(np.diff(traj.t) > 0)
        assert traj.velocity_consistency().max_error_rad_s < 1e-4


@pytest.mark.drake
def test_phases_in_order_pick_at_rest_rest_at_the_end(plans, robot):
    for plan in plans:
        traj = plan.trajectory
        order = [p for i, p in enumerate(traj.phase) if i == 0 or traj.phase[i - 1] != p]
        assert tuple(order) == PHASES
        assert np.allclose(traj.q[0], plan.request.start_of(robot)) and np.allclose(traj.qd[0], 0)
        assert np.all(traj.qd[-1] == 0)
        for i in [k for k, p in enumerate(traj.phase) if p == "grasp"]:
            dp, dr = pose_error(robot.frame_pose(traj.q[i], "tcp"), plan.grasp.T_world_tcp_pick)
            assert dp <= 5e-4 + 1e-6 and dr <= math.radians(0.5) + 1e-5, (dp, dr)
            assert np.all(traj.qd[i] == 0)
        i = traj.release_index
        assert traj.gripper[i] == pytest.approx(plan.grasp.gap_open)
        assert traj.gripper[i - 1] == pytest.approx(plan.grasp.gap_closed)


@pytest.mark.drake
def test_the_release_target_is_reached_and_lands_in_the_window(plans, planner, robot, releases):
    from flipopt.planners import drake_kto as kto

    for plan in plans:
        traj = plan.trajectory
        keys = key_configurations(robot, planner.ik, plan.grasp, plan.request.start_of(robot))  # its IK seed
        target = releases.for_request(plan.request, plan.grasp, keys.pick)
        s = traj.release_sample
        assert np.abs(s.q - target.q).max() <= 1e-6 and np.abs(s.qd - target.qd).max() <= 1e-5
        reached = kto.LaunchState.of(robot, plan.grasp, s.q, s.qd)
        n = reached.T_world_box[:3, plan.grasp.grip_axis]  # the contract's spin-axis clause
        assert np.linalg.norm(np.cross(reached.omega, n)) / np.linalg.norm(reached.omega) <= 1e-4
        assert np.allclose(reached.velocity, plan.release.velocity, atol=1e-12)
        box = BoxState(reached.T_world_box[:3, 3], reached.T_world_box[:3, :3], reached.velocity, reached.omega)
        landing = evaluate_landing(plan.request.box, simulate_flight(plan.request.box, box).contact_state)
        assert landing.inside and landing.turning_to_upright


@pytest.mark.drake
def test_diagnostics_record_snopt_status_and_iterations(plans):
    for plan in plans:
        d = plan.diagnostics
        assert d.planner == "drake-kto" and d.status.startswith("SNOPT 1: ") and d.iterations > 3
        assert "pick SNOPT" in d.notes[0] and "throw SNOPT" in d.notes[0] and "brake SNOPT" in d.notes[0]


@pytest.mark.drake
def test_a_programme_snopt_cannot_finish_raises_with_its_exit(planner, problems, monkeypatch):
    from flipopt.planners import drake_kto as kto

    monkeypatch.setitem(kto.SNOPT_OPTIONS, "Major iterations limit", 3)
    with pytest.raises(PlanningError) as info:
        planner.plan(request_for(problems, SOLVED_POSES[0]))
    assert info.value.status == "SNOPT 32: major iteration limit reached"
    assert info.value.kind is FailureKind.SOLVER_FAILURE and info.value.solver_status is SolverStatus.ITERATION_LIMIT
    assert info.value.binding == "pick programme"
