"""Plan, check and simulate box flips with a KUKA iiwa 14 and a WSG-50 gripper.

The ``flipopt`` command: it parses and checks the arguments (everything that can be refused is refused
before any long work), calls the library and prints; a :class:`FlipoptError` becomes one line on stderr
and exit status 2, Ctrl-C one line and status 130.
"""

from __future__ import annotations

import argparse
import math
import re
import sys
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Any

from flipopt.errors import FlipoptError, InvalidValueError

INTERRUPTED_STATUS = 130
"""Exit status after Ctrl-C (128 + SIGINT, as shells report it)."""


def _check_out_dir(out: str, option: str = "--out", flip_file: bool = False) -> None:
    """Refuse, before any work, an output directory that cannot be made: an existing file, or a path
    below a file. With ``flip_file``, ``out`` may also be a ``.csv``/``.json`` path (see
    :func:`flipopt.io.flipfile.flip_paths`), whose directory is checked."""
    path = Path(out)
    if flip_file and path.suffix.lower() in (".csv", ".json"):
        path = path.parent
    if path.exists() and not path.is_dir():
        raise InvalidValueError(f"{option} {out}: exists and is not a directory; give a directory (it is made if "
                                "missing) or remove the file")
    for parent in path.parents:
        if parent.exists():
            if not parent.is_dir():
                raise InvalidValueError(f"{option} {out}: {parent} is a file, not a directory, so {out} cannot be "
                                        "made; give a path below a directory")
            break


def _check_noise_and_seed(noise: float, seed: int) -> None:
    """Refuse an unusable ``--noise`` or ``--seed`` before building the simulated cell."""
    from flipopt.perception.segmentation import SegmentationConfig
    from flipopt.validation import random_seed

    SegmentationConfig.for_noise(noise, "--noise")
    random_seed(seed, "--seed")


def _refuse_unused(args: argparse.Namespace, needs: str, options: dict[str, str]) -> None:
    """Refuse options (dest -> flag) given a value while ``needs`` (a flag) is off: they would do nothing."""
    given = [flag for dest, flag in options.items() if getattr(args, dest) is not None]
    if given:
        raise InvalidValueError(f"{', '.join(given)} only act{'s' if len(given) == 1 else ''} with {needs}; add "
                                f"{needs} or drop {'it' if len(given) == 1 else 'them'}")

CELL_ERROR_OPTIONS = {"release_delay": "--release-delay", "grasp_offset": "--grasp-offset", "tracking": "--tracking"}
"""The simulated cell's errors that ``flip --sim`` and ``bench --sim`` take (dest -> flag)."""


def _cell_errors(args: argparse.Namespace) -> tuple[float, float, str]:
    """(release delay [s], grasp offset [m], tracking model) from ``--release-delay``, ``--grasp-offset``
    and ``--tracking`` (their defaults when not given), refused if out of range."""
    delay = 0.0 if args.release_delay is None else args.release_delay
    offset = 0.0 if args.grasp_offset is None else args.grasp_offset
    if not -0.1 < delay < 0.1:
        raise InvalidValueError(f"--release-delay {delay:g}: the fingers' delay after the planned release must lie "
                                "in (-0.1, 0.1) s (negative: early), e.g. --release-delay -0.005")
    if not abs(offset) < 0.1:
        raise InvalidValueError(f"--grasp-offset {offset:g}: the grip's offset along the box's long edge must be "
                                "under 0.1 m either way (the default box is 0.2 m long), e.g. --grasp-offset 0.005")
    return delay, offset, args.tracking or "ideal"


def _cell_errors_text(delay: float, offset: float, tracking: str, jitter: float = 0.0,
                      com_offset: tuple[float, ...] | None = None) -> str:
    """The cell's errors in words, for summaries."""
    from flipopt.box import offset_mm

    when = ("on time" if delay == 0 else f"{abs(delay) * 1e3:g} ms {'late' if delay > 0 else 'early'}")
    if jitter:
        when += f" +- up to {jitter * 1e3:g} ms (uniform per pose)"
    mass = ("" if com_offset is None else f", the box's centre of mass at {offset_mm(com_offset)} mm from its centre "
            "(the plan assumes its own)")
    return (f"Cell: release {when}, grasp {'centred' if offset == 0 else f'{offset * 1e3:g} mm off centre'}, "
            f"{tracking} tracking{mass} (docs/simulation.md).")


def _cell_error_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--release-delay", type=_finite_float, default=None, metavar="SECONDS",
                        help="with --sim: the fingers open this long after the planned release, negative: before "
                        "it; the plan is not told (default 0)")
    parser.add_argument("--grasp-offset", type=_finite_float, default=None, metavar="METRES",
                        help="with --sim: grip the box this far off centre along its long edge; the planner is not "
                        "told (default 0)")
    parser.add_argument("--tracking", choices=("ideal", "lag"), default=None,
                        help="with --sim: how the arm follows the plan: ideal, or lag (a model of the iiwa's joint "
                        "position control: docs/simulation.md) (default ideal)")


if TYPE_CHECKING:
    from flipopt.box import Box
    from flipopt.planners.base import FlipPlan
    from flipopt.problem import PlanRequest
    from flipopt.problem import FlipProblem
    from flipopt.release.targets import ReleaseTargets


def _load_planner(name: str, request: PlanRequest | None = None) -> float:
    """Build this process's planner ``name`` (:func:`flipopt.planning.shared_planner`: its imports and
    models) before anything is timed, reading what it will read from disk for ``request`` beside it
    (:func:`flipopt.planning.read_ahead`); returns the time it took [s]."""
    import time

    started = time.perf_counter()
    from flipopt.planning import read_ahead, shared_planner

    if request is not None:
        read_ahead(name, request)
    shared_planner(name)
    return time.perf_counter() - started


