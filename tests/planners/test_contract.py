"""Every planner against the same contract, on 20 seeded random reachable box poses.

The contract is written once, in :func:`flipopt.planners.base.check_contract` (tolerances in
:data:`flipopt.planners.base.CONTRACT`); here every plan is measured with it clause by clause, the
clauses are shown to catch what they claim (a plan broken on purpose fails the named clause), and
``auto`` is checked to record which planner made each plan.
"""

import math

import numpy as np
import pytest

from flipopt.box import Box, BoxPose
from flipopt.errors import (
    FailureKind,
    GraspError,
    InfeasibleFlipError,
    PlanningError,
    UnreachableError,
)
from flipopt.physics import FlipSpec
from flipopt.planners.auto import FALLBACK_ORDER
from flipopt.planners.base import (
    CONTRACT,
    CONTRACT_CLAUSES,
    PlanRequest,
    TrajectoryResult,
    check_contract,
    verify_plan,
)
from flipopt.planners.registry import available_planners, get_planner
from flipopt.trajectory import Trajectory

PLANNERS = ["opt", "ik", "ruckig", "auto"]
N_POSES = 20


def random_poses(n=N_POSES, seed=7):
    rng = np.random.default_rng(seed)
    radius = rng.uniform(0.45, 0.78, n)
    azimuth = rng.uniform(-2.0, 2.0, n)
    yaw = rng.uniform(-math.pi, math.pi, n)
    return [BoxPose(r * math.cos(a), r * math.sin(a), w) for r, a, w in zip(radius, azimuth, yaw, strict=True)]


@pytest.fixture(scope="module", params=PLANNERS)
def plans(request, robot):
    planner = get_planner(request.param)(robot)
    return request.param, [planner.plan(PlanRequest(Box(), pose)) for pose in random_poses()]


def contract_of(robot, plan, trajectory=None):
    return check_contract(robot, plan.request, plan.grasp, plan.trajectory if trajectory is None else trajectory)


def test_registry_lists_every_planner():
    assert set(PLANNERS) <= set(available_planners())


def test_every_plan_meets_every_clause_of_the_contract(plans, robot):
    name, flips = plans
    for plan in flips:
        contract = contract_of(robot, plan)
        assert tuple(c.name for c in contract.checks) == CONTRACT_CLAUSES, name
        assert contract.passed, (name, contract.summary())
        # what the plan reports is what the contract measured
        assert np.allclose(plan.release.velocity, contract.box_state.velocity, atol=1e-12)
        assert plan.predicted_landing.tilt_deg == pytest.approx(math.degrees(contract.landing.tilt), abs=1e-9)
        assert plan.diagnostics.residuals["pick_position_m"] == contract["pick position"].value


def _broken(traj: Trajectory, **changes) -> Trajectory:
    fields = {"t": traj.t, "q": traj.q, "qd": traj.qd, "qdd": traj.qdd, "gripper": traj.gripper,
              "phase": traj.phase, "release_time": traj.release_time}
    fields.update(changes)
    return Trajectory(**fields)


def test_a_plan_broken_on_purpose_fails_the_named_clause(robot):
    plan = get_planner("ik")(robot).plan(PlanRequest(Box(), BoxPose(0.6, 0.1, 0.3)))
    traj = plan.trajectory
    release = traj.release_index
    slow = traj.qd.copy()
    slow[release] *= 0.97  # the release state 3 % short: lands off the aim; velocities no longer consistent
    shifted = traj.q + np.where(np.array(traj.phase)[:, None] == "grasp", 0.01, 0.0)
    cases = {
        "velocity": _broken(traj, t=traj.t * 0.5, qd=traj.qd * 2.0, qdd=traj.qdd * 4.0,
                            release_time=traj.release_time * 0.5),
        "velocity consistency": _broken(traj, qd=slow),
        "landing aim": _broken(traj, qd=slow),
        "pick position": _broken(traj, q=shifted),
        "gripper": _broken(traj, gripper=np.full(len(traj.t), plan.grasp.gap_open)),
        "phases": _broken(traj, phase=tuple("lift" if p == "descend" else p for p in traj.phase)),
        "start": _broken(traj, q=traj.q + 0.01),
    }
    for clause, trajectory in cases.items():
        contract = contract_of(robot, plan, trajectory)
        assert not contract[clause].passed, (clause, contract.summary())
    with pytest.raises(PlanningError) as refused:
        verify_plan(robot, plan.request, plan.grasp, TrajectoryResult(cases["velocity"], "Ok"), "ik", 0.0)
    error = refused.value
    assert error.kind is FailureKind.CONTRACT_VIOLATION and error.quantity == "velocity"
    assert error.joint in robot.limits.names and error.value > error.limit == 1 + CONTRACT.limit_round_off


def test_auto_records_which_planner_produced_the_plan(plans):
    name, flips = plans
    for plan in flips:
        notes = plan.diagnostics.notes
        if name == "auto":
            # ik plans every one of these poses: auto takes its plan, with no earlier failures
            assert notes[0] == "auto: ik produced this plan" and plan.diagnostics.planner == "ik"
            assert not any(" failed: " in n for n in notes[1:])
        else:
            # a planner's own plan is its own and says nothing of auto
            assert plan.diagnostics.planner == name and not any(n.startswith("auto:") for n in notes)


