"""The results page: ``docs/results/README.md`` written from the benchmark's own output.

The page is assembled from run directories, each written by ``flipopt bench`` or ``flipopt
robustness`` (``run.json`` says how it was made; ``results.csv`` or ``robustness.csv`` holds every
row). :data:`SUITE` is the standard set of runs; ``flipopt report --run`` makes them all (into
``docs/results/<name>/``) and then writes the page, ``flipopt report`` alone rewrites the page from
the runs already there. Nothing on the page is typed by hand: every figure is computed from the rows.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from flipopt.bench.first_plan import FirstPlan
from flipopt.bench.summary import read_results, summarise, wilson_interval
from flipopt.box import offset_mm
from flipopt.errors import InvalidValueError, ResultsFileError, UnknownNameError
from flipopt.grasp import GripperGeometry, choose_grip_axis
from flipopt.objects import catalogue_box
from flipopt.physics import window_top_for_spin
from flipopt.problemsets import OBJECT_SETS, object_set_name
from flipopt.robot.model import RobotModel
from flipopt.scenario import load_problem_set
from flipopt.sim.executor import ExecutionConfig

if TYPE_CHECKING:
    from flipopt.bench.first_plan import FirstPlan
    from flipopt.bench.tasks import BenchRow
    from flipopt.scenario import ProblemSet

RUN_FILE = "run.json"


@dataclass(frozen=True)
class SuiteRun:
    """One run of the standard suite.

    Attributes:
        name: its directory under the results folder; title: its heading on the page.
        problems: the problem set (a built-in name); planners: the planners, in order.
        simulate: fly every plan in the cell (perception in the loop); study: the robustness study
            (over the first ``poses`` poses) instead of a benchmark; envelope: ``flipopt feasibility``
            (the largest rotation per margin, the named flips) instead of a benchmark; flip: the flip
            for every pose (None: the set's own). Runs that only plan use one
            worker: their figures are planning times, and two processes on two cores inflate them
            (docs/notebook/experiments.md).
        release_delay_s, grasp_offset_m, release_jitter_s, tracking: a simulated run's cell errors
            (``flipopt bench --release-delay/--grasp-offset/--release-jitter/--tracking``; 0 and
            "ideal": none); engine: who judges the landings (``--engine``).
        object: a catalogue object instead of the set's box (``--object``, :mod:`flipopt.objects`).
        perceive: with ``simulate``, perception in the loop (else ``--no-perception``: the true pose).
        com_offset: the planned-for object's centre of mass off its centre, box frame [m] (``--com-offset``);
            cell_com_offset: the cell's box's, which the plan is not told (``--cell-com-offset``).
        robots: the robots flown (``bench --robots``; an envelope run's one robot, ``feasibility --robot``);
            empty: the problem set's own (the default robot for an envelope).
    """

    name: str
    title: str
    problems: str
    planners: tuple[str, ...]
    simulate: bool = False
    study: bool = False
    poses: int = 0
    envelope: bool = False
    flip: str | None = None
    release_delay_s: float = 0.0
    grasp_offset_m: float = 0.0
    release_jitter_s: float = 0.0
    tracking: str = "ideal"
    engine: str = "pybullet"
    object: str | None = None
    perceive: bool = True
    com_offset: tuple[float, float, float] | None = None
    cell_com_offset: tuple[float, float, float] | None = None
    robots: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        if self.envelope and len(self.robots) > 1:
            raise InvalidValueError(f"suite run {self.name!r}: an envelope is one robot's, got {self.robots}")


HEAVY_END_OFFSET_M = (0.025, 0.0, 0.0)
"""The suite's non-uniform box: the default box with its centre of mass 25 mm towards one end face (an
eighth of its length: three quarters of its mass in that half), :attr:`flipopt.box.Box.com_offset`."""

ENVELOPE_MARGINS = ("1.0", "0.95", "0.9")
"""The velocity margins of the suite's envelope run."""

ENVELOPE_FILE = "envelope.json"

SUITE = (
    SuiteRun("envelope", "The flip envelope of the iiwa 14", "", (), envelope=True),
    SuiteRun("envelope-panda", "The flip envelope of the Franka Panda", "", (), envelope=True, robots=("panda",)),
    SuiteRun("random200-planning", "Planning: the random set", "random200", ("opt", "ik", "ruckig")),
    SuiteRun("random200-sim-default", "Simulated flips: the default planner on the random set", "random200",
             ("auto",), simulate=True, engine="both"),
    SuiteRun("random200-sim-early5", "Simulated flips, the release 5 ms early: the default planner", "random200",
             ("auto",), simulate=True, release_delay_s=-0.005),
    SuiteRun("random200-sim-late5", "Simulated flips, the release 5 ms late: the default planner", "random200",
             ("auto",), simulate=True, release_delay_s=0.005),
    SuiteRun("random200-sim-early10", "Simulated flips, the release 10 ms early: the default planner", "random200",
             ("auto",), simulate=True, release_delay_s=-0.010),
    SuiteRun("random200-sim-offset5", "Simulated flips, the grasp 5 mm off centre: the default planner",
             "random200", ("auto",), simulate=True, grasp_offset_m=0.005),
    SuiteRun("random200-sim-jitter-lag", "Simulated flips, the release +-5 ms at random and the arm lagging: the "
             "default planner", "random200", ("auto",), simulate=True, release_jitter_s=0.005, tracking="lag"),
    SuiteRun("random200-sim", "Simulated flips: every planner on the random set", "random200",
             ("ik", "ruckig", "opt"), simulate=True),
    SuiteRun("random200-sim-half", "Simulated half flips: the default planner on the random set", "random200",
             ("auto",), simulate=True, flip="half"),
    SuiteRun("random200-planning-half", "Planning half flips: every planner on the random set", "random200",
             ("ik", "ruckig", "opt"), flip="half"),
    SuiteRun("random100-sim-half", "Simulated half flips: every planner", "random100", ("ik", "ruckig", "opt"),
             simulate=True, flip="half"),
    SuiteRun("place100-sim", "Flips to a place: the default planner, a target 0.1-0.3 m from each pick",
             "place100", ("auto",), simulate=True),
    *(SuiteRun(f"random100-sim-{name.removeprefix('ycb-')}",
               f"Simulated flips of the YCB {name[4:].replace('-', ' ')}: the default planner, its own poses",
               object_set_name(name), ("auto",), simulate=True, object=name)
      for name in OBJECT_SETS),
    *(SuiteRun(f"random100-sim-half-{name.removeprefix('ycb-')}",
               f"Simulated half flips of the YCB {name[4:].replace('-', ' ')}: the default planner, its own poses",
               object_set_name(name), ("auto",), simulate=True, flip="half", object=name)
      for name in OBJECT_SETS),
    SuiteRun("random200-panda-sim", "The Franka Panda: simulated flips, the default planner on its own random set",
             "random200_panda", ("auto",), simulate=True),
    SuiteRun("random200-panda-sim-half", "The Franka Panda: simulated half flips, the default planner",
             "random200_panda", ("auto",), simulate=True, flip="half"),
    SuiteRun("random200-panda-sim-three-quarter", "The Franka Panda: the paper's three-quarter flip, simulated, "
             "the default planner", "random200_panda", ("auto",), simulate=True, flip="three-quarter"),
    SuiteRun("random100-planning-robots", "Planning: the iiwa 14 and the Panda side by side on one set", "random100",
             ("opt", "ik", "ruckig"), robots=("iiwa14_wsg50", "panda")),
    SuiteRun("random100-sim-com-offset", "Simulated flips of a box heavy at one end, planned for it from its true "
             "pose: the default planner", "random100", ("auto",), simulate=True, perceive=False,
             com_offset=HEAVY_END_OFFSET_M, engine="both"),
    SuiteRun("random100-sim-cell-com-offset", "Simulated flips of a box heavy at one end, planned as uniform: the "
             "default planner", "random100", ("auto",), simulate=True, cell_com_offset=HEAVY_END_OFFSET_M),
    SuiteRun("paper-table1-sim", "The paper's Table I", "paper_table1", ("ik", "ruckig", "opt"), simulate=True),
    SuiteRun("axis-aligned-sim", "Axis-aligned boxes (where the paper's perception failed)", "axis_aligned",
             ("auto",), simulate=True),
    SuiteRun("hard-planning", "Planning: the hard set near the edge of the workspace", "hard",
             ("opt", "ik", "ruckig")),
    SuiteRun("hard-sim", "Simulated flips: the hard set", "hard", ("auto",), simulate=True),
    SuiteRun("robustness", "Robustness", "random100", ("ik", "ruckig", "opt"), study=True, poses=20),
)
"""The standard runs behind ``docs/results/README.md``, in page order."""

OPTIONAL_COMPARATOR = SuiteRun("random100-drake", "The paper's method: Drake KinematicTrajectoryOptimization + SNOPT",
                               "random100", ("drake-kto", "opt"), simulate=True)
"""Run too when the ``drake`` extra is installed."""


def write_run_info(out: Path, **info: Any) -> Path:
    """``run.json`` beside a run's results: how it was made (command, executor, wall time, options)."""
    out.mkdir(parents=True, exist_ok=True)
    path = out / RUN_FILE
    path.write_text(json.dumps(info, indent=2) + "\n")
    return path


def read_run_info(folder: Path) -> dict:
    """A run directory's ``run.json``."""
    path = Path(folder) / RUN_FILE
    try:
        return json.loads(path.read_text())
    except (OSError, json.JSONDecodeError) as exc:
        raise ResultsFileError(f"{path}: not a run written by flipopt bench or flipopt robustness ({exc})") from exc


def first_plans_of(info: dict) -> dict[str, FirstPlan]:
    """A run's first plans in a fresh process, per planner (``run.json``'s ``first_plan``; runs made
    before it was measured have none: their tables say "n/a")."""
    return {name: FirstPlan.from_dict(data) for name, data in info.get("first_plan", {}).items()}


def suite_commands(results: Path, workers: int, drake: bool,
                   only: tuple[str, ...] = ()) -> list[tuple[SuiteRun, list[str]]]:
    """The ``flipopt`` arguments of every run of the suite (or of the runs named in ``only``), writing into
    ``results/<name>``.

    Raises:
        UnknownNameError: a name in ``only`` is not a run of the suite (the error lists them).
    """
    runs = list(SUITE) + ([OPTIONAL_COMPARATOR] if drake else [])
    names = [run.name for run in list(SUITE) + [OPTIONAL_COMPARATOR]]
    for name in only:
        if name not in names:
            raise UnknownNameError("suite run", name, names)
    if only:
        runs = [run for run in list(SUITE) + [OPTIONAL_COMPARATOR] if run.name in only]
    out = []
    for run in runs:
        if run.envelope:
            robot = ["--robot", *run.robots] if run.robots else []
            out.append((run, ["feasibility", *robot, "--margins", *ENVELOPE_MARGINS, "--out", str(results / run.name)]))
            continue
        n = workers if run.simulate or run.study else 1
        args = ["robustness" if run.study else "bench", "--problems", run.problems, "--planners",
                ",".join(run.planners), "--workers", str(n), "--out", str(results / run.name)]
        if run.flip is not None:
            args += ["--flip", run.flip]
        if run.robots:
            args += ["--robots", ",".join(run.robots)]
        if run.object is not None:
            args += ["--object", run.object]
        if run.com_offset is not None:
            args.append(f"--com-offset={','.join(f'{c:g}' for c in run.com_offset)}")
        if run.study:
            args += ["--poses", str(run.poses)]
        elif run.simulate:
            args.append("--sim")
            if run.release_delay_s:
                args.append(f"--release-delay={run.release_delay_s:g}")
            if run.grasp_offset_m:
                args.append(f"--grasp-offset={run.grasp_offset_m:g}")
            if run.release_jitter_s:
                args.append(f"--release-jitter={run.release_jitter_s:g}")
            if run.tracking != "ideal":
                args += ["--tracking", run.tracking]
            if run.engine != "pybullet":
                args += ["--engine", run.engine]
            if not run.perceive:
                args.append("--no-perception")
            if run.cell_com_offset is not None:
                args.append(f"--cell-com-offset={','.join(f'{c:g}' for c in run.cell_com_offset)}")
        out.append((run, args))
    return out


def write_page(results: Path, page: Path) -> Path:
    """``docs/results/README.md`` from every run of the suite found under ``results``."""
    where = _relative(results, page.parent)
    lines = ["# Results", "",
             "Written by `flipopt report` from the runs "
             f"{'in this folder' if where == '.' else f'under `{where}/`'} (each made by the command shown with it; "
             "`flipopt report --run --workers 2` makes them all again). Hand-written reading of these "
             "figures: [benchmark.md](../benchmark.md); how they changed, and the experiments behind flipopt's "
             "choices: [notebook/experiments.md](../notebook/experiments.md).", ""]
    found = [run for run in list(SUITE) + [OPTIONAL_COMPARATOR] if (results / run.name / RUN_FILE).exists()]
    if not found:
        raise ResultsFileError(f"no runs under {results}: make them with flipopt report --run")
    lines += ["| run | problem set | planners | command |", "|---|---|---|---|"]
    for run in found:
        info = read_run_info(results / run.name)
        lines.append(f"| [{run.title}](#{_anchor(run.title)}) | {run.problems or '-'} | "
                     f"{', '.join(run.planners) or '-'} | "
                     f"`{info['command']}` ({info['wall_s']:.0f} s) |")
    lines.append("")
    lines += _object_table(results, found)
    for run in found:
        folder = results / run.name
        info = read_run_info(folder)
        rel = _relative(folder, page.parent)
        lines += [f"## {run.title}", "", f"`{info['command']}`: {info['executor']} executor, "
                  f"{info['wall_s']:.0f} s wall time on {info['machine']}.{_grip_text(info)}", ""]
        if run.envelope:
            lines += _envelope_table(json.loads((folder / ENVELOPE_FILE).read_text()))
            continue
        if run.study:
            text = (folder / "robustness.md").read_text()
            lines += _demote(_body(text)) + [f"![sensitivity]({rel}/sensitivity.png)", ""]
            continue
        problems = load_problem_set(info["problems"])
        if run.object is not None:  # the run flew a catalogue object instead of the set's box

            problems = problems.with_box(catalogue_box(run.object))
        if run.com_offset is not None:
            problems = problems.with_box(replace(problems.base.box, com_offset=run.com_offset))
        rows = read_results(folder / "results.csv")
        cell_com = info.get("cell_com_offset_m")
        if cell_com is not None:
            lines += [f"The cell's box has its centre of mass at {offset_mm(cell_com)} mm from its centre "
                      "(`--cell-com-offset`); the plan takes the box as uniform.", ""]
        lines += _demote(_body(summarise(rows, problems, perceive=info.get("perceive", True),
                                         first_plans=first_plans_of(info),
                                         release_delay_s=info.get("release_delay_s", 0.0),
                                         grasp_offset_m=info.get("grasp_offset_m", 0.0))))
        if run.problems == "paper_table1":
            lines += _paper_table(rows, problems)
        lines += [f"![outcomes over x-y]({rel}/outcomes_xy.png)", "", f"![outcomes over yaw]({rel}/outcomes_yaw.png)",
                  "", f"![planning times]({rel}/plan_times.png)", ""]
    page.write_text("\n".join(lines))
    return page


OBJECT_TABLE_RUNS = ("random200-sim-default",)
"""Runs of the default box the per-object table starts with (the catalogue objects' runs follow)."""


EARLIER_RELEASE_RAMP_S = 0.005
"""How long the cell's grip relaxed before the release in runs whose ``run.json`` does not say (made
before the slower default of :class:`flipopt.sim.executor.ExecutionConfig`)."""


def _release_ramp(info: dict) -> tuple[float, bool]:
    """A run's grip relaxation before the release [s] (``run.json``; the earlier 5 ms where it does not
    say) and whether that is today's default."""
    ramp = float(info.get("release_ramp_s", EARLIER_RELEASE_RAMP_S))
    return ramp, ramp == ExecutionConfig().release_ramp_s


def _grip_text(info: dict) -> str:
    """For a simulated run: how long the grip relaxed before the release, flagged when the run was
    made with the earlier 5 ms relaxation (runs from before ``run.json`` recorded it)."""
    if not info.get("simulate"):
        return ""

    ramp, current = _release_ramp(info)
    text = f" The grip relaxed over the last {ramp * 1e3:.0f} ms before the release"
    if not current:
        text += (f" (not today's {ExecutionConfig().release_ramp_s * 1e3:.0f} ms: this run is older than that "
                 "default; `flipopt report --run` makes it again)")
    return text + "."


def _object_table(results: Path, found: list[SuiteRun]) -> list[str]:
    """One row per object flown by the default planner in the cell: its landing window, how many poses
    planned and stood (with the Wilson interval), the median spin, plan time and cycle, and how long the
    grip relaxed before the release in that run."""
    runs = [run for run in found if run.object is not None or run.name in OBJECT_TABLE_RUNS]
    if not runs:
        return []
    gripper = GripperGeometry.of(RobotModel())
    lines = ["## Per object (the default planner, perception in the loop)", "",
             "| object | flip | run | window top atan(W/H) | planned | upright | 95 % interval (Wilson) | median spin "
             "[rad/s] | median plan [s] | median cycle [s] | grip relaxed over |", "|---" * 11 + "|"]
    today = ExecutionConfig().release_ramp_s
    for run in runs:
        name = run.object or "default-box"
        box = catalogue_box(name)
        top = math.degrees(window_top_for_spin(box, choose_grip_axis(box, gripper)))
        rows = [r for r in read_results(results / run.name / "results.csv") if r.planner == "auto"]
        planned = [r for r in rows if r.solved]
        ups = sum(r.sim_success == "true" for r in rows)
        lo, hi = wilson_interval(ups, len(rows))
        ramp, current = _release_ramp(read_run_info(results / run.name))
        lines.append(
            f"| `{name}` ({box.describe()}) | {run.flip or 'quarter'} | [{run.name}](#{_anchor(run.title)}) | "
            f"{top:.1f} deg | "
            f"{len(planned)}/{len(rows)} | **{ups}/{len(rows)}** | {100 * lo:.1f}-{100 * hi:.1f} % | "
            f"{np.median([r.release_spin for r in planned]):.2f} | {np.median([r.plan_time_s for r in planned]):.3f} | "
            f"{np.median([r.plan_time_s + r.duration_s for r in planned]):.2f} | "
            f"{ramp * 1e3:.0f} ms{'' if current else ' (an older run)'} |")
    return lines + ["", "Written from each run's results.csv and run.json; why the objects that fall short do: "
                    f"[objects.md](../objects.md). The cell now relaxes the grip over {today * 1e3:.0f} ms; a row "
                    "marked as an older run was measured with the earlier 5 ms (`docs/simulation.md`, "
                    '"Why 80 ms, not 5").', ""]


def _envelope_table(data: dict) -> list[str]:
    """The largest rotation per margin and the named flips' verdicts (``flipopt feasibility --json``)."""
    lines = ["| margin of the limits | largest rotation [rad] | spin [rad/s] | flight [s] | impact [m/s] | binding |",
             "|---|---|---|---|---|---|"]
    for m in data["margins"]:
        lines.append(f"| {m['margin']:.2f} | {m['largest_rotation_rad']:.3f} | {m['spin_rad_s']:.2f} | "
                     f"{m['flight_s']:.3f} | {m['impact_speed_m_s']:.2f} | {', '.join(m['binding'])} |")
    lines += ["", f"Named flips at the planning margin ({data['planning_margin']:.2f} of the limits):", "",
              "| flip | rotation in the air [rad] | at least [rad] | feasible | spin [rad/s] | impact [m/s] |",
              "|---|---|---|---|---|---|"]
    for name, f in data["flips"].items():
        spin = f"{f['spin_rad_s']:.2f}" if f["feasible"] else "-"
        impact = f"{f['impact_speed_m_s']:.2f}" if f["feasible"] else "-"
        lines.append(f"| {name} | {f['rotation_rad']:.3f} | {f['least_rotation_rad']:.3f} | "
                     f"{'yes' if f['feasible'] else 'no'} | {spin} | {impact} |")
    return lines + [""]


def _paper_table(rows: list[BenchRow], problems: ProblemSet) -> list[str]:
    """The paper's Table I with the paper's outcome and ours per planner."""
    paper = _paper_outcomes(problems)
    planners = list(dict.fromkeys(r.planner for r in rows))
    by = {(r.planner, r.problem_id): r for r in rows}
    lines = ["", "### Table I, pose by pose", "",
             "| pose | x [m] | y [m] | yaw [rad] | paper | " + " | ".join(planners) + " |",
             "|---" * (5 + len(planners)) + "|"]
    for pid, pose in problems.poses:
        cells = []
        for name in planners:
            r = by.get((name, pid))
            if r is None or not r.solved:
                cells.append("not planned")
            else:
                cells.append(("upright" if r.sim_success == "true" else f"fell ({r.final_tilt_deg} deg)")
                             if r.sim_success else "planned")
        outcome = {True: "success", False: "fail", None: "?"}[paper.get(pid)]
        lines.append(f"| {pid} | {pose.x:g} | {pose.y:g} | {pose.yaw:g} | {outcome} | " + " | ".join(cells) + " |")
    ups = sum(v is True for v in paper.values())
    lines += ["", f"The paper: {ups}/{len(paper)} ({100 * ups / len(paper):.0f} %).", ""]
    return lines


def _paper_outcomes(problems: ProblemSet) -> dict[str, bool | None]:
    """``paper_success`` per pose id, as the problem file records it."""
    return {pid: problems.paper_success.get(pid) for pid, _ in problems.poses}


def _body(markdown: str) -> list[str]:
    """A summary's lines without its title and its machine line (the page says both once)."""
    lines = markdown.splitlines()
    return [line for line in lines[1:] if not line.startswith("Machine: ")]


def _demote(lines: list[str]) -> list[str]:
    return ["#" + line if line.startswith("#") else line for line in lines]


def _anchor(title: str) -> str:
    keep = "".join(c for c in title.lower() if c.isalnum() or c in " -")
    return keep.replace(" ", "-")


def _relative(path: Path, start: Path) -> str:
    import os

    return os.path.relpath(Path(path).resolve(), Path(start).resolve())
