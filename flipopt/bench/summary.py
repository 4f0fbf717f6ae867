"""The benchmark's outputs: ``results.csv`` (one row per pose and planner) and ``summary.md`` (per
planner: solve rate, median and 95th-percentile planning time, the first plan in a fresh process,
trajectory duration, limit ratios, simulated success with a Wilson 95 % interval; the ratios to the
Drake comparator when it ran beside them; the machine and library versions).
"""

from __future__ import annotations

import csv
import math
import platform
from dataclasses import asdict, fields, replace
from collections.abc import Callable, Sequence
from importlib import metadata
from pathlib import Path
from typing import Any

import numpy as np

from flipopt.bench.first_plan import FirstPlan
from flipopt.bench.tasks import BenchRow, series_label
from flipopt.box import offset_mm
from flipopt.errors import ResultsFileError
from flipopt.scenario import ProblemSet

TOLERANCE_COLUMNS = ("tolerance_late_ms", "tolerance_early_ms", "tolerance_offset_mm", "tolerance_spin_pct")
"""The plan's predicted tolerances (:class:`flipopt.records.LandingTolerance`; the spin either way)."""

TARGET_COLUMNS = ("target_x", "target_y", "landing_error_m")
"""A flip to a place: the target [m] and how far from it the box came to rest in the cell [m]."""

RESULT_COLUMNS = ("problem_id", "planner", "solved", "error", "plan_time_s", "duration_s", "max_qd_ratio",
                  "max_qdd_ratio", "release_spin", "predicted_tilt_deg", "sim_success", "final_tilt_deg",
                  "mujoco_success", "mujoco_ideal_success", *TOLERANCE_COLUMNS, *TARGET_COLUMNS, "robot")

ADDED_COLUMNS = ("mujoco_success", "mujoco_ideal_success", *TOLERANCE_COLUMNS, *TARGET_COLUMNS, "robot")
"""Columns newer than some results files, in the order they came: a file that ends before some of
them reads back with those empty."""


def check_header(fieldnames: Sequence[str] | None, path: Path, before: tuple[str, ...] = ()) -> None:
    """Refuse a header that is not ``before`` + :data:`RESULT_COLUMNS`, or that without a tail of
    :data:`ADDED_COLUMNS` (as older files were written)."""
    header = tuple(fieldnames or ())
    base = before + tuple(c for c in RESULT_COLUMNS if c not in ADDED_COLUMNS)
    if header not in {base + ADDED_COLUMNS[:k] for k in range(len(ADDED_COLUMNS) + 1)}:
        raise ResultsFileError(f"{path}: the header must be {','.join(before + RESULT_COLUMNS)}")


