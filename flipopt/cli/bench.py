"""``flipopt bench`` and ``flipopt robustness``: a problem set's poses with every planner, one command
builder for both (:func:`prepare`: the set, the planners, the executor and the command line; :func:`run_info`:
what run.json records of any run)."""

from __future__ import annotations

import argparse
import math
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

from flipopt.bench import (
    Perturbation,
    bench_tasks,
    first_poses,
    make_executor,
    run_benchmark,
    summarise,
    write_results,
)
from flipopt.bench.first_plan import first_plans
from flipopt.bench.plots import write_plots
from flipopt.bench.report import write_run_info
from flipopt.bench.robustness import plot_sensitivity, run_study, summarise_study, write_study
from flipopt.bench.summary import comparator_ratios, labelled, machine_summary
from flipopt.bench.tasks import ENGINES
from flipopt.cli.common import (
    CELL_ERROR_OPTIONS,
    cell_errors,
    cell_errors_text,
    check_out_dir,
    command_line,
    object_of,
    planner_names,
    refuse_unused,
    robot_of,
    turn_of,
)
from flipopt.cli.output import Report, add_files, progress_printer
from flipopt.errors import InvalidValueError, RobotDescriptionError
from flipopt.robot.model import RobotDescription
from flipopt.scenario import load_problem_set
from flipopt.sim.executor import RELEASE_DELAY_RANGE_S, ExecutionConfig

if TYPE_CHECKING:
    from flipopt.bench import BenchRow, Executor
    from flipopt.scenario import ProblemSet

SIM_ONLY = {"no_perception": "--no-perception", "engine": "--engine", "release_jitter": "--release-jitter",
            "cell_com_offset": "--cell-com-offset", **CELL_ERROR_OPTIONS}
"""The options of ``bench`` that act with ``--sim`` only (dest -> flag)."""


@dataclass
class Study:
    """What a ``bench`` or ``robustness`` run is of: the problem set (its object and flip as the options
    set them; for ``bench --limit N`` its first N poses), the planners, the robots (as the tasks load
    them: names or absolute paths; and their names), the executor, the output folder and the command
    line that makes the run again."""

    problems: ProblemSet
    problems_name: str
    names: list[str]
    robots: list[str]
    robot_names: list[str]
    executor: Executor
    out: Path
    command: str
    started: float


def prepare(args: argparse.Namespace, limit: int | None = None) -> Study:
    """The shared part of ``bench`` and ``robustness``, after each command's own checks."""
    check_out_dir(args.out)
    problems = load_problem_set(args.problems)
    robots, robot_names = robots_of(args, problems.base.robot)
    if args.flip is not None:
        problems = problems.with_turn(turn_of(args.flip))
    box = object_of(args, problems.base.box)
    if box is not None:
        problems = problems.with_box(box)
    problems = first_poses(problems, limit)
    executor = make_executor(args.executor, args.workers, args.scheduler)
    command = command_line(args, always=("--problems", "--planners", "--workers", "--out"))
    return Study(problems, str(args.problems), planner_names(args.planners), robots, robot_names, executor,
                 Path(args.out), command, time.perf_counter())


def robots_of(args: argparse.Namespace, set_robot: str) -> tuple[list[str], list[str]]:
    """The robots of ``--robots A,B`` (bench; default the problem set's ``set_robot``) or ``--robot``
    (robustness), each checked (:func:`flipopt.cli.common.robot_of`), and their names; refused if two
    descriptions share a name (their results would share a label)."""
    several = hasattr(args, "robots")
    given = (list(args.robots) if args.robots is not None else [set_robot]) if several else [args.robot]
    robots = [robot_of(r, "--robots" if several else "--robot") for r in given]
    names = [RobotDescription.load(r).name for r in robots]
    twice = sorted({n for n in names if names.count(n) > 1})
    if twice:
        raise RobotDescriptionError(f"--robots {','.join(given)!r}: more than one description is named "
                                    f"{', '.join(map(repr, twice))}; give each robot once (a copy needs a name of its "
                                    "own in its robot.toml)")
    return robots, names


def run_info(study: Study, workers: int, **info: Any) -> tuple[str, dict[str, Any]]:
    """The run's one-line description (for its summary) and what run.json records of it; call it when
    the flips are done (its wall time ends there)."""
    wall = time.perf_counter() - study.started
    text = (f"Run: `{study.command}` ({study.executor.name} executor): {wall:.0f} s wall time; "
            f"robot{'s' if len(study.robot_names) > 1 else ''} {', '.join(study.robot_names)}.")
    return text, {"command": study.command, "problems": study.problems_name, "planners": study.names,
                  "robots": study.robot_names, **info,
                  "executor": study.executor.name, "workers": workers, "wall_s": wall, "machine": machine_summary()}


def run_bench(args: argparse.Namespace) -> int:
    """``flipopt bench``."""
    perturbation, cell = bench_cell(args)
    if args.limit is not None and args.limit < 1:
        raise InvalidValueError(f"--limit {args.limit}: plan at least 1 pose, e.g. --limit 5")
    study = prepare(args, args.limit)
    perceive = not args.no_perception  # None (not given) or True
    rows = run_benchmark(study.problems, study.names, simulate=args.sim, perceive=perceive,
                         executor=study.executor, progress=progress_printer("flips" if args.sim else "plans"),
                         perturbation=perturbation, engine=args.engine or "pybullet", robots=study.robots)
    write_results(rows, study.out / "results.csv")
    text, info = run_info(study, args.workers, simulate=args.sim, flip=args.flip, perceive=perceive, **cell)
    write_bench_outputs(args, study, rows, perturbation, text, info)
    return 0


