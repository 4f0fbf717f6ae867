"""``opt``'s programme as stored functions (flipopt.planners.nlp_functions): they solve as CasADi's Opti
solves the same programme, read back from disk they solve bit for bit as built, a new process plans from
the store without building the programme, every input is in the key, a damaged entry is built again, the
store keeps the most recently used entries, and it can be turned off; a stored programme is read ahead of
the planner, on its own thread, by plan_flip and flipopt flip."""

from __future__ import annotations

from dataclasses import replace

import os
import subprocess
import sys
import threading
from pathlib import Path

import numpy as np
import pytest

from flipopt.box import Box, BoxPose
from flipopt.grasp import plan_grasp
from flipopt.physics import FlipSpec
from flipopt.planners import nlp_functions
from flipopt.planners import opt_key, optimization
from flipopt.problem import PlanRequest
from flipopt.robot.model import RobotModel
from flipopt.planners.registry import get_planner
from flipopt.planners.nlp_functions import NlpFunctions
from flipopt.planners.optimization import (
    FlipProgramme,
    FlipSolver,
    IPOPT_OPTIONS,
    IPOPT_TOLERANCES,
    PARTIAL_HESSIAN_MAX_ITERATIONS,
    knot_guess,
)
from flipopt.planners.opt_key import request_key, store_key
from flipopt.problem import FlipProblem, RobotIdentity

PROJECT = Path(__file__).resolve().parents[2]
REQUEST = PlanRequest(Box(), BoxPose(0.55, -0.1, -0.4), FlipSpec("quarter"))


@pytest.fixture(scope="module")
def problem(robot):
    """The programme, its functions, and a grasp, target and warm start for REQUEST."""
    grasp = plan_grasp(REQUEST.box, REQUEST.box_pose, robot, table_height=REQUEST.table_height)
    opt = get_planner("opt")(robot)
    flip_problem = FlipProblem.of(robot, REQUEST, grasp)
    target = opt.releases.best(flip_problem)
    guess, brake = knot_guess(opt.warm_start(REQUEST, grasp))
    programme = FlipProgramme(robot, flip_problem)
    return dict(programme=programme, functions=programme.functions(), grasp=grasp, target=target, guess=guess,
                brake=brake, problem=flip_problem, planner=opt)


@pytest.fixture(scope="module")
def tiny():
    """A two-variable programme's functions: what the store's bookkeeping is tested on (kilobytes)."""
    import casadi as ca

    opti = ca.Opti()
    x, p = opti.variable(2), opti.parameter()
    opti.minimize(ca.sumsqr(x - p))
    opti.subject_to(x[0] + x[1] >= 1)
    opti.subject_to(opti.bounded(-2, x, 2))
    return NlpFunctions.of_opti(opti, {"x": x}, {"p": p}, {"x": x})


def test_a_programme_of_bounds_and_rows_solves_to_its_closed_form(tiny):
    x, stats = tiny.solve(tiny.x0, np.array([0.0]), {"print_level": 0, "sb": "yes"})
    assert stats["success"]
    np.testing.assert_allclose(x, [0.5, 0.5], atol=1e-7)  # the nearest point of x0 + x1 >= 1 to the origin
    np.testing.assert_allclose(tiny.solve(tiny.x0, np.array([5.0]), {"print_level": 0, "sb": "yes"})[0], [2, 2],
                               atol=1e-7)  # the bounds became IPOPT's variable bounds, and hold
    assert tiny.functions["nlp"].size1_out(1) == 1  # only the row that is not a bound


def _solve(functions: NlpFunctions, problem):
    solver = FlipSolver(functions, grasp_dwell_s=REQUEST.grasp_dwell_s, land_at=False, exact_hessian=False, coast_s=0.0)
    solver.set_problem(REQUEST.start_of(RobotModel()), problem["grasp"], problem["target"].end)
    solver.set_initial_guess(problem["guess"], flight_time=problem["target"].flight_time, brake=problem["brake"])
    return solver, solver.solve()