def _plan_line(plan: FlipPlan, load_s: float) -> str:
    """The plan's summary (ending "planned in N ms"), with what that time includes: every command plans
    once in a fresh process (docs/planners.md, "The first plan in a process"); then its predicted
    tolerances, where predicted."""
    d = plan.diagnostics
    built = ", and opt's programme read from its store (or built)" if d.planner == "opt" else ""
    return (f"{plan.summary()} (the first plan in this process: the grasp, IK and the {d.planner} trajectory, "
            f"{d.setup_s * 1000:.0f} ms of it one-off work kept for later plans: the release target read from the "
            f"store (or solved if not stored){built}; not in it: loading the planner, {load_s:.2f} s of imports "
            "and models, before it; the contract check after it; docs/planners.md)"
            + ("" if plan.predicted_landing.tolerance is None else f"\n{plan.predicted_landing.tolerance.summary()}")
            + _target_line(plan))


def _target_line(plan: FlipPlan) -> str:
    """For a flip to a place: the target and where the plan predicts the box comes to rest."""
    target, rest = plan.request.land_at, plan.predicted_landing.rest_xy
    if target is None or rest is None:
        return ""
    miss = math.hypot(rest[0] - target[0], rest[1] - target[1])
    return (f"\nlands at ({target[0]:.3f}, {target[1]:.3f}) m: predicted to come to rest at ({rest[0]:.4f}, "
            f"{rest[1]:.4f}) m, {miss * 1000:.1f} mm from it")


def _cmd_demo(args: argparse.Namespace) -> int:
    from flipopt.demo import run_demo
    from flipopt.planning import flip_request
    from flipopt.scenario import load_scenario

    _check_out_dir(args.out)
    scenario = load_scenario(args.scenario, args.pose)
    load_s = _load_planner(args.planner, flip_request(scenario.box_pose, box=scenario.box, flip=scenario.flip_spec(),
                                                      table_height=scenario.table_height))
    report = run_demo(scenario, args.out, planner=args.planner, pictures=not args.no_pictures)
    run, plan, pose = report.run, report.plan, scenario.box_pose
    print(f"scenario {scenario.name!r}: box {'x'.join(f'{s:g}' for s in scenario.box.size)} m, "
          f"{scenario.box.mass:g} kg at x={pose.x:g} m y={pose.y:g} m yaw={pose.yaw:g} rad, {scenario.turn} flip")
    if run.estimate is not None:
        print(f"perceived: {run.estimate.summary()}")
    print(f"plan: {_plan_line(plan, load_s)}")
    res = plan.diagnostics.residuals
    print(f"limits: {res['max_velocity_ratio']:.3f} of the velocity limits, "
          f"{res['max_acceleration_ratio']:.3f} of the acceleration limits at most")
    r = plan.release
    print(f"release: box centre {r.position.round(3).tolist()} m, velocity {r.velocity.round(3).tolist()} m/s, "
          f"spin {plan.spin:.3f} rad/s (the paper's closed form from rest at that height: {report.paper_spin:.3f})")
    s = report.sensitivity
    print(f"sensitivity: {math.degrees(s.per_spin):.3g} deg per rad/s of spin, "
          f"{math.degrees(s.per_release_time) * 1e-3:.3g} deg per ms of late release")
    print(f"verdict: {run.summary()}")
    print("wrote " + ", ".join(str(f) for f in report.files))
    return 0 if run.success else 1


def _turn(text: str) -> str | float:
    """A ``--flip`` value: a named flip, or a rotation to upright [rad]."""
    try:
        return float(text)
    except ValueError:
        return text


def _flip_request(args: argparse.Namespace, box: Box, turn: str | float) -> PlanRequest:
    """What ``flipopt flip`` plans (the box where ``--x --y --yaw`` put it)."""
    from flipopt.planning import flip_request

    return flip_request((args.x, args.y, args.yaw), box=box, flip=turn, land_at=args.land_at)


def _cmd_flip(args: argparse.Namespace) -> int:
    turn = _turn(args.flip)
    box = _object_of(args)
    assert box is not None  # flip has a default object
    _check_out_dir(args.out, flip_file=True)
    if args.sim:
        from flipopt.run import run_flip
        from flipopt.sim.executor import ExecutionConfig
        from flipopt.sim.tracking import TrackingModel

        noise, seed = args.noise or 0.0, args.seed or 0
        _check_noise_and_seed(noise, seed)
        delay, offset, tracking = _cell_errors(args)
        load_s = _load_planner(args.planner, _flip_request(args, box, turn))
        run = run_flip((args.x, args.y, args.yaw), box=box, planner=args.planner, flip=turn, noise_sigma=noise,
                       seed=seed, out_dir=args.out, grasp_offset_m=offset, land_at=args.land_at,
                       execution_config=ExecutionConfig(release_delay_s=delay, tracking=TrackingModel.named(tracking)))
        nominal = (delay, offset, tracking) == (0.0, 0.0, "ideal")
        cell = "" if nominal else f"\n{_cell_errors_text(delay, offset, tracking)}"
        placed = ("" if args.land_at is None else f"; came to rest at ({run.verdict.final_xy[0]:.4f}, "
                  f"{run.verdict.final_xy[1]:.4f}) m, {run.landing_error_m * 1000:.1f} mm from the target")
        print(f"{_plan_line(run.plan, load_s)}{cell}\n{run.summary()}{placed}; wrote {run.files[0]} and "
              f"{run.files[1]}")
        return 0 if run.success else 1
    from flipopt.planning import plan_flip

    _refuse_unused(args, "--sim", {"noise": "--noise", "seed": "--seed", **CELL_ERROR_OPTIONS})
    load_s = _load_planner(args.planner, _flip_request(args, box, turn))
    plan = plan_flip((args.x, args.y, args.yaw), box=box, planner=args.planner, flip=turn, tolerance=True,
                     land_at=args.land_at)
    csv_path, json_path = plan.write(args.out)
    print(f"{_plan_line(plan, load_s)}; wrote {csv_path} and {json_path}")
    return 0


