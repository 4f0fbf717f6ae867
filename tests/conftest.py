"""Shared fixtures: one robot model per test session (loading the URDF takes ~10 ms)."""

import atexit
import os
import shutil
import tempfile

import numpy as np
import pytest

from flipopt.release.targets import ReleaseTargets
from flipopt.robot.model import RobotModel


# Release targets and opt's programmes are stored on disk between processes (flipopt.runtime.disk_cache): the tests
# start with an empty store of their own (never the user's), shared by the CLI subprocesses and benchmark
# workers they start. Each pytest-xdist worker (-n) has its own, as a process of its own would: a target
# that another worker solved and stored in the meantime can differ from this process's own solve in the last
# bit, and tests read back what they solved bit for bit. The main pytest process makes the folder the
# workers' stores live in (they inherit _TEST_STORES) and removes it when they are done.
_TEST_STORES = "FLIPOPT_TEST_STORES"
if os.environ.get("PYTEST_XDIST_WORKER") and os.path.isdir(os.environ.get(_TEST_STORES, "")):
    _STORE = tempfile.mkdtemp(prefix=f"{os.environ['PYTEST_XDIST_WORKER']}-", dir=os.environ[_TEST_STORES])
else:
    _STORE = tempfile.mkdtemp(prefix="flipopt-test-store-")
    os.environ[_TEST_STORES] = _STORE
    atexit.register(shutil.rmtree, _STORE, ignore_errors=True)
os.environ["FLIPOPT_CACHE_DIR"] = _STORE

# Files whose tests ask the same costly question, run on one xdist worker so that it is answered once (the
# answer is kept in the process, not in the store): the three-quarter flip's envelope at (0.55, 0, 0), which
# the contract's refusal and the flip command's refusal both search (about 30 s).
_ONE_WORKER = {"tests/planners/test_contract.py": "envelope", "tests/test_demo_cli.py": "envelope"}


@pytest.hookimpl(optionalhook=True, tryfirst=True)
def pytest_xdist_make_scheduler(config, log):
    """--dist loadfile (pyproject's addopts), a file to a worker, with the files of _ONE_WORKER together."""
    if config.getvalue("dist") != "loadfile":
        return None
    from xdist.scheduler import LoadFileScheduling

    class Scheduling(LoadFileScheduling):
        def _split_scope(self, nodeid: str) -> str:
            file = super()._split_scope(nodeid)
            return _ONE_WORKER.get(file, file)

    return Scheduling(config, log)


@pytest.fixture(scope="session")
def robot() -> RobotModel:
    return RobotModel()


@pytest.fixture(scope="session")
def releases(robot: RobotModel) -> ReleaseTargets:
    """The session robot's releases, solved once (and kept in the session's store)."""
    return ReleaseTargets(robot)


@pytest.fixture(scope="module")
def can_scene():
    """A cell holding the YCB tomato soup can (a cylinder lying on its side), the arm out of the camera's view."""
    from flipopt.box import Box
    from flipopt.sim.scene import Scene

    with Scene(Box.cylinder(0.066, 0.101, 0.349)) as scene:
        scene.reset_arm(scene.robot.description.perception_q)
        yield scene


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(20261214)


# Property tests draw the same examples on every run (CI must not depend on luck); a failure found
# while developing is still shrunk and reported.
from hypothesis import settings  # noqa: E402

settings.register_profile("flipopt", derandomize=True, deadline=None, print_blob=True)
settings.load_profile("flipopt")