def test_the_functions_solve_as_opti_solves_the_same_programme(problem):
    """CasADi's Opti, given the same Hessian, finds the same simple bounds and takes IPOPT along the same path."""
    prog, functions = problem["programme"], problem["functions"]
    solver, solution = _solve(functions, problem)
    opti = prog.opti.copy()
    for name, symbol in prog.params.items():
        opti.set_value(symbol, solver.parameter_values[functions.parameters[name]])
    opti.set_initial(opti.x, solver.initial_guess)
    opti.solver("ipopt", {"expand": True, "detect_simple_bounds": True, "print_time": False,
                          "hess_lag": functions.functions["hess_lag"]},
                {"print_level": 0, "sb": "yes", "max_iter": PARTIAL_HESSIAN_MAX_ITERATIONS, **IPOPT_TOLERANCES,
                 **IPOPT_OPTIONS})
    sol = opti.solve()
    assert solution.stats["iter_count"] == opti.stats()["iter_count"]
    assert solution.value("cost") == pytest.approx(float(sol.value(opti.f)), rel=1e-9)
    np.testing.assert_allclose(solution.x, np.asarray(sol.value(opti.x)).ravel(), atol=1e-7)
    # the readout is what the symbols hold at the solution
    np.testing.assert_allclose(solution.values["hold_in.V"], np.asarray(sol.value(prog.phases["hold_in"].V)),
                               atol=1e-7)
    assert solution.value("duration") == pytest.approx(float(sol.value(prog.duration)), abs=1e-7)


def test_read_back_from_disk_they_solve_bit_for_bit_as_built(problem, tmp_path):
    functions = problem["functions"]
    functions.save(tmp_path / "entry")
    loaded = NlpFunctions.load(tmp_path / "entry")
    assert loaded.readout_names == functions.readout_names and loaded.flat_rows == functions.flat_rows
    assert loaded.variables.keys() == functions.variables.keys()
    for name, index in functions.variables.items():
        np.testing.assert_array_equal(loaded.variables[name], index)
    for name, index in functions.parameters.items():
        np.testing.assert_array_equal(loaded.parameters[name], index)
    np.testing.assert_array_equal(loaded.x0, functions.x0)
    (_, built), (_, read) = _solve(functions, problem), _solve(loaded, problem)
    assert built.stats["iter_count"] == read.stats["iter_count"]
    np.testing.assert_array_equal(read.x, built.x)


def _plan_in_a_new_process(extra_code: str = "") -> subprocess.CompletedProcess:
    code = ("import flipopt.planners.optimization as o\n"
            f"{extra_code}"
            "from flipopt.box import Box, BoxPose\n"
            "from flipopt.physics import FlipSpec\n"
            "from flipopt.problem import PlanRequest\n"
            "from flipopt.planners.registry import get_planner\n"
            "plan = get_planner('opt')().plan(PlanRequest(Box(), BoxPose(0.55, -0.1, -0.4), FlipSpec('quarter')))\n"
            "print(plan.diagnostics.iterations)")
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env={
        **os.environ, "PYTHONPATH": str(PROJECT)}, timeout=600)


def _planner_key(robot, problem) -> str:
    return request_key(problem["problem"], REQUEST)


def test_a_new_process_plans_from_the_store_without_building_the_programme(robot, problem):
    nlp_functions.save(_planner_key(robot, problem), problem["functions"])  # REQUEST's programme (the tests' store)
    refuse = ("def refuse(*args, **kwargs):\n"
              "    raise SystemExit('built the programme')\n"
              "o.FlipProgramme.__init__ = refuse\n")
    done = _plan_in_a_new_process(refuse)
    assert done.returncode == 0, done.stderr[-2000:]
    assert int(done.stdout.split()[-1]) > 0


def _store_key(model, dwell=0.3, land_at=False, **change) -> str:
    problem = FlipProblem(RobotIdentity.of(model), Box(), FlipSpec("quarter"), tuple(np.eye(4).ravel()), 1)
    return store_key(replace(problem, **change), dwell, land_at)