def _cmd_play(args: argparse.Namespace) -> int:
    import math

    from flipopt.io.flipfile import flip_paths, read_flip
    from flipopt.robot.model import RobotModel
    from flipopt.sim.executor import execute
    from flipopt.sim.judge import judge
    from flipopt.sim.scene import Scene
    from flipopt.trajectory import check_within_limits

    trajectory, record = read_flip(args.flip)
    robot = RobotModel()
    check_within_limits(trajectory, robot.limits, robot.finger_stroke, source=str(flip_paths(args.flip)[0]))
    with Scene(record.box, table_height=record.table_height) as scene:
        execution = execute(scene, trajectory, record.box_pose)
    verdict = judge(record.box, execution, record.predicted_landing.window_deg[1])
    spin = math.nan if execution.release_state is None else float(
        sum(w * w for w in execution.release_state.omega_world) ** 0.5)
    print(f"{'UPRIGHT' if verdict.upright else 'FAILED'}: {verdict.reason}; first contact "
          f"{verdict.first_contact_tilt_deg:.1f} deg (planned {record.predicted_landing.tilt_deg:.1f}); spin at "
          f"separation {spin:.3f} rad/s; tracking error {execution.max_tracking_error_rad:.2e} rad")
    return 0 if verdict.upright else 1


def _cmd_perceive(args: argparse.Namespace) -> int:
    import json

    from flipopt.box import BoxPose
    from flipopt.perception.pipeline import perceive

    _check_noise_and_seed(args.noise, args.seed)
    box = _object_of(args)
    assert box is not None  # perceive has a default object
    if args.standing and not box.is_cylinder:
        raise InvalidValueError(f"--standing stands a cylinder on an end; the object is a box ({box.describe()}): "
                                "give --object NAME of a can or --cylinder D,L")
    result = perceive(box, BoxPose(args.x, args.y, args.yaw), estimator=args.estimator, noise=args.noise,
                      seed=args.seed, standing=args.standing)
    e = result.estimate
    print(json.dumps({
        "estimate": {"x": e.x, "y": e.y, "yaw": None if e.standing else e.yaw, "top_height": e.top_height,
                     "length": e.length, "width": e.width, "n_points": e.n_points, "estimator": e.estimator,
                     "standing": e.standing},
        "truth": {"x": result.truth.x, "y": result.truth.y, "yaw": result.truth.yaw, "standing": args.standing},
        "error": {key: None if math.isnan(value) else value for key, value in result.error.items()},
    }))
    return 0


def _progress_printer(label: str) -> Callable[[int, int], None]:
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


