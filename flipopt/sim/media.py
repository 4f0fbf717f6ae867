"""Pictures of a flip: an animated GIF from the side camera and the paper's Fig. 5 (the flipping
joints' angular velocity against time, with the release instant marked)."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from flipopt.robot.model import RobotModel

if TYPE_CHECKING:
    from flipopt.sim.scene import Scene
    from flipopt.trajectory import Trajectory


class FrameRecorder:
    """An ``on_step`` callback for :func:`flipopt.sim.executor.execute` that renders the side camera
    every ``1/fps`` s of simulated time within [start_s, stop_s] (or, after :meth:`around_release`,
    from ``before_s`` before the plan's release to ``after_s`` after it)."""

    def __init__(self, start_s: float = 0.0, stop_s: float = float("inf"), fps: float = 20.0):
        self.start_s, self.stop_s, self.period = start_s, stop_s, 1.0 / fps
        self.frames: list[np.ndarray] = []
        self._next = start_s

    def around_release(self, release_time: float, before_s: float = 1.5, after_s: float = 2.0) -> FrameRecorder:
        """Record from ``before_s`` before the release to ``after_s`` after it [s]."""
        self.start_s, self.stop_s = max(0.0, release_time - before_s), release_time + after_s
        self._next = self.start_s
        return self

    def __call__(self, t: float, scene: Scene) -> None:
        if self.start_s <= t <= self.stop_s and t >= self._next:
            self.frames.append(scene.render(scene.config.side).rgb)
            self._next += self.period


def write_gif(frames: list[np.ndarray], path: str | Path, fps: float = 20.0) -> Path:
    """Write ``frames`` (H, W, 3) uint8 as an animated GIF at ``fps`` frames per second."""
    from PIL import Image

    if not frames:
        raise ValueError("no frames to write")
    images = [Image.fromarray(f) for f in frames]
    path = Path(path)
    images[0].save(path, save_all=True, append_images=images[1:], duration=round(1000 / fps), loop=0)
    return path


def plot_joint_velocities(trajectory: Trajectory, path: str | Path, robot: RobotModel | None = None,
                          window_s: float = 1.5) -> Path:
    """The paper's Fig. 5, within the limits: each joint's velocity as a fraction of its published limit
    around the throw, with the release instant marked."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    robot = robot or RobotModel()
    t, qd = trajectory.t, trajectory.qd
    release = trajectory.require_release()
    mask = (t >= release - window_s) & (t <= release + 0.5)
    fig, ax = plt.subplots(figsize=(7, 3.6), dpi=110)
    for j in range(qd.shape[1]):
        ax.plot(t[mask] - release, qd[mask, j] / robot.limits.velocity[j], label=f"joint {j + 1}")
    ax.axvline(0.0, color="k", linestyle="--", linewidth=1)
    ax.text(0.01, 0.95, "release", transform=ax.get_xaxis_transform(), va="top")
    ax.axhline(1.0, color="grey", linewidth=0.8)
    ax.axhline(-1.0, color="grey", linewidth=0.8)
    ax.set_xlabel("time from release [s]")
    ax.set_ylabel("joint velocity / published limit")
    ax.set_title("Joint velocities through the throw (cf. the paper's Fig. 5)")
    ax.legend(ncol=4, fontsize=7, loc="lower left")
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path)
    plt.close(fig)
    return path
