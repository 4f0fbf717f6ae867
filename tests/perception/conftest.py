"""One scene for the perception tests (building it loads the URDF: ~0.1 s); each test places what it needs."""

import pytest

from flipopt.box import Box
from flipopt.sim.scene import PERCEPTION_Q, Scene


@pytest.fixture(scope="module")
def scene():
    with Scene(Box()) as s:
        s.reset_arm(PERCEPTION_Q)
        yield s
