"""``opt``'s Hessian without the flat clearances' curvature (EXACT_HESSIAN = False): the function handed to
IPOPT is the exact Hessian of the Lagrangian with those rows' multipliers set to zero, the programme
solved with it reaches the exact Hessian's optimum, and a solve that fails with it is solved again with
the exact Hessian."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from flipopt.box import Box, BoxPose
from flipopt.grasp import plan_grasp
from flipopt.physics import FlipSpec
from flipopt.planners.base import PlanRequest, get_planner
import flipopt.planners.optimization as optimization
from flipopt.planners.optimization import EXACT_HESSIAN, FLAT_CLEARANCES, FlipProgramme, hessian_without, knot_guess
from flipopt.release.brake import CLEARANCES
from flipopt.release.targets import release_for_flip

REQUEST = PlanRequest(Box(), BoxPose(0.6, 0.1, 0.3), FlipSpec("quarter"))


@pytest.fixture(scope="module")
def solved(robot):
    """The same request solved by the default programme and by one with the exact Hessian."""
    planner = get_planner("opt")(robot)
    grasp = plan_grasp(REQUEST.box, REQUEST.box_pose, robot, table_height=REQUEST.table_height)
    target = release_for_flip(robot, REQUEST.box, REQUEST.flip, grasp.T_link7_box, grasp.grip_axis,
                              table_height=REQUEST.table_height, velocity_margin=REQUEST.velocity_margin,
                              acceleration_margin=REQUEST.acceleration_margin)
    guess, brake = knot_guess(planner.warm_start(REQUEST, grasp))
    out = {}
    for exact in (False, True):
        prog = FlipProgramme(robot, REQUEST.box, REQUEST.flip, grasp.grip_axis, exact_hessian=exact)
        prog.set_problem(np.asarray(REQUEST.start), grasp, target.end)
        prog.set_initial_guess(guess, flight_time=target.flight_time, brake=brake)
        sol, stats = prog.solve()
        out[exact] = (prog, sol, stats)
    return out


def test_the_default_leaves_the_hands_clearance_curvature_out():
    assert EXACT_HESSIAN is False
    assert set(FLAT_CLEARANCES) <= set(CLEARANCES)
    assert "table" not in FLAT_CLEARANCES and "fall column" not in FLAT_CLEARANCES


def test_every_kind_of_clearance_reports_its_rows(solved):
    prog = solved[True][0]
    assert set(prog.clearance_rows) == set(CLEARANCES)
    rows = sorted((r.start, r.stop) for ranges in prog.clearance_rows.values() for r in ranges)
    assert all(stop > start for start, stop in rows)
    assert all(a[1] <= b[0] for a, b in itertools.pairwise(rows))  # disjoint
    assert sum(len(r) for r in prog.clearance_rows["table"]) == 2 * (2 * 13 + 9)  # the throw's 26, the brake's 9


def test_the_hessian_handed_to_ipopt_is_the_exact_one_without_the_clearance_rows(solved):
    prog, sol, _ = solved[True]
    opti = prog.opti
    exact = opti.debug.casadi_solver.get_function("nlp_hess_l")
    flat_rows = [r for kind in FLAT_CLEARANCES for r in prog.clearance_rows[kind]]
    partial = hessian_without(opti, flat_rows)
    nothing_left_out = hessian_without(opti, [])
    rng = np.random.default_rng(3)
    x = np.asarray(sol.value(opti.x)).ravel() + 1e-3 * rng.standard_normal(opti.nx)
    p = np.asarray(sol.value(opti.p)).ravel()
    n_rows = exact.sparsity_in(3).shape[0]  # IPOPT's rows: those that are not simple bounds
    lam = rng.standard_normal(n_rows)
    # which of IPOPT's rows are clearance rows: the solver's own index map (known after a solve)
    flat = set().union(*flat_rows)
    reduced = {opti.advanced.g_index_reduce_g(i): i for i in range(opti.ng)}
    reduced.pop(-1, None)
    assert sorted(reduced) == list(range(n_rows))
    is_clearance = np.array([reduced[j] in flat for j in range(n_rows)])
    assert 100 < is_clearance.sum() < n_rows  # the hand's clearance rows along the brake are there
    H_exact = np.asarray(exact(x, p, 1.3, lam).full())
    np.testing.assert_allclose(np.asarray(nothing_left_out(x, p, 1.3, lam).full()), H_exact, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(np.asarray(partial(x, p, 1.3, lam).full()),
                               np.asarray(exact(x, p, 1.3, np.where(is_clearance, 0.0, lam)).full()),
                               rtol=1e-9, atol=1e-9)
    assert not np.allclose(np.asarray(partial(x, p, 1.3, lam).full()), H_exact)  # and it does leave something out


def test_both_hessians_reach_the_same_optimum(solved):
    (fast, sol_f, stats_f), (exact, sol_e, stats_e) = solved[False], solved[True]
    assert stats_f["success"] and stats_e["success"]
    assert float(sol_f.value(fast.opti.f)) == pytest.approx(float(sol_e.value(exact.opti.f)), rel=1e-6)
    assert float(sol_f.value(fast.duration)) == pytest.approx(float(sol_e.value(exact.duration)), abs=1e-4)

    def release(prog, sol):
        phase = prog.phases["hold_in"]
        return np.asarray(sol.value(phase.Q))[:, -1], np.asarray(sol.value(phase.V))[:, -1]

    (q_f, qd_f), (q_e, qd_e) = release(fast, sol_f), release(exact, sol_e)
    # the optimum is flat along some joint motions: the same cost to 1e-6 leaves the release ~1e-3 rad apart
    np.testing.assert_allclose(q_f, q_e, atol=5e-3)
    np.testing.assert_allclose(qd_f, qd_e, atol=2e-2)


@pytest.fixture
def partial_solves_that_stop_early(monkeypatch):
    """Programmes built while the solves without the flat clearances' curvature may take 3 iterations."""
    monkeypatch.setattr(optimization, "PARTIAL_HESSIAN_MAX_ITERATIONS", 3)
    optimization._programme.cache_clear()
    yield
    optimization._programme.cache_clear()


def test_a_failed_solve_is_solved_again_with_the_exact_hessian(robot, partial_solves_that_stop_early):
    result = get_planner("opt")(robot).plan(REQUEST)  # the planner contract checks the plan
    assert result.diagnostics.iterations > 3
    assert any("the exact Hessian" in note for note in result.diagnostics.notes)
