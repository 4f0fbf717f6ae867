"""One scene for the perception tests (building it loads the URDF: ~0.1 s); each test places what it needs."""

import pytest

from flipopt.box import Box
from flipopt.sim.scene import Scene


@pytest.fixture(scope="module")
def scene():
    with Scene(Box()) as s:
        s.reset_arm(s.robot.description.perception_q)
        yield s