def write_results(rows: list[BenchRow], path: Path) -> Path:
    """``results.csv``: one row per pose and planner, columns :data:`RESULT_COLUMNS`."""
    path.parent.mkdir(parents=True, exist_ok=True)
    with path.open("w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=RESULT_COLUMNS)
        writer.writeheader()
        for row in rows:
            writer.writerow({k: format_cell(v) for k, v in asdict(row).items()})
    return path


def read_results(path: Path) -> list[BenchRow]:
    """The rows of a ``results.csv`` written by :func:`write_results`."""
    rows = []
    with Path(path).open(newline="") as f:
        reader = csv.DictReader(f)
        check_header(reader.fieldnames, path)
        for line, record in enumerate(reader, start=2):
            try:
                rows.append(row_from_record(record))
            except ValueError as exc:
                raise ResultsFileError(f"{path}:{line}: {exc}") from exc
    return rows


def row_from_record(record: dict) -> BenchRow:
    """A :class:`BenchRow` from the :data:`RESULT_COLUMNS` cells of one CSV record (other keys ignored;
    missing :data:`ADDED_COLUMNS` are empty)."""
    kinds = {f.name: str(f.type) for f in fields(BenchRow)}  # annotations are strings (postponed)
    return BenchRow(**{k: _parse(record[k] if k in record or k not in ADDED_COLUMNS else "", kinds[k])
                       for k in RESULT_COLUMNS})


def _parse(text: str, kind: str) -> Any:  # the type ``kind`` names
    if kind == "bool":
        if text not in ("True", "False"):
            raise ValueError(f"expected True or False, got {text!r}")
        return text == "True"
    if kind == "float":
        return math.nan if text == "" else float(text)
    return text


def format_cell(value: object) -> object:
    """A value as results.csv writes it: floats exactly (repr), NaN as empty."""
    if isinstance(value, float):
        return "" if math.isnan(value) else repr(value)
    return value


def machine_summary() -> str:
    """The machine and the versions of the libraries that do the work."""
    import os

    versions = ", ".join(f"{p} {metadata.version(p)}"
                         for p in ("pin", "casadi", "placo", "ruckig", "toppra", "mujoco", "numpy", "scipy"))
    return (f"{platform.platform()}, {os.cpu_count()} cores, Python {platform.python_version()}; {versions}")


COMPARATOR = "drake-kto"
"""The planner the others are compared with when it ran beside them (the paper's method)."""


def summarise(rows: list[BenchRow], problems: ProblemSet, perceive: bool = True, run_info: str = "",
              first_plans: dict[str, FirstPlan] | None = None, release_delay_s: float = 0.0,
              grasp_offset_m: float = 0.0) -> str:
    """``summary.md``'s text: a table per planner (with its first plan in a fresh process, from
    ``first_plans``: "n/a" where it was not measured, as in runs made before it was), the ratios to
    :data:`COMPARATOR` when it ran, the predicted tolerances (and, for a cell with one release delay
    [s] or one grasp offset [m], how the predictions fared in it), the failures, the machine and
    ``run_info`` (how the run was made)."""
    firsts = first_plans or {}
    box = problems.base.box
    size = " x ".join(f"{v * 1000:.0f}" for v in box.size)
    described = (f"Box: {size} mm, {box.mass * 1000:.0f} g" if not box.is_cylinder
                 else f"Object: a {box.describe()} (lying on its side)")
    if box.has_com_offset and not box.is_cylinder:  # a cylinder's describe() says it already
        described += f", centre of mass at {offset_mm(box.com_offset)} mm"
    robots = [name for name in dict.fromkeys(r.robot for r in rows) if name]
    several = len(robots) > 1
    robot_column = " robot |" if several else ""
    lines = [f"# Benchmark: {problems.name} ({len(problems.poses)} poses, {problems.base.turn} flip)", "",
             f"{described}, friction {box.friction:g}.", ""]
    if robots:
        lines += [f"Robot{'s' if several else ''}: {', '.join(robots)}"
                  f"{' (every planner on each; the other sections name each as planner (robot))' if several else ''}"
                  ".", ""]
    lines += [f"| planner |{robot_column} solved | median plan time [s] | p95 plan time [s] | first plan, fresh "
              "process [s] | median duration [s] | max qd ratio | max qdd ratio | median spin [rad/s] | median cycle "
              "[s] |", "|---|" + "---|" * (10 if several else 9)]
    for name, robot in dict.fromkeys((r.planner, r.robot) for r in rows):
        mine = [r for r in rows if r.planner == name and r.robot == robot]
        ok = [r for r in mine if r.solved]
        t = np.array([r.plan_time_s for r in ok]) if ok else np.array([math.nan])
        def stat(attr: str, f: Callable[[list[float]], float], ok: list[BenchRow] = ok) -> float:
            values = [getattr(r, attr) for r in ok]
            return f(values) if values else math.nan
        lines.append(
            f"| {name} |{f' {robot} |' if several else ''} {len(ok)}/{len(mine)} "
            f"({100 * len(ok) / len(mine):.1f} %) | {np.median(t):.4f} | "
            f"{np.percentile(t, 95):.4f} | {_first_plan_cell(firsts.get(series_label(name, robot, several)))} | "
            f"{stat('duration_s', np.median):.3f} | {stat('max_qd_ratio', max):.4f} | "
            f"{stat('max_qdd_ratio', max):.4f} | {stat('release_spin', np.median):.3f} | "
            f"{np.median([r.plan_time_s + r.duration_s for r in ok]) if ok else math.nan:.3f} |")
    rows = labelled(rows)
    if firsts:
        lines += ["", "First plan, fresh process: a new Python process imports the planning path, builds the "
                  "planner and plans the set's first pose (`flipopt/bench/first_plan.py`): the whole process, start "
                  "to exit, then (in brackets) its \"planned in\", the plan time `flipopt flip` prints."]
    lines += ["", "Cycle: planning plus the motion, pose by pose (what a cell waits from the request to the arm at "
              "rest after the throw)."]
    lines += comparator_lines(rows, firsts)
    lines += tolerance_lines(rows)
    lines += prediction_lines(rows, release_delay_s, grasp_offset_m)
    simulated = [r for r in rows if r.sim_success]
    if simulated:
        how = ("perception in the loop, 1 mm depth noise" if perceive else "planned for the true pose")
        lines += ["", f"## Simulated flips ({how})", "",
                  "| planner | upright | rate | 95 % interval (Wilson) |", "|---|---|---|---|"]
        for name in dict.fromkeys(r.planner for r in rows):
            mine = [r for r in rows if r.planner == name]
            ups = sum(r.sim_success == "true" for r in mine)
            lo, hi = wilson_interval(ups, len(mine))
            lines.append(f"| {name} | {ups}/{len(mine)} | {100 * ups / len(mine):.1f} % | "
                         f"{100 * lo:.1f}-{100 * hi:.1f} % |")
    lines += engines_section(rows)
    lines += placement_lines(rows)
    failures = [r for r in rows if not r.solved]
    if failures:
        lines += ["", "## Failures", ""]
        lines += [f"- {r.planner} {r.problem_id}: {r.error}" for r in failures[:50]]
    fell = [r for r in rows if r.sim_success == "false"]
    if fell:
        lines += ["", "## Simulated flips that did not end upright (final tilt from upright)", ""]
        for name in dict.fromkeys(r.planner for r in fell):
            lines.append(f"- {name}: " + ", ".join(f"{r.problem_id} ({r.final_tilt_deg} deg)"
                                                  for r in fell if r.planner == name))
    lines += ["", f"Machine: {machine_summary()}", ""] + ([run_info, ""] if run_info else []) + [
              "Ratios are to the published limits (velocity) and the stated acceleration limits; planning "
              "aims at 0.9 of both.", ""]
    return "\n".join(lines)


def labelled(rows: list[BenchRow]) -> list[BenchRow]:
    """``rows`` as the per-planner sections show them: where they hold several robots, each planner named
    with its robot (:func:`flipopt.bench.tasks.series_label`, ``"ik (panda)"``); else as they are."""
    if len({r.robot for r in rows}) < 2:
        return rows
    return [replace(r, planner=series_label(r.planner, r.robot, True)) for r in rows]


def _first_plan_cell(first: FirstPlan | None) -> str:
    if first is None:
        return "n/a"
    if not first.solved:
        return f"{first.process_s:.2f} (failed)"
    return f"{first.process_s:.2f} ({first.plan_s:.3f})"


def comparator_ratios(rows: list[BenchRow], comparator: str = COMPARATOR) -> dict[str, dict[str, float]]:
    """Per planner but ``comparator``, on the poses both solved: how many, and the ratios of its median
    plan time and median trajectory duration to ``comparator``'s (medians over those poses) [-]. Empty
    when ``comparator`` did not run."""
    theirs = {r.problem_id: r for r in rows if r.planner == comparator and r.solved}
    if not any(r.planner == comparator for r in rows):
        return {}
    out = {}
    for name in dict.fromkeys(r.planner for r in rows):
        if name == comparator:
            continue
        both = [(r, theirs[r.problem_id]) for r in rows if r.planner == name and r.solved and r.problem_id in theirs]
        if not both:
            out[name] = {"poses": 0, "plan_time_ratio": math.nan, "duration_ratio": math.nan}
            continue
        ratio = {attr: float(np.median([getattr(a, attr) for a, _ in both])
                             / np.median([getattr(b, attr) for _, b in both]))
                 for attr in ("plan_time_s", "duration_s")}
        out[name] = {"poses": len(both), "plan_time_ratio": ratio["plan_time_s"], "duration_ratio": ratio["duration_s"]}
    return out


def comparator_lines(rows: list[BenchRow], firsts: dict[str, FirstPlan], comparator: str = COMPARATOR) -> list[str]:
    """``summary.md``'s section of ratios to ``comparator`` (none when it did not run)."""
    ratios = comparator_ratios(rows, comparator)
    if not ratios:
        return []
    lines = ["", f"## Against {comparator}", "",
             f"Ratios to `{comparator}` on the poses both solved (medians over those poses; below 1: less than "
             f"`{comparator}`), and of the first plans in a fresh process (whole process).", "",
             "| planner | poses both solved | median plan time ratio | median duration ratio | first plan ratio |",
             "|---|---|---|---|---|"]
    theirs = firsts.get(comparator)
    for name, r in ratios.items():
        mine = firsts.get(name)
        first = (f"{mine.process_s / theirs.process_s:.3f}" if mine is not None and theirs is not None
                 and mine.solved and theirs.solved else "n/a")
        lines.append(f"| {name} | {r['poses']} | {r['plan_time_ratio']:.3f} | {r['duration_ratio']:.3f} | {first} |")
    return lines


def tolerance_lines(rows: list[BenchRow]) -> list[str]:
    """``summary.md``'s table of the plans' predicted tolerances, medians per planner (none for runs made
    before they were predicted)."""
    if not any(math.isfinite(r.tolerance_late_ms) for r in rows):
        return []
    lines = ["", "## Predicted tolerances (medians over the plans)", "",
             "Each error alone, by the flight model and the cell's measured standing band (`flipopt/tolerance.py`).",
             "", "| planner | release early [ms] | release late [ms] | grasp offset [mm] | spin either way [%] |",
             "|---|---|---|---|---|"]
    for name in dict.fromkeys(r.planner for r in rows):
        mine = [r for r in rows if r.planner == name and math.isfinite(r.tolerance_late_ms)]
        if not mine:
            continue
        med = {c: float(np.median([getattr(r, c) for r in mine])) for c in TOLERANCE_COLUMNS}
        lines.append(f"| {name} | {med['tolerance_early_ms']:.1f} | {med['tolerance_late_ms']:.1f} | "
                     f"{med['tolerance_offset_mm']:.1f} | {med['tolerance_spin_pct']:.1f} |")
    return lines


def prediction_lines(rows: list[BenchRow], release_delay_s: float = 0.0, grasp_offset_m: float = 0.0) -> list[str]:
    """``summary.md``'s check of the predicted tolerances against the cell, for a simulated run with one
    error: a release ``release_delay_s`` [s] late (negative: early) or a grasp ``grasp_offset_m`` [m]
    off centre, not both. Per planner, the flips predicted to survive that error and how many stood,
    and the same for those predicted not to (none for other runs)."""
    if (release_delay_s == 0.0) == (grasp_offset_m == 0.0):
        return []
    if release_delay_s:
        column = "tolerance_early_ms" if release_delay_s < 0 else "tolerance_late_ms"
        need = 1e3 * abs(release_delay_s)
        what = f"the release {need:g} ms {'early' if release_delay_s < 0 else 'late'}"
    else:
        column, need = "tolerance_offset_mm", 1e3 * abs(grasp_offset_m)
        what = f"the grasp {need:g} mm off centre"
    judged = [r for r in rows if r.sim_success in ("true", "false") and math.isfinite(getattr(r, column))]
    if not judged:
        return []
    lines = ["", "## Predicted tolerances against the cell", "",
             f"The cell's error: {what}. A plan is predicted to survive it when its predicted tolerance "
             f"(`{column}`) is at least that large.", "",
             "| planner | predicted to survive | upright of those | predicted not to | upright of those |",
             "|---|---|---|---|---|"]
    for name in dict.fromkeys(r.planner for r in judged):
        mine = [r for r in judged if r.planner == name]
        yes = [r for r in mine if getattr(r, column) >= need]
        no = [r for r in mine if getattr(r, column) < need]

        def share(group: list[BenchRow]) -> str:
            up = sum(r.sim_success == "true" for r in group)
            return f"{up}/{len(group)} ({100 * up / len(group):.1f} %)" if group else "n/a"
        lines.append(f"| {name} | {len(yes)} | {share(yes)} | {len(no)} | {share(no)} |")
    return lines


def engines_section(rows: list[BenchRow]) -> list[str]:
    """summary.md's lines on the two engines (none if MuJoCo did not run): per planner, each engine's
    upright rate, MuJoCo's from the ideal release, the agreement of the two on the same releases, and
    the flips on which they disagree (with PyBullet's final tilt)."""
    judged = [r for r in rows if r.mujoco_success]
    if not judged:
        return []
    lines = ["", "## Two engines: the landing in PyBullet and in MuJoCo", "",
             "MuJoCo flies and lands the box from the state PyBullet's cell measured when the fingers let go "
             "(and, separately, from the plan's ideal release) and the same judge scores it "
             "(docs/simulation.md).", "",
             "| planner | PyBullet upright | MuJoCo upright | MuJoCo from the ideal release | agreement |",
             "|---|---|---|---|---|"]
    disagreements = []
    for name in dict.fromkeys(r.planner for r in judged):
        mine = [r for r in judged if r.planner == name]
        both = [r for r in mine if r.sim_success]
        def rate(values: list[str]) -> str:
            ups = sum(v == "true" for v in values)
            return f"{ups}/{len(values)} ({100 * ups / len(values):.1f} %)" if values else "-"
        agree = sum(r.sim_success == r.mujoco_success for r in both)
        lines.append(f"| {name} | {rate([r.sim_success for r in both])} | {rate([r.mujoco_success for r in mine])} | "
                     f"{rate([r.mujoco_ideal_success for r in mine if r.mujoco_ideal_success])} | "
                     + (f"{agree}/{len(both)} ({100 * agree / len(both):.1f} %) |" if both else "- |"))
        disagreements += [r for r in both if r.sim_success != r.mujoco_success]
    if disagreements:
        lines += ["", "Where they disagree (PyBullet's final tilt from upright):", ""]
        lines += [f"- {r.planner} {r.problem_id}: PyBullet {'upright' if r.sim_success == 'true' else 'fell'} "
                  f"({r.final_tilt_deg} deg), MuJoCo {'upright' if r.mujoco_success == 'true' else 'fell'}"
                  for r in disagreements]
    return lines


def placement_lines(rows: list[BenchRow]) -> list[str]:
    """For flips to a place (rows with a target): per planner, the targets refused as out of reach, and of
    the simulated flips, how many stood and how far from the target they came to rest (median, p95)."""
    placed = [r for r in rows if math.isfinite(r.target_x)]
    if not placed:
        return []
    lines = ["", "## Flips to a place", "",
             "| planner | targets | refused (out of reach) | upright | upright within 2 cm | median error [m] | "
             "p95 error [m] |", "|---|---|---|---|---|---|---|"]
    for name in dict.fromkeys(r.planner for r in placed):
        mine = [r for r in placed if r.planner == name]
        refused = sum("TargetOutOfReachError" in r.error for r in mine)
        flown = [r for r in mine if r.sim_success]
        ups = [r for r in flown if r.sim_success == "true"]
        errors = np.array([r.landing_error_m for r in ups if math.isfinite(r.landing_error_m)])
        near = int(np.sum(errors <= 0.02))
        median, p95 = (np.median(errors), np.percentile(errors, 95)) if errors.size else (math.nan, math.nan)
        lines.append(f"| {name} | {len(mine)} | {refused} | {len(ups)}/{len(flown)} | {near}/{len(flown)} | "
                     f"{median:.4f} | {p95:.4f} |")
    lines += ["", "The error is the distance from the target to the box centre at rest in PyBullet's cell, over "
              "the flips that stood; a refused target is one the planner named out of reach before planning "
              "(`TargetOutOfReachError`)."]
    return lines


def wilson_interval(successes: int, n: int, z: float = 1.96) -> tuple[float, float]:
    """The Wilson score interval of a binomial rate (95 % for z = 1.96)."""
    if n == 0:
        return (0.0, 1.0)
    p = successes / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    return (max(0.0, centre - half), min(1.0, centre + half))