def _cmd_bench(args: argparse.Namespace) -> int:
    import time
    from pathlib import Path

    from flipopt.bench import bench_tasks, make_executor, run_benchmark, summarise, write_results
    from flipopt.bench.first_plan import first_plans
    from flipopt.bench.plots import write_plots
    from flipopt.bench.report import write_run_info
    from flipopt.bench.summary import comparator_ratios, machine_summary
    from flipopt.scenario import load_problem_set

    from flipopt.bench import Perturbation

    if not args.sim:
        _refuse_unused(args, "--sim", {"no_perception": "--no-perception", "engine": "--engine",
                                       "release_jitter": "--release-jitter", "cell_com_offset": "--cell-com-offset",
                                       **CELL_ERROR_OPTIONS})
    args.no_perception = bool(args.no_perception)
    delay, offset, tracking = _cell_errors(args)
    jitter = 0.0 if args.release_jitter is None else args.release_jitter
    if not 0.0 <= jitter < 0.05:
        raise InvalidValueError(f"--release-jitter {jitter:g}: the half-width of the random release delay must lie in "
                                "[0, 0.05) s, e.g. --release-jitter 0.005")
    if abs(delay) + jitter >= 0.1:
        raise InvalidValueError(f"--release-delay {delay:g} with --release-jitter {jitter:g}: together they must stay "
                                "under 0.1 s")
    cell_com = None if args.cell_com_offset is None else tuple(args.cell_com_offset)
    perturbation = Perturbation(release_delay_s=delay, grasp_offset_m=offset, tracking=tracking,
                                release_jitter_s=jitter, com_offset_m=cell_com)
    from flipopt.bench.tasks import ENGINES

    engine = args.engine or "pybullet"
    if engine not in ENGINES:
        raise InvalidValueError(f"--engine {engine}: not an engine; give one of {', '.join(ENGINES)}")
    _check_out_dir(args.out)
    problems = load_problem_set(args.problems)
    if args.flip is not None:
        problems = problems.with_turn(_turn(args.flip))
    box = _object_of(args, problems.base.box)
    if box is not None:
        problems = problems.with_box(box)
    names = [n.strip() for n in args.planners.split(",") if n.strip()]
    executor = make_executor(args.executor, args.workers, args.scheduler)
    started = time.perf_counter()
    rows = run_benchmark(problems, names, simulate=args.sim, perceive=not args.no_perception, executor=executor,
                         progress=_progress_printer("flips" if args.sim else "plans"), perturbation=perturbation,
                         engine=engine)
    out = Path(args.out)
    write_results(rows, out / "results.csv")
    wall = time.perf_counter() - started
    print(f"first plan of each planner in a fresh process ({', '.join(names)})", file=sys.stderr, flush=True)
    firsts = first_plans(bench_tasks(problems, names))
    command = " ".join(["flipopt bench --problems", str(args.problems), "--planners", ",".join(names)]
                       + (["--flip", str(args.flip)] if args.flip is not None else [])
                       + _object_flags(args)
                       + ["--sim"] * args.sim + ["--no-perception"] * args.no_perception
                       + [f"{flag}={getattr(args, dest)}" for dest, flag in CELL_ERROR_OPTIONS.items()
                          if getattr(args, dest) is not None]
                       + ([f"--release-jitter={args.release_jitter}"] if args.release_jitter is not None else [])
                       + ([f"--cell-com-offset={','.join(map(str, cell_com))}"] if cell_com is not None else [])
                       + (["--engine", engine] if engine != "pybullet" else [])
                       + ["--workers", str(args.workers), "--out", str(args.out)])
    run_info = f"Run: `{command}` ({executor.name} executor): {wall:.0f} s wall time."
    cell = {}
    if args.sim:
        from flipopt.sim.executor import ExecutionConfig

        run_info += " " + _cell_errors_text(delay, offset, tracking, jitter, cell_com)
        cell = {"release_delay_s": delay, "grasp_offset_m": offset, "tracking": tracking, "release_jitter_s": jitter,
                "release_ramp_s": ExecutionConfig().release_ramp_s,
                **({"cell_com_offset_m": list(cell_com)} if cell_com is not None else {})}
    single = args.sim and not jitter  # the predictions are checked against one error at a time
    summary = summarise(rows, problems, perceive=not args.no_perception, run_info=run_info, first_plans=firsts,
                        release_delay_s=delay if single else 0.0, grasp_offset_m=offset if single else 0.0)
    if args.sim and (delay, offset, tracking, jitter, cell_com) != (0.0, 0.0, "ideal", 0.0, None):  # a perturbed cell
        title, rest = summary.split("\n", 1)
        summary = f"{title}\n\n{_cell_errors_text(delay, offset, tracking, jitter, cell_com)}\n{rest}"
    (out / "summary.md").write_text(summary)
    write_run_info(out, command=command, problems=str(args.problems), planners=names, simulate=args.sim, flip=args.flip,
                   perceive=not args.no_perception, executor=executor.name, workers=args.workers, wall_s=wall,
                   machine=machine_summary(), first_plan={n: f.as_dict() for n, f in firsts.items()},
                   comparator_ratios={n: {k: None if isinstance(v, float) and math.isnan(v) else v
                                          for k, v in r.items()} for n, r in comparator_ratios(rows).items()},
                   **cell)
    if not args.no_plots:
        write_plots(rows, problems, out)
    print(summary)
    return 0


def _cmd_robustness(args: argparse.Namespace) -> int:
    import time
    from pathlib import Path

    from flipopt.bench import make_executor
    from flipopt.bench.report import write_run_info
    from flipopt.bench.robustness import plot_sensitivity, run_study, summarise_study, write_study
    from flipopt.bench.summary import machine_summary
    from flipopt.scenario import load_problem_set
    from flipopt.sim.executor import ExecutionConfig

    if args.poses < 1:
        raise InvalidValueError(f"--poses must be at least 1, got {args.poses}")
    _check_out_dir(args.out)
    problems = load_problem_set(args.problems)
    if args.flip is not None:
        problems = problems.with_turn(_turn(args.flip))
    box = _object_of(args, problems.base.box)
    if box is not None:
        problems = problems.with_box(box)
    names = [n.strip() for n in args.planners.split(",") if n.strip()]
    executor = make_executor(args.executor, args.workers, args.scheduler)
    started = time.perf_counter()
    rows = run_study(problems, names, args.poses, executor=executor, progress=_progress_printer("flips"))
    command = (f"flipopt robustness --problems {args.problems} --planners {','.join(names)} "
               + (f"--flip {args.flip} " if args.flip is not None else "")
               + "".join(f"{flag} " for flag in _object_flags(args))
               + f"--poses {args.poses} --workers {args.workers} --out {args.out}")
    wall = time.perf_counter() - started
    run_info = f"Run: `{command}` ({executor.name} executor): {wall:.0f} s wall time."
    out = Path(args.out)
    write_run_info(out, command=command, problems=str(args.problems), planners=names, simulate=True, perceive=True,
                   executor=executor.name, workers=args.workers, wall_s=wall, poses=args.poses,
                   machine=machine_summary(), release_ramp_s=ExecutionConfig().release_ramp_s)
    write_study(rows, out / "robustness.csv")
    text = summarise_study(rows, problems, args.poses, run_info)
    (out / "robustness.md").write_text(text)
    plot_sensitivity(rows, out / "sensitivity.png")
    print(text)
    return 0


def _cmd_report(args: argparse.Namespace) -> int:
    from flipopt.bench.report import suite_commands, write_page

    results, page = Path(args.results), Path(args.page)
    if not args.make_runs:
        _refuse_unused(args, "--run", {"workers": "--workers", "only": "--only", "drake": "--drake"})
    args.workers = 2 if args.workers is None else args.workers
    args.drake = args.drake or "auto"
    if page.is_dir():
        raise InvalidValueError(f"--page {args.page}: is a directory; give the page's file name, "
                                "e.g. docs/results/README.md")
    _check_out_dir(str(page.parent), "--page")
    if args.make_runs:
        _check_out_dir(args.results, "--results")
        drake = args.drake == "yes" or (args.drake == "auto" and _has_drake())
        only = tuple(n.strip() for n in args.only.split(",") if n.strip()) if args.only else ()
        for run, argv in suite_commands(results, args.workers, drake, only):
            print(f"== {run.title}: flipopt {' '.join(argv)}", file=sys.stderr, flush=True)
            status = main(argv)
            if status != 0:
                return status
    print(f"wrote {write_page(results, page)}")
    return 0


