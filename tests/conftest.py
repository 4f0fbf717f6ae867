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
