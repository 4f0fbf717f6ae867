"""The PyBullet harness: the scene, the executor that plays a trajectory, and the judge."""