def bench_cell(args: argparse.Namespace) -> tuple[Perturbation, dict[str, Any]]:
    """The cell's errors of ``bench --sim`` (refused without --sim or out of range), and what run.json
    records of them (nothing without --sim)."""
    if not args.sim:
        refuse_unused(args, "--sim", SIM_ONLY)
    delay, offset, tracking = cell_errors(args)
    jitter = 0.0 if args.release_jitter is None else args.release_jitter
    if not 0.0 <= jitter < 0.05:
        raise InvalidValueError(f"--release-jitter {jitter:g}: the half-width of the random release delay must lie in "
                                "[0, 0.05) s, e.g. --release-jitter 0.005")

    if abs(delay) + jitter >= RELEASE_DELAY_RANGE_S[1]:
        raise InvalidValueError(f"--release-delay {delay:g} with --release-jitter {jitter:g}: together they must stay "
                                f"under {RELEASE_DELAY_RANGE_S[1]:g} s")
    if (args.engine or "pybullet") not in ENGINES:
        raise InvalidValueError(f"--engine {args.engine}: not an engine; give one of {', '.join(ENGINES)}")
    com = None if args.cell_com_offset is None else tuple(args.cell_com_offset)
    perturbation = Perturbation(release_delay_s=delay, grasp_offset_m=offset, tracking=tracking,
                                release_jitter_s=jitter, com_offset_m=com)
    if not args.sim:
        return perturbation, {}

    return perturbation, {"release_delay_s": delay, "grasp_offset_m": offset, "tracking": tracking,
                          "release_jitter_s": jitter, "release_ramp_s": ExecutionConfig().release_ramp_s,
                          **({"cell_com_offset_m": list(com)} if com is not None else {})}


def write_bench_outputs(args: argparse.Namespace, study: Study, rows: list[BenchRow], perturbation: Perturbation,
                        text: str, info: dict[str, Any]) -> None:
    """summary.md (with the cell's errors when they are not nominal), run.json with the first plans and
    the comparator ratios, the plots; prints what it found (:func:`printed_results`)."""
    p = perturbation
    cell = (p.release_delay_s, p.grasp_offset_m, p.tracking, p.release_jitter_s, p.com_offset_m)
    if args.sim:
        text += " " + cell_errors_text(*cell)
    print(f"first plan of each planner in a fresh process ({', '.join(study.names)})", file=sys.stderr, flush=True)
    firsts = first_plans(bench_tasks(study.problems, study.names, robots=study.robots))
    single = args.sim and not p.release_jitter_s  # the predictions are checked against one error at a time
    summary = summarise(rows, study.problems, perceive=not args.no_perception, run_info=text, first_plans=firsts,
                        release_delay_s=p.release_delay_s if single else 0.0,
                        grasp_offset_m=p.grasp_offset_m if single else 0.0)
    if args.sim and cell != (0.0, 0.0, "ideal", 0.0, None):  # a perturbed cell
        title, rest = summary.split("\n", 1)
        summary = f"{title}\n\n{cell_errors_text(*cell)}\n{rest}"
    (study.out / "summary.md").write_text(summary)
    compared = comparator_ratios(rows) if len(study.robot_names) == 1 else {}  # within one robot only
    ratios = {n: {k: None if isinstance(v, float) and math.isnan(v) else v for k, v in r.items()}
              for n, r in compared.items()}
    write_run_info(study.out, **info, first_plan={n: f.as_dict() for n, f in firsts.items()},
                   comparator_ratios=ratios)
    written = [study.out / "results.csv", study.out / "summary.md", study.out / "run.json"]
    if not args.no_plots:
        written += write_plots(labelled(rows), study.problems, study.out)
    printed_results(labelled(rows), written, summary, args.verbose)


def run_robustness(args: argparse.Namespace) -> int:
    """``flipopt robustness``."""
    if args.poses < 1:
        raise InvalidValueError(f"--poses must be at least 1, got {args.poses}")
    study = prepare(args)
    rows = run_study(study.problems, study.names, args.poses, executor=study.executor,
                     progress=progress_printer("flips"), robot=study.robots[0])
    text, info = run_info(study, args.workers, simulate=True, perceive=True, poses=args.poses)
    write_run_info(study.out, **info, release_ramp_s=ExecutionConfig().release_ramp_s)
    write_study(rows, study.out / "robustness.csv")
    summary = summarise_study(rows, study.problems, args.poses, text)
    (study.out / "robustness.md").write_text(summary)
    plot_sensitivity(rows, study.out / "sensitivity.png")
    files = [study.out / name for name in ("robustness.csv", "robustness.md", "sensitivity.png", "run.json")]
    printed_results([r.row for r in rows], files, summary, args.verbose, " (every factor and level)")
    return 0


def printed_results(rows: list[BenchRow], files: list[Path], page: str, verbose: bool, scope: str = "") -> None:
    """Per planner: how many flips it planned (and, simulated, how many landed upright; ``scope`` says
    over what) and its median plan time; then the files written; with ``verbose``, the page first."""
    import statistics

    if verbose:
        print(page)
    report = Report()
    for name in dict.fromkeys(r.planner for r in rows):
        mine = [r for r in rows if r.planner == name]
        solved = [r.plan_time_s for r in mine if r.solved]
        median = f", median plan time {statistics.median(solved):.3f} s" if solved else ""
        report.line(name, f"{len(solved)}/{len(mine)} planned{median}")
        judged = [r for r in mine if r.sim_success]
        if judged:
            upright = sum(r.sim_success == "true" for r in judged)
            report.line(f"{name} in the cell", f"{upright}/{len(judged)} upright{scope}")
    add_files(report, files)
    report.emit()
