"""Shared fixtures: one robot model per test session (loading the URDF takes ~10 ms)."""

import atexit
import os
import shutil
import tempfile

import numpy as np
import pytest

from flipopt.release.targets import ReleaseTargets
from flipopt.robot.model import RobotModel


# Release targets are stored on disk between processes (flipopt.release.store): the tests start with an
# empty store of their own (never the user's), shared by the CLI subprocesses and benchmark workers they
# start.
_STORE = tempfile.mkdtemp(prefix="flipopt-test-store-")
os.environ["FLIPOPT_CACHE_DIR"] = _STORE
atexit.register(shutil.rmtree, _STORE, ignore_errors=True)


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
    from flipopt.sim.scene import PERCEPTION_Q, Scene

    with Scene(Box.cylinder(0.066, 0.101, 0.349)) as scene:
        scene.reset_arm(PERCEPTION_Q)
        yield scene


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(20261214)


# Property tests draw the same examples on every run (CI must not depend on luck); a failure found
# while developing is still shrunk and reported.
from hypothesis import settings  # noqa: E402

settings.register_profile("flipopt", derandomize=True, deadline=None, print_blob=True)
settings.load_profile("flipopt")
