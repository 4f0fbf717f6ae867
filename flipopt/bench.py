"""The planner-comparison benchmark: every pose of a problem set with every planner.

Writes ``results.csv`` (one row per pose and planner) and ``summary.md`` (per planner: solve rate,
median and 95th-percentile planning time, trajectory duration, limit ratios; the machine and library
versions). Planning times are wall times of ``Planner.plan`` (IK, programme solve and the contract
check); each planner plans the set's first pose once before timing starts, so that building its
programmes (done once per box and flip) is not counted against a pose. Simulation columns stay empty
until the simulator lands.
"""

from __future__ import annotations

import csv
import math
import platform
import time
from dataclasses import asdict, dataclass
from importlib import metadata
from pathlib import Path
from typing import Callable

import numpy as np

from flipopt.errors import FlipoptError
from flipopt.scenario import ProblemSet

RESULT_COLUMNS = ("problem_id", "planner", "solved", "error", "plan_time_s", "duration_s", "max_qd_ratio",
                  "max_qdd_ratio", "release_spin", "predicted_tilt_deg", "sim_success", "final_tilt_deg")


@dataclass(frozen=True)
class BenchRow:
    """One pose planned by one planner (SI units; ratios to the published limits)."""

    problem_id: str
    planner: str
    solved: bool
    error: str
    plan_time_s: float
    duration_s: float = math.nan
    max_qd_ratio: float = math.nan
    max_qdd_ratio: float = math.nan
    release_spin: float = math.nan
    predicted_tilt_deg: float = math.nan
    sim_success: str = ""
    final_tilt_deg: str = ""


def run_planner_on(planner, problems: ProblemSet, pose_id: str, pose, scene=None, perceive: bool = True) -> BenchRow:
    """Plan one pose (and, given a scene, perceive, simulate and judge it); a FlipoptError becomes an
    unsolved row with its type and message."""
    if scene is not None:
        return _simulated_row(planner, problems, pose_id, pose, scene, perceive)
    from flipopt.planners.base import PlanRequest

    base = problems.base
    request = PlanRequest(box=base.box, box_pose=pose, flip=base.flip_spec(), table_height=base.table_height)
    started = time.perf_counter()
    try:
        plan = planner.plan(request)
    except FlipoptError as exc:
        return BenchRow(pose_id, planner.name, False, f"{type(exc).__name__}: {exc}", time.perf_counter() - started)
    elapsed = time.perf_counter() - started
    res = plan.diagnostics.residuals
    return BenchRow(pose_id, planner.name, True, "", elapsed, plan.trajectory.duration, res["max_velocity_ratio"],
                    res["max_acceleration_ratio"], plan.spin, plan.predicted_landing.tilt_deg)


def _simulated_row(planner, problems: ProblemSet, pose_id: str, pose, scene, perceive: bool) -> BenchRow:
    from flipopt.run import run_flip

    base = problems.base
    started = time.perf_counter()
    try:
        run = run_flip(pose, box=base.box, planner=planner.name, flip=base.flip_spec(), perceive=perceive,
                       noise_sigma=0.001 if perceive else 0.0, seed=hash(pose_id) % 2**31,
                       table_height=base.table_height, scene=scene)
    except FlipoptError as exc:
        return BenchRow(pose_id, planner.name, False, f"{type(exc).__name__}: {exc}", time.perf_counter() - started)
    plan, res = run.plan, run.plan.diagnostics.residuals
    return BenchRow(pose_id, planner.name, True, "", run.timings["planning_s"], plan.trajectory.duration,
                    res["max_velocity_ratio"], res["max_acceleration_ratio"], plan.spin,
                    plan.predicted_landing.tilt_deg, str(run.success).lower(), f"{run.verdict.final_tilt_deg:.2f}")


