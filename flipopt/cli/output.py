"""What the commands print.

Text is one fact per line, ``label: value unit``, at most :data:`MAX_LINE` characters; details (the
solver's status, residuals, the time to load the planner) only with ``--verbose``. With ``--json`` the
same facts are one JSON document on stdout, keys with their unit in the name. Progress goes to stderr.
"""

from __future__ import annotations

import json
import math
import sys
import textwrap
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Any

from flipopt.runtime.disk_cache import CACHE_ENV, cache_root
from flipopt.tolerance import SEARCH_LIMITS

if TYPE_CHECKING:
    from flipopt.io.flipfile import LandingTolerance
    from flipopt.planners.base import FlipPlan
    from flipopt.run import FlipRun

MAX_LINE = 100
"""The longest line a command prints [characters]."""

SOLVED_S = 0.5
"""One-off work longer than this [s] was solved, not read from the store: the CLI says so, and where it is kept."""


class Report:
    """The lines a command prints and the facts behind them (``facts``: a JSON-ready dict)."""

    def __init__(self) -> None:
        self.lines: list[tuple[str, bool]] = []
        self.facts: dict[str, Any] = {}

    def line(self, label: str, value: str, *, detail: bool = False) -> None:
        """Add ``label: value`` (a ``detail``: shown with ``--verbose`` only), wrapped to :data:`MAX_LINE`."""
        for text in textwrap.wrap(f"{label}: {value}", MAX_LINE, subsequent_indent="  ", break_on_hyphens=False):
            self.lines.append((text, detail))

    def emit(self, *, as_json: bool = False, verbose: bool = False) -> None:
        """Print the lines (details with ``verbose``), or with ``as_json`` the facts as one JSON document."""
        if as_json:
            print(json.dumps(jsonable(self.facts), indent=2))
            return
        for text, detail in self.lines:
            if verbose or not detail:
                print(text)


def jsonable(value: Any) -> Any:
    """``value`` with arrays and tuples as lists, paths as strings and non-finite floats as None."""
    if isinstance(value, dict):
        return {str(k): jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)) or hasattr(value, "tolist"):
        items = value.tolist() if hasattr(value, "tolist") else value
        return [jsonable(v) for v in items] if isinstance(items, list) else jsonable(items)
    if isinstance(value, Path):
        return str(value)
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def add_plan(report: Report, plan: FlipPlan, load_s: float) -> None:
    """The plan's lines: planner, duration, release, landing, planning time (details: how it was made),
    what was solved once and kept, the predicted tolerances and, for a flip to a place, the target."""
    d, land = plan.diagnostics, plan.predicted_landing
    flight_s = land.time - plan.release_time
    report.line("plan", f"{d.planner}, duration {plan.trajectory.duration:.3f} s, release at "
                f"{plan.release_time:.3f} s")
    report.line("spin at release", f"{plan.spin:.3f} rad/s")
    report.line("landing", f"tilt {land.tilt_deg:.1f} deg in ({land.window_deg[0]:.1f}, {land.window_deg[1]:.1f}) "
                f"deg, {flight_s:.3f} s after the release")
    report.line("planned in", f"{d.plan_time_s * 1000:.0f} ms")
    report.line("robot", plan.robot.name, detail=True)
    report.line("of it one-off work", f"{d.setup_s * 1000:.0f} ms (kept for later plans in this process)",
                detail=True)
    report.line("planner loaded in", f"{load_s:.2f} s (imports and models, before the plan)", detail=True)
    report.line("solver status", f"{d.status}, {d.iterations} iterations", detail=True)
    for name, value in d.residuals.items():
        report.line(f"residual {name}", f"{value:.3g}", detail=True)
    for note in d.notes:
        report.line("note", note, detail=True)
    report.facts["plan"] = {
        "planner": d.planner, "robot": plan.robot.name, "duration_s": plan.trajectory.duration,
        "release_time_s": plan.release_time,
        "spin_rad_s": plan.spin, "landing_tilt_deg": land.tilt_deg, "landing_window_deg": list(land.window_deg),
        "flight_s": flight_s, "plan_time_s": d.plan_time_s, "setup_s": d.setup_s, "load_s": load_s,
        "status": d.status, "iterations": d.iterations, "residuals": dict(d.residuals), "notes": list(d.notes)}
    add_one_off(report, plan)
    add_tolerance(report, land.tolerance)
    add_target(report, plan)


def add_one_off(report: Report, plan: FlipPlan) -> None:
    """When the plan solved its one-off work (the release target, and opt's programme) rather than read
    it from the store: what, how long, and where it is kept (:func:`flipopt.runtime.disk_cache.cache_root`)."""
    setup_s = plan.diagnostics.setup_s
    if setup_s <= SOLVED_S:
        return
    what = "release target" + (" and opt's programme" if plan.diagnostics.planner == "opt" else "")
    root = cache_root()
    report.line("solved once and kept", f"{what}, {setup_s:.1f} s")
    if root is None:
        report.line("kept in", f"this process only ({CACHE_ENV} is 'off')")
    else:
        report.line("kept in", f"{home_relative(root)} ({CACHE_ENV} moves it, 'off' disables it)")
    report.facts["solved_once"] = {"what": what, "setup_s": setup_s, "cache_dir": None if root is None else str(root)}


