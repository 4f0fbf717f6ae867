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
from flipopt.problem import PlanRequest
from flipopt.planners.registry import get_planner
import flipopt.planners.optimization as optimization
from flipopt.planners.opt_key import EXACT_HESSIAN, FLAT_CLEARANCES
from flipopt.planners.optimization import FlipProgramme, FlipSolver, knot_guess
from flipopt.release.brake import CLEARANCES
from flipopt.problem import FlipProblem

REQUEST = PlanRequest(Box(), BoxPose(0.6, 0.1, 0.3), FlipSpec("quarter"))


@pytest.fixture(scope="module")
def programme(robot):
    grasp = plan_grasp(REQUEST.box, REQUEST.box_pose, robot, table_height=REQUEST.table_height)
    return FlipProgramme(robot, FlipProblem.of(robot, REQUEST, grasp)), grasp


@pytest.fixture(scope="module")
def solved(robot, programme):
    """The same request solved with the default Hessian and with the exact one."""
    prog, grasp = programme
    planner = get_planner("opt")(robot)
    target = planner.releases.best(planner.releases.problem(REQUEST, grasp))
    guess, brake = knot_guess(planner.warm_start(REQUEST, grasp))
    partial = FlipSolver(prog.functions(), grasp_dwell_s=REQUEST.grasp_dwell_s, land_at=False, exact_hessian=False,
                         coast_s=0.0)
    out = {}
    for exact, solver in ((False, partial), (True, partial.exact())):
        solver.set_problem(REQUEST.start_of(robot), grasp, target.end)
        solver.set_initial_guess(guess, flight_time=target.flight_time, brake=brake)
        out[exact] = (solver, solver.solve())
    return out


def test_the_default_leaves_the_hands_clearance_curvature_out():
    assert EXACT_HESSIAN is False
    assert set(FLAT_CLEARANCES) <= set(CLEARANCES)
    assert "table" not in FLAT_CLEARANCES and "fall column" not in FLAT_CLEARANCES


def test_every_kind_of_clearance_reports_its_rows(programme):
    prog = programme[0]
    assert set(prog.clearance_rows) == set(CLEARANCES)
    rows = sorted((r.start, r.stop) for ranges in prog.clearance_rows.values() for r in ranges)
    assert all(stop > start for start, stop in rows)
    assert all(a[1] <= b[0] for a, b in itertools.pairwise(rows))  # disjoint
    assert sum(len(r) for r in prog.clearance_rows["table"]) == 2 * (2 * 13 + 9)  # the throw's 26, the brake's 9


def test_the_hessian_handed_to_ipopt_is_ipopts_own_exact_one_without_the_clearance_rows(programme, solved):
    """Against IPOPT's exact Hessian as CasADi's Opti builds it for the same programme (its own map of which
    rows are simple bounds)."""
    prog, _ = programme
    opti = prog.opti
    functions = solved[False][0].functions
    p = solved[False][0].parameter_values
    for name, symbol in prog.params.items():
        opti.set_value(symbol, p[functions.parameters[name]])
    opti.set_initial(opti.x, solved[False][1].x)
    opti.solver("ipopt", {"expand": True, "detect_simple_bounds": True}, {"max_iter": 0, "print_level": 0, "sb": "yes"})
    opti.solve_limited()  # no iterations: what is wanted is the solver it builds
    exact = opti.debug.casadi_solver.get_function("nlp_hess_l")
    partial, nothing_left_out = functions.functions["hess_lag"], functions.with_exact_hessian().functions["hess_lag"]
    rng = np.random.default_rng(3)
    x = solved[False][1].x + 1e-3 * rng.standard_normal(opti.nx)
    n_rows = exact.sparsity_in(3).shape[0]  # IPOPT's rows: those that are not simple bounds
    assert n_rows == functions.functions["nlp"].size1_out(1)
    lam = rng.standard_normal(n_rows)
    # which of IPOPT's rows are clearance rows: Opti's own index map
    flat = set().union(*(r for kind in FLAT_CLEARANCES for r in prog.clearance_rows[kind]))
    reduced = {opti.advanced.g_index_reduce_g(i): i for i in range(opti.ng)}
    reduced.pop(-1, None)
    assert sorted(reduced) == list(range(n_rows))
    is_clearance = np.array([reduced[j] in flat for j in range(n_rows)])
    assert 100 < is_clearance.sum() < n_rows  # the hand's clearance rows along the brake are there
    assert tuple(np.flatnonzero(is_clearance)) == functions.flat_rows
    H_exact = np.asarray(exact(x, p, 1.3, lam).full())
    np.testing.assert_allclose(np.asarray(nothing_left_out(x, p, 1.3, lam).full()), H_exact, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(np.asarray(partial(x, p, 1.3, lam).full()),
                               np.asarray(exact(x, p, 1.3, np.where(is_clearance, 0.0, lam)).full()),
                               rtol=1e-9, atol=1e-9)
    assert not np.allclose(np.asarray(partial(x, p, 1.3, lam).full()), H_exact)  # and it does leave something out


def test_both_hessians_reach_the_same_optimum(solved):
    (_, fast), (_, exact) = solved[False], solved[True]
    assert fast.stats["success"] and exact.stats["success"]
    assert fast.value("cost") == pytest.approx(exact.value("cost"), rel=1e-6)
    assert fast.value("duration") == pytest.approx(exact.value("duration"), abs=1e-4)
    (q_f, qd_f), (q_e, qd_e) = ((s.values["hold_in.Q"][:, -1], s.values["hold_in.V"][:, -1]) for s in (fast, exact))
    # the optimum is flat along some joint motions: the same cost to 1e-6 leaves the release ~1e-3 rad apart
    np.testing.assert_allclose(q_f, q_e, atol=5e-3)
    np.testing.assert_allclose(qd_f, qd_e, atol=2e-2)


@pytest.fixture
def partial_solves_that_stop_early(monkeypatch):
    """Solves without the flat clearances' curvature may take 3 iterations (read at each solve)."""
    monkeypatch.setattr(optimization, "PARTIAL_HESSIAN_MAX_ITERATIONS", 3)


def test_a_failed_solve_is_solved_again_with_the_exact_hessian(robot, partial_solves_that_stop_early):
    result = get_planner("opt")(robot).plan(REQUEST)  # the planner contract checks the plan
    assert result.diagnostics.iterations > 3
    assert any("the exact Hessian" in note for note in result.diagnostics.notes)