def _has_drake() -> bool:
    import importlib.util

    return importlib.util.find_spec("pydrake") is not None


def _add_executor_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--workers", type=int, default=1,
                        help="processes to run flips in (default 1); results are the same as a serial run's, but for a "
                             "simulated landing at the edge of what stands (docs/benchmark.md)")
    parser.add_argument("--executor", choices=("serial", "process", "dask"), default=None,
                        help="where tasks run (default: serial for 1 worker, else a local process pool); "
                             "dask needs the extra flipopt[dask]")
    parser.add_argument("--scheduler", default=None, help="with --executor dask: a Dask scheduler's address "
                                                          "(default: a local cluster of --workers processes)")


def _cmd_feasibility(args: argparse.Namespace) -> int:
    import json
    import time

    started = time.perf_counter()
    from flipopt.box import BoxPose
    from flipopt.grasp import plan_grasp
    from flipopt.physics import TURNS_TO_UPRIGHT, FlipSpec
    from flipopt.problem import VELOCITY_MARGIN
    from flipopt.release.targets import ReleaseTargets
    from flipopt.robot.model import RobotModel

    bad = [m for m in args.margins if not (math.isfinite(m) and 0.0 < m <= 1.0)]
    if bad:
        raise InvalidValueError(f"--margins: each margin is a fraction of the velocity limits in (0, 1], got "
                                f"{', '.join(map(str, bad))}; e.g. --margins 1.0 0.9")
    if args.out is not None:
        _check_out_dir(args.out)
    robot, box = RobotModel(), _object_of(args)
    assert box is not None  # feasibility has a default object
    grasp = plan_grasp(box, BoxPose(0.55, 0.0, 0.0), robot)
    releases = ReleaseTargets(robot)
    problem = releases.problem_for(grasp, FlipSpec("quarter"))  # at the planning margins
    limits = releases.envelope(problem, margins=tuple(args.margins))
    verdicts = {turn: releases.verdict(problem.with_flip(FlipSpec(turn))) for turn in TURNS_TO_UPRIGHT}
    reach = _throw_reach(releases, problem)
    data = {"box_size_m": list(box.size), "object": box.describe(), "planning_margin": VELOCITY_MARGIN,
            "margins": [limit.as_dict() for limit in limits],
            "flips": {turn: v.as_dict() for turn, v in verdicts.items()}, "reach": reach}
    if args.out is not None:
        from flipopt.bench.report import ENVELOPE_FILE, write_run_info
        from flipopt.bench.summary import machine_summary

        out = Path(args.out)
        write_run_info(out, command="flipopt feasibility --margins " + " ".join(f"{m:g}" for m in args.margins)
                       + f" --out {args.out}", wall_s=time.perf_counter() - started, executor="serial",
                       machine=machine_summary())
        (out / ENVELOPE_FILE).write_text(json.dumps(data, indent=2) + "\n")
    if args.json:
        print(json.dumps(data, indent=2))
        return 0
    print(f"the flip envelope of the {box.describe()}, gripped across {box.size[grasp.grip_axis] * 1e3:.0f} mm:")
    for limit in limits:
        print(f"at {limit.velocity_margin:.2f} of the limits: {limit.summary()}")
    print(f"named flips at the planning margin ({VELOCITY_MARGIN:.2f} of the velocity limits):")
    for turn, v in verdicts.items():
        if v.target is not None:  # feasible
            t = v.target
            verdict = (f"feasible: {t.rotation:.3f} rad at {t.spin:.2f} rad/s, {t.flight_time:.3f} s of flight, "
                       f"{t.impact_speed:.2f} m/s impact")
        else:
            verdict = "infeasible"
        print(f"  {turn:13s} needs {v.rotation:.3f} rad in the air (at least {v.least_rotation:.3f}): {verdict}")
    lo, hi = reach["rest_radius_m"]
    a_lo, a_hi = reach["rest_azimuth_deg"]
    print(f"reach of the quarter flip (a flip to a place, --land-at): the box comes to rest standing "
          f"{lo:.3f}-{hi:.3f} m from the base axis, at azimuths {a_lo:.0f} to {a_hi:.0f} deg at every such distance "
          f"for the grasp of a box at (0.55, 0) m, yaw 0 (joint 1's range); it rests "
          f"{reach['rest_from_release_m'][0] * 100:.1f}-"
          f"{reach['rest_from_release_m'][1] * 100:.1f} cm from under its release point (the horizontal speed "
          "is cancelled: the release moves over the target)")
    return 0


def _throw_reach(releases: ReleaseTargets, problem: FlipProblem) -> dict:
    """Where a flip to a place can bring the box to rest: the band of distances from the base axis, the
    azimuths joint 1 reaches for ``problem``'s grasp, and how far the box rests from under its release
    (the quarter flip)."""
    import numpy as np

    from flipopt.physics import FlipSpec

    problem = problem.with_flip(FlipSpec("quarter"))
    lo, hi = releases.rest_radius_band(problem)
    offsets, azimuths = [], []
    for radius in np.linspace(lo, hi, 5):
        target = releases.landing_at(problem, float(radius))
        if target is None:
            continue
        offsets.append(float(np.hypot(*(target.rest_xy - target.centre[:2]))))
        azimuths.append(releases.rest_azimuths(target))
    a_lo, a_hi = max(a for a, _ in azimuths), min(b for _, b in azimuths)
    return {"flip": "quarter", "rest_radius_m": [lo, hi], "rest_azimuth_deg": [math.degrees(a_lo), math.degrees(a_hi)],
            "rest_from_release_m": [min(offsets), max(offsets)]}


