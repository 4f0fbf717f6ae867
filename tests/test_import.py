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
