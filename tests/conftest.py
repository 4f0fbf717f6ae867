"""Shared fixtures: one robot model per test session (loading the URDF takes ~10 ms)."""

import numpy as np
import pytest

from flipopt.robot.model import RobotModel


@pytest.fixture(scope="session")
def robot() -> RobotModel:
    return RobotModel()


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(20261214)


# Property tests draw the same examples on every run (CI must not depend on luck); a failure found
# while developing is still shrunk and reported.
from hypothesis import settings  # noqa: E402

settings.register_profile("flipopt", derandomize=True, deadline=None, print_blob=True)
settings.load_profile("flipopt")
