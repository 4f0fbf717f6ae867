"""`import flipopt` is fast: no Pinocchio, CasADi or PyBullet work at import time."""

import subprocess
import sys


def test_import_loads_no_heavy_library():
    code = (
        "import sys, time; t = time.perf_counter(); import flipopt; dt = time.perf_counter() - t; "
        "heavy = [m for m in ('pinocchio', 'casadi', 'pybullet', 'placo', 'toppra', 'ruckig', 'scipy') "
        "if m in sys.modules]; "
        "print(dt, ','.join(heavy))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.split()
    assert len(out) == 1, f"heavy modules imported by 'import flipopt': {out[1]}"
    assert float(out[0]) < 0.5


def test_public_names_resolve_lazily():
    import flipopt

    assert flipopt.Box().size == (0.20, 0.05, 0.08)
    assert flipopt.RobotModel.__name__ == "RobotModel"
    assert "RobotModel" in dir(flipopt)


def test_every_public_name_resolves():
    import flipopt

    for name in flipopt.__all__:
        assert getattr(flipopt, name) is not None, name


def test_the_flip_physics_and_opts_store_key_import_without_scipy_or_casadi():
    """What a plan's request and ``opt``'s store key need imports without SciPy (about 0.35 s) or CasADi, so
    that a fresh process can start reading ``opt``'s programme before it imports the planner
    (flipopt.planners.opt_key.read_ahead); SciPy is imported where a flight or a root is computed."""
    code = (
        "import sys; import flipopt.physics, flipopt.planning, flipopt.planners.opt_key; "
        "from flipopt.planning import flip_request; from flipopt.planners.opt_key import request_key; "
        "from flipopt.robot.model import RobotModel; from flipopt.grasp import plan_grasp; "
        "from flipopt.problem import FlipProblem; robot = RobotModel(); r = flip_request((0.6, 0.0, 0.0)); "
        "key = request_key(FlipProblem.of(robot, r, plan_grasp(r.box, r.box_pose, robot)), r); "
        "print(len(key), ','.join(m for m in ('scipy', 'casadi') if m in sys.modules) or '-'); "
        "from flipopt.physics import BoxState, simulate_flight; import numpy as np; from flipopt.box import Box; "
        "simulate_flight(Box(), BoxState(np.array([0, 0, 0.5]), np.eye(3), np.zeros(3), np.array([0, 3.0, 0]))); "
        "print('scipy' in sys.modules)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.split()
    assert out == ["64", "-", "True"]