def run_benchmark(problems: ProblemSet, planner_names: list[str], *, simulate: bool = False, perceive: bool = True,
                  progress: Callable[[int, int], None] | None = None) -> list[BenchRow]:
    """Every pose with every planner, serially; with ``simulate``, each flip is also perceived (unless
    ``perceive`` is False), simulated and judged. ``progress(done, total)`` is called after each pose."""
    from flipopt.planners.base import get_planner
    from flipopt.robot.model import RobotModel

    robot = RobotModel()
    rows: list[BenchRow] = []
    total = len(planner_names) * len(problems.poses)
    done = 0
    scene = None
    if simulate:
        from flipopt.sim.scene import Scene

        scene = Scene(problems.base.box, robot, table_height=problems.base.table_height)
    for name in planner_names:
        planner = get_planner(name)(robot)
        run_planner_on(planner, problems, *problems.poses[0])  # warm-up: builds the programmes once
        for pose_id, pose in problems.poses:
            rows.append(run_planner_on(planner, problems, pose_id, pose, scene, perceive))
            done += 1
            if progress:
                progress(done, total)
    if scene is not None:
        scene.close()
    return rows


def write_results(rows: list[BenchRow], path: Path) -> Path:
    """``results.csv``: one row per pose and planner, columns :data:`RESULT_COLUMNS`."""
    path.parent.mkdir(parents=True, exist_ok=True)
    with path.open("w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=RESULT_COLUMNS)
        writer.writeheader()
        for row in rows:
            writer.writerow({k: _fmt(v) for k, v in asdict(row).items()})
    return path


def _fmt(value):
    if isinstance(value, float):
        return "" if math.isnan(value) else repr(value)
    return value


def machine_summary() -> str:
    """The machine and the versions of the libraries that do the work."""
    import os

    versions = ", ".join(f"{p} {metadata.version(p)}" for p in ("pin", "casadi", "placo", "ruckig", "toppra", "numpy", "scipy"))
    return (f"{platform.platform()}, {os.cpu_count()} cores, Python {platform.python_version()}; {versions}")


def summarise(rows: list[BenchRow], problems: ProblemSet) -> str:
    """``summary.md``'s text: a table per planner and the machine."""
    lines = [f"# Benchmark: {problems.name} ({len(problems.poses)} poses, {problems.base.turn} flip)", "",
             "| planner | solved | median plan time [s] | p95 plan time [s] | median duration [s] | "
             "max qd ratio | max qdd ratio | median spin [rad/s] |",
             "|---|---|---|---|---|---|---|---|"]
    for name in dict.fromkeys(r.planner for r in rows):
        mine = [r for r in rows if r.planner == name]
        ok = [r for r in mine if r.solved]
        t = np.array([r.plan_time_s for r in ok]) if ok else np.array([math.nan])
        def stat(attr, f):
            values = [getattr(r, attr) for r in ok]
            return f(values) if values else math.nan
        lines.append(
            f"| {name} | {len(ok)}/{len(mine)} ({100 * len(ok) / len(mine):.1f} %) | {np.median(t):.4f} | "
            f"{np.percentile(t, 95):.4f} | {stat('duration_s', np.median):.3f} | {stat('max_qd_ratio', max):.4f} | "
            f"{stat('max_qdd_ratio', max):.4f} | {stat('release_spin', np.median):.3f} |")
    simulated = [r for r in rows if r.sim_success]
    if simulated:
        lines += ["", "## Simulated flips (perception in the loop, 1 mm depth noise)", "",
                  "| planner | upright | rate | 95 % interval (Wilson) |", "|---|---|---|---|"]
        for name in dict.fromkeys(r.planner for r in rows):
            mine = [r for r in rows if r.planner == name]
            ups = sum(r.sim_success == "true" for r in mine)
            lo, hi = wilson_interval(ups, len(mine))
            lines.append(f"| {name} | {ups}/{len(mine)} | {100 * ups / len(mine):.1f} % | "
                         f"{100 * lo:.1f}-{100 * hi:.1f} % |")
    failures = [r for r in rows if not r.solved]
    if failures:
        lines += ["", "## Failures", ""]
        lines += [f"- {r.planner} {r.problem_id}: {r.error}" for r in failures[:50]]
    lines += ["", f"Machine: {machine_summary()}", "",
              "Ratios are to the published limits (velocity) and the stated acceleration limits; planning "
              "aims at 0.9 of both.", ""]
    return "\n".join(lines)


def wilson_interval(successes: int, n: int, z: float = 1.96) -> tuple[float, float]:
    """The Wilson score interval of a binomial rate (95 % for z = 1.96)."""
    if n == 0:
        return (0.0, 1.0)
    p = successes / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    return (max(0.0, centre - half), min(1.0, centre + half))
