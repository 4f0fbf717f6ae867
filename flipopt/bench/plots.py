"""The benchmark's figures (matplotlib, Agg backend: no display needed).

* ``outcomes_xy.png``: every pose in the world x-y plane [m], per planner, marked by outcome (the
  paper's Fig. 8), with the robot's base at the origin.
* ``outcomes_yaw.png``: outcome against the box's yaw [deg], per planner (the paper's Fig. 9), with
  the success rate per 30-degree bin.
* ``plan_times.png``: the distribution of planning times per planner [s], log scale.

The outcome is the simulated verdict (upright / fell) where the run was simulated, else solved / not
solved.
"""

from __future__ import annotations

import math
from itertools import pairwise
from pathlib import Path
from types import ModuleType

import numpy as np

from flipopt.bench.tasks import BenchRow
from flipopt.scenario import ProblemSet

YAW_BIN_DEG = 30.0
"""Width of the yaw bins of ``outcomes_yaw.png`` [deg]."""


def _pyplot() -> ModuleType:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def outcome(row: BenchRow) -> bool:
    """Whether a row counts as a success: upright if simulated, else solved."""
    return row.sim_success == "true" if row.sim_success else row.solved


def _labels(rows: list[BenchRow]) -> tuple[str, str]:
    return ("upright", "fell or failed") if any(r.sim_success for r in rows) else ("solved", "not solved")


def _planners(rows: list[BenchRow]) -> list[str]:
    return list(dict.fromkeys(r.planner for r in rows))


def plot_outcomes_xy(rows: list[BenchRow], problems: ProblemSet, path: Path) -> Path:
    """Outcomes over the world x-y plane, one panel per planner."""
    plt = _pyplot()
    poses = dict(problems.poses)
    names = _planners(rows)
    good, bad = _labels(rows)
    fig, axes = plt.subplots(1, len(names), figsize=(4.2 * len(names), 4.2), squeeze=False)
    for ax, name in zip(axes[0], names, strict=True):
        mine = [r for r in rows if r.planner == name]
        for ok, colour, marker, label in ((True, "tab:green", "o", good), (False, "tab:red", "x", bad)):
            pts = np.array([[poses[r.problem_id].x, poses[r.problem_id].y] for r in mine if outcome(r) == ok])
            if len(pts):
                ax.scatter(pts[:, 0], pts[:, 1], s=18, c=colour, marker=marker, label=f"{label} ({len(pts)})")
        ax.plot(0, 0, "ks", ms=7, label="robot base")
        ax.set_title(f"{name}: {sum(outcome(r) for r in mine)}/{len(mine)}")
        ax.set_xlabel("x [m]")
        ax.set_ylabel("y [m]")
        ax.set_aspect("equal")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, loc="lower left")
    fig.suptitle(f"{problems.name}: outcome by box position (world frame)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def plot_outcomes_yaw(rows: list[BenchRow], problems: ProblemSet, path: Path) -> Path:
    """Outcome against yaw per planner, with each yaw bin's success rate."""
    plt = _pyplot()
    poses = dict(problems.poses)
    names = _planners(rows)
    good, bad = _labels(rows)
    edges = np.arange(-180.0, 180.0 + YAW_BIN_DEG, YAW_BIN_DEG)
    fig, ax = plt.subplots(figsize=(8.5, 1.2 + 0.9 * len(names)))
    for k, name in enumerate(names):
        mine = [r for r in rows if r.planner == name]
        yaw = np.array([math.degrees(math.remainder(poses[r.problem_id].yaw, 2 * math.pi)) for r in mine])
        ok = np.array([outcome(r) for r in mine])
        ax.scatter(yaw[ok], np.full(ok.sum(), k), c="tab:green", marker="o", s=16,
                   label=good if k == 0 else None)
        ax.scatter(yaw[~ok], np.full((~ok).sum(), k + 0.15), c="tab:red", marker="x", s=22,
                   label=bad if k == 0 else None)
        for lo, hi in pairwise(edges):
            inside = (yaw >= lo) & (yaw < hi)
            if inside.any():
                ax.text(0.5 * (lo + hi), k - 0.32, f"{100 * ok[inside].mean():.0f}%", ha="center", fontsize=6)
    ax.set_yticks(range(len(names)), names)
    ax.set_ylim(-0.6, len(names) - 0.4)
    ax.set_xlim(-180, 180)
    ax.set_xticks(edges)
    ax.set_xlabel("box yaw [deg] (the percentages: success per 30-degree bin)")
    ax.grid(axis="x", alpha=0.3)
    ax.legend(fontsize=7, loc="upper right", ncol=2)
    ax.set_title(f"{problems.name}: outcome by box yaw")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def plot_plan_times(rows: list[BenchRow], path: Path) -> Path:
    """Planning-time distribution per planner (solved poses), log scale."""
    plt = _pyplot()
    names = [n for n in _planners(rows) if any(r.solved and r.planner == n for r in rows)]
    data = [[r.plan_time_s for r in rows if r.planner == n and r.solved] for n in names]
    fig, ax = plt.subplots(figsize=(1.6 + 1.4 * max(1, len(names)), 3.6))
    if data:
        ax.boxplot(data, whis=(5, 95), showfliers=True)
        ax.set_xticks(range(1, len(names) + 1), [f"{n}\n(median {1000 * np.median(d):.0f} ms)"
                                                 for n, d in zip(names, data, strict=True)], fontsize=8)
    ax.set_yscale("log")
    ax.set_ylabel("planning time [s]")
    ax.set_title("planning time per pose (box: quartiles, whiskers: 5-95 %)", fontsize=9)
    ax.grid(axis="y", alpha=0.3, which="both")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def write_plots(rows: list[BenchRow], problems: ProblemSet, out: Path) -> list[Path]:
    """All three figures into ``out``; returns their paths."""
    out.mkdir(parents=True, exist_ok=True)
    return [plot_outcomes_xy(rows, problems, out / "outcomes_xy.png"),
            plot_outcomes_yaw(rows, problems, out / "outcomes_yaw.png"),
            plot_plan_times(rows, out / "plan_times.png")]