def _moved(robot):
    T = np.eye(4)
    T[:2, 3] = 0.1, -0.05
    return RobotIdentity.of(robot.at_base(T))


@pytest.mark.parametrize("change", [
    {"box": Box(size=(0.2, 0.05, 0.09))}, {"box": Box(mass=0.3)}, {"box": Box(com_offset=(0.01, 0.0, 0.0))},
    {"flip": FlipSpec("half")}, {"flip": FlipSpec("quarter", 0.1)}, {"spin_axis": 0}, {"table_height": 0.01},
    {"velocity_margin": 0.8}, {"acceleration_margin": 0.8}, {"dwell": 0.4}, {"land_at": True}, {"robot": _moved}])
def test_every_input_of_the_programme_is_in_the_key(robot, change):
    change = {k: v(robot) if callable(v) else v for k, v in change.items()}
    assert _store_key(robot, **change) != _store_key(robot)


def test_the_grasp_frame_is_a_parameter_not_in_the_key(robot):
    turned = tuple(np.diag([1.0, -1.0, -1.0, 1.0]).ravel())
    assert _store_key(robot, T_link7_box=turned) == _store_key(robot)


def test_a_change_to_the_source_is_a_new_key(robot, monkeypatch):
    before = _store_key(robot)
    monkeypatch.setattr(opt_key, "source_fingerprint", lambda *args: "edited")
    assert _store_key(robot) != before


def test_a_damaged_entry_is_built_again(robot, problem, tiny, monkeypatch, tmp_path, caplog):
    monkeypatch.setenv("FLIPOPT_CACHE_DIR", str(tmp_path))
    key = "k" * 64
    nlp_functions.save(key, tiny)
    assert nlp_functions.load(key) is not None
    (nlp_functions.stored(key) / "jac_g.casadi").write_bytes(b"not a function")
    assert nlp_functions.load(key) is None
    assert "could not be read" in caplog.text
    # the planner's programme then is built and stored again
    key = _planner_key(robot, problem)
    nlp_functions.save(key, tiny)
    (nlp_functions.stored(key) / "layout.json").write_text("{", encoding="utf-8")
    r = REQUEST
    solver = optimization.OptimizationPlanner(robot)._solver(problem["problem"], r.grasp_dwell_s, False, False)
    stored = nlp_functions.load(key)
    assert stored is not None
    np.testing.assert_array_equal(stored.x0, solver.functions.x0)
    assert stored.readout_names == problem["functions"].readout_names


def test_the_store_can_be_turned_off(tiny, monkeypatch):
    monkeypatch.setenv("FLIPOPT_CACHE_DIR", "off")
    assert nlp_functions.stored("k" * 64) is None
    nlp_functions.save("k" * 64, tiny)  # nothing written, no error
    assert nlp_functions.load("k" * 64) is None


def test_the_store_keeps_the_most_recently_used_entries(tiny, monkeypatch, tmp_path):
    monkeypatch.setenv("FLIPOPT_CACHE_DIR", str(tmp_path))
    monkeypatch.setattr(nlp_functions, "MAX_STORED", 2)
    keys = ["a" * 64, "b" * 64, "c" * 64]
    for i, key in enumerate(keys[:2]):
        nlp_functions.save(key, tiny)
        os.utime(nlp_functions.stored(key), (1000.0 + i, 1000.0 + i))  # a written before b
    assert nlp_functions.load(keys[0]) is not None  # a read: now the most recent
    nlp_functions.save(keys[2], tiny)
    assert sorted(p.name for p in (tmp_path / "opt-programmes").iterdir()) == [keys[0], keys[2]]


@pytest.fixture
def fresh_process_store(monkeypatch, tmp_path):
    """An empty store, and nothing read or being read ahead in this process."""
    monkeypatch.setenv("FLIPOPT_CACHE_DIR", str(tmp_path))
    monkeypatch.setattr(nlp_functions, "_asked", set())
    monkeypatch.setattr(nlp_functions, "_ahead", {})