def _cmd_robot(args: argparse.Namespace) -> int:
    from flipopt.robot.model import RobotDescription, RobotModel

    robot = RobotModel(RobotDescription.load(args.robot))
    lim = robot.limits
    print(f"{robot.name}: {robot.dof} arm joints, URDF {robot.description.urdf_path}")
    print(f"{'joint':14s} {'position [deg]':>16s} {'velocity [deg/s]':>17s} {'accel [rad/s^2]':>16s} "
          f"{'jerk [rad/s^3]':>15s}")
    for i, name in enumerate(lim.names):
        print(f"{name:14s} {math.degrees(lim.lower[i]):7.1f}..{math.degrees(lim.upper[i]):<7.1f} "
              f"{math.degrees(lim.velocity[i]):17.1f} {lim.acceleration[i]:16.2f} {lim.jerk[i]:15.1f}")
    print(f"gripper stroke {robot.finger_stroke * 1000:.0f} mm; frames: "
          + ", ".join(n for n in robot.frame_names if n != "universe"))
    return 0


def _finite_float(text: str) -> float:
    """An argparse type: a finite number (``inf`` and ``nan`` are no place on the table)."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a number, got {text!r}") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"must be a finite number, got {text!r}")
    return value


def _lengths(count: int) -> Any:
    """An argparse type: ``count`` positive finite lengths joined by commas [m], e.g. ``0.2,0.05,0.08``."""

    def parse(text: str) -> tuple[float, ...]:
        values = _offsets(count)(text)
        if not all(v > 0 for v in values):
            raise argparse.ArgumentTypeError(f"lengths must be positive [m], got {text!r}")
        return values

    return parse


def _offsets(count: int) -> Any:
    """An argparse type: ``count`` finite lengths of either sign joined by commas [m], e.g. ``0.02,0,0``."""

    def parse(text: str) -> tuple[float, ...]:
        parts = text.split(",")
        if len(parts) != count:
            raise argparse.ArgumentTypeError(f"must be {count} lengths [m] joined by commas, got {text!r}")
        return tuple(_finite_float(part) for part in parts)

    return parse


def _add_object_arguments(parser: argparse.ArgumentParser, default: str | None) -> None:
    """--object NAME, or a custom --box L,W,H / --cylinder D,L with --mass M (and --friction F); --com-offset."""
    group = parser.add_mutually_exclusive_group()
    group.add_argument("--object", default=None,
                       help="the object to flip, by catalogue name (default: "
                       f"{default or 'the problem set' + chr(39) + 's'}; docs/objects.md lists them)")
    group.add_argument("--box", type=_lengths(3), default=None, metavar="L,W,H",
                       help="a custom box lying on the table: its length, width and height [m]; needs --mass")
    group.add_argument("--cylinder", type=_lengths(2), default=None, metavar="D,L",
                       help="a custom cylinder lying on its side: its diameter and length [m]; needs --mass")
    parser.add_argument("--mass", type=_finite_float, default=None, metavar="KG",
                        help="the custom object's mass [kg] (with --box or --cylinder)")
    parser.add_argument("--friction", type=_finite_float, default=None,
                        help="the custom object's Coulomb friction (with --box or --cylinder; default 0.8)")
    parser.add_argument("--com-offset", type=_offsets(3), default=None, metavar="X,Y,Z",
                        help="the object's centre of mass off its centre, box frame [m] (non-uniform density; "
                        "any object; write --com-offset=-0.02,0,0 for a negative first; docs/objects.md)")
    parser.set_defaults(default_object=default)


def _object_of(args: argparse.Namespace, base: Box | None = None) -> Box | None:
    """The object the arguments of :func:`_add_object_arguments` name (None: none named, no default);
    ``base``: the object --com-offset alone moves (a problem set's)."""
    from flipopt.box import Box
    from flipopt.objects import catalogue_box

    custom = args.box is not None or args.cylinder is not None
    if not custom:
        if args.mass is not None or args.friction is not None:
            raise InvalidValueError("--mass and --friction describe a custom object: give them with --box L,W,H or "
                                    "--cylinder D,L (a catalogue --object has its own)")
        name = args.object or args.default_object
        if name is None:
            return None if base is None or args.com_offset is None else _with_com_offset(base, args.com_offset)
        return _with_com_offset(catalogue_box(name), args.com_offset)
    if args.mass is None:
        raise InvalidValueError(f"--{'box' if args.box is not None else 'cylinder'} needs --mass KG, the object's mass")
    friction = 0.8 if args.friction is None else args.friction
    if args.box is not None:
        return _with_com_offset(Box(size=args.box, mass=args.mass, friction=friction), args.com_offset)
    diameter, length = args.cylinder
    return _with_com_offset(Box.cylinder(diameter, length, args.mass, friction), args.com_offset)


def _object_flags(args: argparse.Namespace) -> list[str]:
    """The object options given, as a command line quotes them (:func:`_add_object_arguments`)."""
    return ((["--object", str(args.object)] if args.object is not None else [])
            + ([f"--box={','.join(map(str, args.box))}"] if args.box is not None else [])
            + ([f"--cylinder={','.join(map(str, args.cylinder))}"] if args.cylinder is not None else [])
            + ([f"--mass={args.mass}"] if args.mass is not None else [])
            + ([f"--friction={args.friction}"] if args.friction is not None else [])
            + ([f"--com-offset={','.join(map(str, args.com_offset))}"] if args.com_offset is not None else []))


def _with_com_offset(box: Box, offset: tuple[float, ...] | None) -> Box:
    import dataclasses

    if offset is None:
        return box
    x, y, z = offset
    return dataclasses.replace(box, com_offset=(x, y, z))


def _add_box_pose_arguments(parser: argparse.ArgumentParser) -> None:
    parser.epilog = "A negative number may follow its option (--yaw -1.5, --y -1e-1) or be joined to it (--yaw=-1.5)."
    parser.add_argument("--x", type=_finite_float, required=True, help="box centre x [m], world frame")
    parser.add_argument("--y", type=_finite_float, required=True, help="box centre y [m], world frame")
    parser.add_argument("--yaw", type=_finite_float, default=0.0, help="box yaw about world z [rad] (default 0)")


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of the ``flipopt`` command."""
    parser = argparse.ArgumentParser(prog="flipopt", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)

    demo = sub.add_parser("demo", help="the main job on the built-in default scenario (or a scenario file)")
    demo.add_argument("--scenario", default=None, help="scenario TOML (default: problems/default.toml)")
    demo.add_argument("--pose", default=None, help="id of the [[pose]] to use (default: the first)")
    demo.add_argument("--out", default="out", help="output directory (default: out)")
    demo.add_argument("--planner", default="auto", help="auto (default), opt, ik, ruckig, or drake-kto "
                      "(the paper's Drake/SNOPT set-up; needs the drake extra)")
    demo.add_argument("--no-pictures", action="store_true", help="skip flip.gif and joint_velocities.png")
    demo.set_defaults(run=_cmd_demo)

    flip = sub.add_parser("flip", help="plan a flip of the box at (x, y, yaw) and write flip.csv + flip.json")
    _add_box_pose_arguments(flip)
    flip.add_argument("--planner", default="auto", help="auto (default), opt, ik, ruckig, or drake-kto "
                      "(the paper's Drake/SNOPT set-up; needs the drake extra)")
    flip.add_argument("--flip", default="quarter",
                      help="quarter (default), half, three-quarter, or a rotation to upright [rad]")
    _add_object_arguments(flip, "default-box")
    flip.add_argument("--land-at", type=_finite_float, nargs=2, default=None, metavar=("X", "Y"),
                      help="flip to a place: the box comes to rest standing with its centre at world (X, Y) [m] "
                      "(refused, with the reachable region, where it cannot)")
    flip.add_argument("--out", default="out", help="output directory (default: out)")
    flip.add_argument("--sim", action="store_true",
                      help="perceive, plan, simulate and judge in the PyBullet cell; flip.json gets sim and timings")
    flip.add_argument("--noise", type=float, default=None, help="with --sim: depth noise sigma [m] (default 0)")
    flip.add_argument("--seed", type=int, default=None, help="with --sim: seed of the depth noise (default 0)")
    _cell_error_arguments(flip)
    flip.set_defaults(run=_cmd_flip)

    play = sub.add_parser("play", help="play a flip.csv (+ flip.json beside it) in the simulated cell and judge it")
    play.add_argument("flip", help="flip.csv, flip.json or the directory holding both")
    play.set_defaults(run=_cmd_play)

    per = sub.add_parser("perceive", help="place an object (the default box), render the overhead camera, estimate "
                         "its pose")
    _add_box_pose_arguments(per)
    _add_object_arguments(per, "default-box")
    per.add_argument("--estimator", default=None, help="min-area-rect (a box's default), corners (the paper's), "
                     "cylinder (a cylinder's default, lying or standing) or standing-cylinder")
    per.add_argument("--standing", action="store_true", help="stand the cylinder on an end instead of laying it on "
                     "its side (--yaw then turns it about its axis)")
    per.add_argument("--noise", type=float, default=0.0, help="depth noise sigma [m] (default 0)")
    per.add_argument("--seed", type=int, default=0, help="seed of the depth noise (default 0)")
    per.set_defaults(run=_cmd_perceive)

    bench = sub.add_parser("bench", help="plan (and with --sim fly) every pose of a problem set with every planner; "
                                "results.csv, summary.md and plots")
    bench.add_argument("--problems", required=True,
                       help="problem set: a TOML file or a built-in set's name (e.g. random200, paper_table1)")
    bench.add_argument("--planners", default="opt,ik,ruckig",
                       help="comma-separated planner names (default: opt,ik,ruckig; also drake-kto, with the "
                       "drake extra)")
    bench.add_argument("--out", default="bench-out", help="output directory (default: bench-out)")
    bench.add_argument("--flip", default=None,
                       help="the flip for every pose instead of the set's own: quarter, half, three-quarter or a "
                       "rotation to upright [rad]")
    _add_object_arguments(bench, None)
    bench.add_argument("--sim", action="store_true", help="also perceive, simulate and judge every flip")
    bench.add_argument("--no-perception", action="store_true", default=None,
                       help="with --sim: plan for the true pose")
    _cell_error_arguments(bench)
    bench.add_argument("--release-jitter", type=_finite_float, default=None, metavar="SECONDS",
                       help="with --sim: each flip's fingers open a further delay drawn uniformly from [-S, S] (from a "
                       "stable hash of the pose id), e.g. 0.005; the plan is not told (default 0)")
    bench.add_argument("--cell-com-offset", type=_offsets(3), default=None, metavar="X,Y,Z",
                       help="with --sim: the box in the cell has its centre of mass here, from its centre, box frame "
                       "[m]; the plan is not told (it plans for --com-offset, default the object's own)")
    bench.add_argument("--engine", default=None,
                       help="with --sim: who judges the landing (default: pybullet): pybullet, mujoco (PyBullet's "
                       "cell still plays the arm; MuJoCo flies and lands the box from the state PyBullet measured "
                       "when the fingers let go, and from the plan's ideal release) or both (results.csv's "
                       "mujoco_success beside sim_success; summary.md reports their agreement)")
    _add_executor_arguments(bench)
    bench.add_argument("--no-plots", action="store_true", help="skip outcomes_xy.png, outcomes_yaw.png, plan_times.png")
    bench.set_defaults(run=_cmd_bench)

    rob = sub.add_parser("robustness", help="Monte Carlo over what goes wrong on a real cell: success against "
                                            "perception noise, grasp offset, friction, late or early release, "
                                            "release jitter, box mass, tracking lag")
    rob.add_argument("--problems", default="random100", help="problem set (default: random100)")
    rob.add_argument("--planners", default="ik,ruckig,opt", help="comma-separated planner names (default: "
                     "ik,ruckig,opt)")
    rob.add_argument("--flip", default=None,
                     help="the flip for every pose instead of the set's own: quarter, half, three-quarter or a "
                     "rotation to upright [rad]")
    rob.add_argument("--poses", type=int, default=20, help="the set's first N poses (default 20)")
    rob.add_argument("--out", default="robustness-out", help="output directory (default: robustness-out)")
    _add_object_arguments(rob, None)
    _add_executor_arguments(rob)
    rob.set_defaults(run=_cmd_robustness)

    rep = sub.add_parser("report",
                         help="write docs/results/README.md from the standard runs (with --run: make them first)")
    rep.add_argument("--results", default="docs/results", help="where the runs are (default: docs/results)")
    rep.add_argument("--page", default="docs/results/README.md",
                     help="the page to write (default: docs/results/README.md)")
    rep.add_argument("--run", action="store_true", dest="make_runs",
                     help="make every run of the suite first (long: see docs/benchmark.md)")
    rep.add_argument("--workers", type=int, default=None, help="with --run: worker processes (default 2)")
    rep.add_argument("--only", default=None,
                     help="with --run: make only these runs of the suite (comma-separated names, e.g. envelope,"
                     "random200-sim-half); the page is written from every run found")
    rep.add_argument("--drake", choices=("auto", "yes", "no"), default=None,
                     help="with --run: also run the Drake comparator (auto: if the drake extra is installed)")
    rep.set_defaults(run=_cmd_report)

    feas = sub.add_parser("feasibility", help="the largest in-air rotation of the default box within the limits, "
                          "and which named flips land")
    feas.add_argument("--margins", type=float, nargs="+", default=[1.0, 0.9],
                      help="fractions of the velocity limits to study, in (0, 1] (default: 1.0 0.9); smaller "
                      "margins are followed down from the largest by continuation")
    _add_object_arguments(feas, "default-box")
    feas.add_argument("--json", action="store_true", help="print one JSON object on stdout instead of text")
    feas.add_argument("--out", default=None, help="also write envelope.json and run.json into this directory")
    feas.set_defaults(run=_cmd_feasibility)

    robot = sub.add_parser("robot", help="print the robot description's joints, limits and frames")
    robot.add_argument("--robot", default="iiwa14_wsg50", help="folder name in robots/ (default: iiwa14_wsg50)")
    robot.set_defaults(run=_cmd_robot)
    return parser


_NUMBER = re.compile(r"-(\d+\.?\d*|\.\d+)(e[+-]?\d+)?|-inf(inity)?|-nan", re.IGNORECASE)
"""A negative number as float() reads it (argparse alone takes only ``-1`` and ``-1.5`` for one)."""


def _join_negative_numbers(argv: list[str]) -> list[str]:
    """``--opt -1e3`` as ``--opt=-1e3``, so that argparse does not take a negative number argparse
    cannot recognise (``-inf``, ``-1e3``) for an option."""
    joined: list[str] = []
    for token in argv:
        previous = joined[-1] if joined else ""
        if (_NUMBER.fullmatch(token) and previous.startswith("--") and "=" not in previous
                and previous != "--"):
            joined[-1] = f"{previous}={token}"
        else:
            joined.append(token)
    return joined


def _refuse_empty_values(parser: argparse.ArgumentParser, args: argparse.Namespace) -> None:
    """argparse strips a ``--`` given as a value (``--problems=--``) and leaves an empty list where one
    value belongs: refuse it as a usage error naming the option."""
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    for action in sub.choices[args.command]._actions:
        if action.nargs is None and action.option_strings and getattr(args, action.dest, None) == []:
            sub.choices[args.command].error(f"{action.option_strings[-1]} needs a value, got '--'")


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``flipopt`` console script; returns the exit status."""
    from flipopt.runtime.interrupts import caused_by_interrupt, interrupts_noted

    command = "flipopt"
    try:
        with interrupts_noted():
            parser = build_parser()
            args = parser.parse_args(_join_negative_numbers(sys.argv[1:] if argv is None else list(argv)))
            _refuse_empty_values(parser, args)
            command = f"flipopt {args.command}"
            return args.run(args)
    except KeyboardInterrupt:
        print(f"{command}: interrupted", file=sys.stderr)
        return INTERRUPTED_STATUS
    except Exception as exc:
        if caused_by_interrupt(exc):  # an interrupt that a library's C code turned into another error
            print(f"{command}: interrupted", file=sys.stderr)
            return INTERRUPTED_STATUS
        if isinstance(exc, FlipoptError):
            print(f"{command}: error: {exc}", file=sys.stderr)
            return 2
        raise


def console() -> None:
    """The console script: exits with :func:`main`'s status."""
    sys.exit(main())


if __name__ == "__main__":
    console()