def test_auto_takes_the_widest_tolerances_when_no_plan_survives_the_cell_errors(robot, monkeypatch):
    """With a cell whose errors no plan survives, auto plans with every planner and keeps the plan whose
    worst tolerance, as a multiple of the errors, is largest."""
    import flipopt.planners.auto as auto
    import flipopt.tolerance as tolerance

    monkeypatch.setattr(auto, "survives", lambda robot, plan, errors=None: False)
    request = PlanRequest(Box(), BoxPose(0.6, 0.1, 0.3))
    plan = get_planner("auto")(robot).plan(request)
    plans = {name: get_planner(name)(robot).plan(request) for name in FALLBACK_ORDER}
    ratios = {name: tolerance.tolerance_ratio(tolerance.predict_tolerance(robot, p)) for name, p in plans.items()}
    widest = max(ratios, key=ratios.__getitem__)
    assert plan.diagnostics.planner == widest
    assert plan.diagnostics.notes[0].startswith(f"auto: {widest} produced this plan; no plan survives the cell's")
    others = [n for n in FALLBACK_ORDER if n != widest]
    assert all(f"{n} passed the contract but not the cell's errors" in plan.diagnostics.notes for n in others)


def test_auto_falls_back_to_the_next_planner_and_says_why(robot, monkeypatch):
    ik = get_planner("ik")

    def fail(self, request, grasp):
        raise PlanningError("ik: broken on purpose", kind=FailureKind.SOLVER_FAILURE,
                            status="Maximum_Iterations_Exceeded")

    monkeypatch.setattr(ik, "plan_trajectory", fail)
    plan = get_planner("auto")(robot).plan(PlanRequest(Box(), BoxPose(0.6, 0.1, 0.3)))
    assert plan.diagnostics.planner == FALLBACK_ORDER[1]
    assert plan.diagnostics.notes[:2] == (f"auto: {FALLBACK_ORDER[1]} produced this plan",
                                          "ik failed: ik: broken on purpose")
    with pytest.raises(PlanningError) as refused:
        get_planner("auto")(robot, order=("ik",)).plan(PlanRequest(Box(), BoxPose(0.6, 0.1, 0.3)))
    error = refused.value
    assert error.kind is FailureKind.ALL_PLANNERS_FAILED
    assert [c.status for c in error.causes] == ["Maximum_Iterations_Exceeded"]
    assert error.status == "Maximum_Iterations_Exceeded"


# --- error paths ---------------------------------------------------------------------------------


@pytest.mark.parametrize("name", PLANNERS)
def test_unreachable_pose_says_where_and_why(robot, name):
    with pytest.raises(UnreachableError) as refused:
        get_planner(name)(robot).plan(PlanRequest(Box(), BoxPose(1.3, 0.0, 0.0)))
    error = refused.value
    assert error.kind is FailureKind.UNREACHABLE and error.quantity == "reach" and error.binding == "reach"
    assert error.value == pytest.approx(1.3, abs=0.01) and 0.7 < error.limit < error.value


def test_box_too_wide_for_the_gripper(robot):
    with pytest.raises(GraspError, match=r"too wide for the gripper.*at most 0\.090 m"):
        get_planner("ik")(robot).plan(PlanRequest(Box(size=(0.20, 0.12, 0.12)), BoxPose(0.55, 0.0, 0.0)))


@pytest.mark.parametrize("turn", ["three-quarter", 5.0])
def test_infeasible_flip_names_the_binding_limits_and_the_largest_rotation(robot, turn):
    with pytest.raises(InfeasibleFlipError) as info:
        get_planner("auto")(robot).plan(PlanRequest(Box(), BoxPose(0.55, 0.0, 0.0), flip=FlipSpec(turn)))
    error = info.value
    assert error.kind is FailureKind.INFEASIBLE_FLIP and error.velocity_margin == 0.9
    assert error.asked_rotation_rad > error.largest_rotation_rad > 0
    assert any(limit.endswith(" velocity") for limit in error.binding_limits)
    assert 0 < error.largest_turn_rad < FlipSpec(turn).upright_turn


@pytest.mark.parametrize("name", ["ik", "ruckig", "opt"])
def test_every_planner_plans_the_half_flip_within_the_limits_and_the_window(robot, name):
    """The half flip through the same contract, and landing on the end that was on top at release."""
    planner = get_planner(name)(robot)
    planned = 0
    for pose in random_poses(3, seed=11):
        try:
            plan = planner.plan(PlanRequest(Box(), pose, flip=FlipSpec("half")))
        except PlanningError as exc:
            # Ruckig does not enforce position limits or the table: where its jerk-limited run-up needs more
            # room than the release programme left, or leaves the straight run-up the programme kept above the
            # table, it says which limit (ik and opt must plan every pose)
            assert name == "ruckig" and exc.kind is FailureKind.LIMIT_EXCEEDED, (name, str(exc))
            assert (exc.quantity == "position" and exc.joint in robot.limits.names) or (
                exc.quantity == "table clearance" and exc.value < 0 and "use ik or opt" in str(exc)), str(exc)
            continue
        planned += 1
        contract = contract_of(robot, plan)
        assert contract.passed, (name, contract.summary())
        state, landing = contract.box_state, contract.landing
        # half a turn: the box leaves the hand with its long axis near vertical and lands on the end
        # that was on top at release
        u = plan.request.box.longest_axis
        assert abs(state.R_world_box[2, u]) >= math.cos(math.radians(21.0)), name
        top_end = 1 if state.R_world_box[2, u] > 0 else -1
        assert landing.bottom_sign == top_end, name
    assert planned == 3 or name == "ruckig", name
