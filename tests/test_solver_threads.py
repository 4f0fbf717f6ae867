"""CasADi's bundled OpenBLAS (MUMPS's BLAS under IPOPT) runs on one thread in flipopt's processes."""

import ctypes
import os
import subprocess
import sys

from flipopt.runtime.solver_threads import limit_solver_threads


def test_casadis_openblas_is_set_to_one_thread():
    if "OPENBLAS_NUM_THREADS" in os.environ:  # then OpenBLAS obeys the user, and flipopt leaves it alone
        assert limit_solver_threads() is None
        return
    path = limit_solver_threads()
    assert path is not None and "casadi" in path
    assert ctypes.CDLL(path).openblas_get_num_threads() == 1


def test_the_users_setting_is_left_alone():
    code = ("import os; os.environ['OPENBLAS_NUM_THREADS'] = '2'\n"
            "from flipopt.runtime.solver_threads import limit_solver_threads\n"
            "print(limit_solver_threads())")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "None"


def test_the_opt_programme_limits_the_threads_before_it_solves():
    code = ("import ctypes\n"
            "from flipopt.planners.optimization import FlipProgramme, FlipSolver\n"
            "from flipopt.runtime.solver_threads import LIBRARY_PATTERN, limit_solver_threads\n"
            "from flipopt.planners.registry import get_planner\n"
            "from flipopt import Box, FlipSpec\n"
            "from flipopt.problem import FlipProblem, RobotIdentity\n"
            "robot = get_planner('ruckig')().robot\n"
            "problem = FlipProblem(RobotIdentity.of(robot), Box(), FlipSpec('quarter'), (0.0,) * 16, 1)\n"
            "functions = FlipProgramme(robot, problem).functions()\n"
            "FlipSolver(functions, grasp_dwell_s=0.3, land_at=False, exact_hessian=False, coast_s=0.0)\n"
            "print(limit_solver_threads.cache_info().currsize, "
            "ctypes.CDLL(limit_solver_threads()).openblas_get_num_threads())")
    env = {k: v for k, v in os.environ.items() if k != "OPENBLAS_NUM_THREADS"}
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, env=env).stdout
    assert out.split() == ["1", "1"]