def home_relative(path: Path) -> str:
    """``path`` with the home directory written ``~``."""
    try:
        return str(Path("~") / path.relative_to(Path.home()))
    except ValueError:
        return str(path)


def capped(value: float, cap: float, unit: str, digits: int) -> str:
    """``value unit``, written ``>= value unit`` where the search stopped at its ``cap`` (a bound, not a measure)."""
    return f"{'>= ' if value >= cap * (1 - 1e-9) else ''}{value:.{digits}f} {unit}"


def add_tolerance(report: Report, tolerance: LandingTolerance | None) -> None:
    """The release errors the plan survives, each alone, as predicted (:mod:`flipopt.tolerance`); a
    figure at the search's limit (:data:`flipopt.tolerance.SEARCH_LIMITS`) is shown as ``>=``."""
    if tolerance is None:
        return

    spin, time_ms = 100 * SEARCH_LIMITS["spin"], 1e3 * SEARCH_LIMITS["time_s"]
    offset_mm, speed = 1e3 * SEARCH_LIMITS["offset_m"], SEARCH_LIMITS["velocity_m_s"]
    report.line("survives spin", f"{capped(tolerance.spin_low_pct, spin, '%', 1)} lower, "
                f"{capped(tolerance.spin_high_pct, spin, '%', 1)} higher (predicted)")
    report.line("survives release", f"{capped(tolerance.early_ms, time_ms, 'ms', 1)} early, "
                f"{capped(tolerance.late_ms, time_ms, 'ms', 1)} late (predicted)")
    report.line("survives grasp offset", f"{capped(tolerance.offset_mm, offset_mm, 'mm', 1)} (predicted)")
    report.line("survives vertical speed error", f"{capped(tolerance.velocity_m_s, speed, 'm/s', 3)} (predicted)")
    caps = {"spin_low_pct": spin, "spin_high_pct": spin, "early_ms": time_ms, "late_ms": time_ms,
            "offset_mm": offset_mm, "velocity_m_s": speed}
    report.facts["tolerance"] = {**tolerance.to_dict(), "at_search_limit": sorted(
        name for name, cap in caps.items() if getattr(tolerance, name) >= cap * (1 - 1e-9))}


def add_target(report: Report, plan: FlipPlan) -> None:
    """For a flip to a place: the target and where the plan predicts the box comes to rest."""
    target, rest = plan.request.land_at, plan.predicted_landing.rest_xy
    if target is None or rest is None:
        return
    miss = math.hypot(rest[0] - target[0], rest[1] - target[1])
    report.line("target", f"({target[0]:.3f}, {target[1]:.3f}) m")
    report.line("predicted rest", f"({rest[0]:.4f}, {rest[1]:.4f}) m, {miss * 1000:.1f} mm from the target")
    report.facts["target"] = {"land_at_m": list(target), "predicted_rest_m": [float(v) for v in rest],
                              "predicted_miss_m": miss}


def add_verdict(report: Report, run: FlipRun) -> None:
    """The simulated flip's verdict, first contact and times; for a flip to a place, where it came to rest."""
    v, t = run.verdict, run.timings
    report.line("verdict", f"{'UPRIGHT' if v.upright else 'FAILED'}, {v.reason}")
    report.line("first contact", f"{v.first_contact_tilt_deg:.1f} deg (planned "
                f"{run.plan.predicted_landing.tilt_deg:.1f} deg)")
    report.line("run time", f"{t['total_s']:.2f} s (perception {t['perception_s']:.2f} s, planning "
                f"{t['planning_s']:.2f} s, simulation {t['simulation_s']:.2f} s)")
    report.facts["verdict"] = {"upright": bool(v.upright), "reason": v.reason,
                               "first_contact_tilt_deg": v.first_contact_tilt_deg, "timings_s": dict(t)}
    if run.plan.request.land_at is not None:
        x, y = run.verdict.final_xy
        report.line("came to rest", f"({x:.4f}, {y:.4f}) m, {run.landing_error_m * 1000:.1f} mm from the target")
        report.facts["verdict"].update(final_xy_m=[x, y], landing_error_m=run.landing_error_m)


def add_files(report: Report, files: tuple[Path, ...] | list[Path]) -> None:
    """One ``wrote: FILE`` line per file written."""
    for path in files:
        report.line("wrote", str(path))
    report.facts["files"] = [str(p) for p in files]


def progress_printer(label: str) -> Callable[[int, int], None]:
    """``progress(done, total)`` for stderr: a bar with the time left on a terminal, else a line
    every tenth of the work."""
    import time

    started = time.perf_counter()

    def progress(done: int, total: int) -> None:
        elapsed = time.perf_counter() - started
        left = elapsed / done * (total - done)
        if sys.stderr.isatty():
            bar = "#" * (30 * done // total)
            print(f"\r[{bar:<30}] {done}/{total} {label}, {elapsed:.0f} s, ~{left:.0f} s left",
                  end="" if done < total else "\n", file=sys.stderr, flush=True)
        elif done == total or done % max(1, total // 10) == 0:
            print(f"{done}/{total} {label} ({elapsed:.0f} s, ~{left:.0f} s left)", file=sys.stderr, flush=True)

    return progress