def test_a_programme_read_ahead_is_what_load_returns_read_once_on_the_read_ahead_thread(tiny, monkeypatch,
                                                                                        fresh_process_store):
    key = "r" * 64
    assert not nlp_functions.read_ahead(key)  # not stored: nothing to read (the planner builds it)
    nlp_functions.save(key, tiny)
    reads = []
    real = NlpFunctions.load.__func__  # type: ignore[attr-defined]

    def load(cls, directory, threads=2):
        reads.append((threading.current_thread().name, threads))
        return real(cls, directory, threads)

    monkeypatch.setattr(NlpFunctions, "load", classmethod(load))
    assert nlp_functions.threadsafe_symbolics()  # CasADi's wheel: atomic reference counts (what threads rely on)
    assert nlp_functions.read_ahead(key)
    assert not nlp_functions.read_ahead(key)  # being read already
    functions = nlp_functions.load(key)
    assert functions is not None and not nlp_functions.read_ahead(key)  # read in this process already
    assert len(reads) == 1 and reads[0][0].startswith("flipopt-read-ahead") and reads[0][1] == 1
    np.testing.assert_allclose(functions.solve(functions.x0, np.array([0.0]), {"print_level": 0, "sb": "yes"})[0],
                               [0.5, 0.5], atol=1e-7)


def test_a_damaged_entry_read_ahead_is_built_again(tiny, caplog, fresh_process_store):
    key = "d" * 64
    nlp_functions.save(key, tiny)
    (nlp_functions.stored(key) / "hess_lag.casadi").write_bytes(b"not a function")
    assert nlp_functions.read_ahead(key)
    assert nlp_functions.load(key) is None and "could not be read" in caplog.text


def test_nothing_is_read_ahead_when_the_store_is_off(tiny, monkeypatch, fresh_process_store):
    monkeypatch.setenv("FLIPOPT_CACHE_DIR", "off")
    assert not nlp_functions.read_ahead("k" * 64)


READ_AHEAD_TRACE = """
import sys, threading
from flipopt.planners import nlp_functions
from flipopt.planners.nlp_functions import NlpFunctions
real_load, real_read_ahead = NlpFunctions.load.__func__, nlp_functions.read_ahead
def load(cls, directory, threads=2):
    print("read on", threading.current_thread().name)
    return real_load(cls, directory, threads)
def read_ahead(key):
    print("read ahead; planner imported:", "flipopt.planners.optimization" in sys.modules)
    return real_read_ahead(key)
NlpFunctions.load = classmethod(load)
nlp_functions.read_ahead = read_ahead
"""


@pytest.mark.parametrize("caller", [
    "import flipopt\nplan = flipopt.plan_flip((0.55, -0.1, -0.4), planner='opt')\nprint(plan.diagnostics.iterations)",
    "from flipopt.cli import main\nmain(['flip', '--x', '0.55', '--y', '-0.1', '--yaw', '-0.4', '--planner', 'opt',"
    " '--out', sys.argv[1]])"])
def test_a_fresh_process_reads_opts_programme_ahead_of_the_planner(robot, problem, caller, tmp_path):
    """plan_flip and flipopt flip start reading the stored programme before the planner's imports, under
    the key the planner then asks for: one read, on the read-ahead thread."""
    nlp_functions.save(_planner_key(robot, problem), problem["functions"])  # REQUEST's programme (the tests' store)
    done = subprocess.run([sys.executable, "-c", READ_AHEAD_TRACE + caller, str(tmp_path / "flip")],
                          capture_output=True, text=True, env={**os.environ, "PYTHONPATH": str(PROJECT)}, timeout=600)
    assert done.returncode == 0, done.stderr[-2000:]
    lines = done.stdout.splitlines()
    reads = [line for line in lines if line.startswith("read on")]
    assert len(reads) == 1 and reads[0].split()[2].startswith("flipopt-read-ahead"), done.stdout
    assert next(line for line in lines if line.startswith("read ahead")).endswith("planner imported: False")
