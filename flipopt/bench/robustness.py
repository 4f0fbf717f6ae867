"""The robustness study: simulated success when the cell differs from what the plan assumes.

One factor at a time is moved away from the nominal cell (1 mm depth noise, the box gripped at its
centre, friction 0.8, the release on time and without jitter, 0.2 kg, the arm tracking the plan
ideally), over the first poses of a problem set and every
planner asked for; every other factor stays nominal. The planners are never told: they plan for the
nominal box at the pose perception reports. Each flip is one :class:`~flipopt.bench.tasks.BenchTask`,
so the study runs on any executor with the same results.

Outputs: ``robustness.csv`` (the benchmark's columns plus ``factor`` and ``level``),
``robustness.md`` (success per factor, level and planner with Wilson 95 % intervals) and
``sensitivity.png`` (success against each factor's level, one panel per factor).
"""

from __future__ import annotations

import csv
from dataclasses import asdict, dataclass, replace
from pathlib import Path

import numpy as np

from flipopt.bench import bench_tasks, check_planners, first_poses
from flipopt.bench.executors import Executor, Progress, make_executor
from flipopt.bench.plots import _pyplot
from flipopt.bench.summary import (
    RESULT_COLUMNS,
    check_header,
    format_cell,
    machine_summary,
    row_from_record,
    wilson_interval,
)
from flipopt.bench.tasks import BenchRow, Perturbation
from flipopt.box import Box
from flipopt.errors import ResultsFileError
from flipopt.scenario import ProblemSet


@dataclass(frozen=True)
class Factor:
    """One thing that goes wrong on a real cell, and the levels it is studied at.

    Attributes:
        name: what it is, for tables and plots; field: the :class:`Perturbation` field it sets.
        unit: the unit ``levels`` are shown in; scale: shown value = level * scale (a negative scale
            shows e.g. an early release, a negative delay, as a positive number of ms).
        levels: the values studied, in the field's SI unit (one of them the nominal cell's).
        choices: for a field that takes names: level ``k`` (0.0, 1.0, ...) sets ``choices[k]``.
    """

    name: str
    field: str
    unit: str
    scale: float
    levels: tuple[float, ...]
    choices: tuple[str, ...] = ()

    def shown(self, level: float) -> str:
        """A level in the factor's display unit (or its choice's name)."""
        if self.choices:
            return self.choices[int(level)]
        return f"{level * self.scale + 0.0:g}"  # + 0.0: no "-0"

    def value(self, level: float) -> float | str:
        """What ``level`` sets the :class:`Perturbation` field to."""
        return self.choices[int(level)] if self.choices else level


FACTORS = (
    Factor("perception noise", "noise_sigma_m", "mm depth sigma", 1e3, (0.0, 0.001, 0.002, 0.004, 0.008)),
    Factor("grasp offset", "grasp_offset_m", "mm along the long edge", 1e3, (0.0, 0.005, 0.01, 0.02)),
    Factor("friction", "friction", "coefficient, pads and table", 1.0, (0.4, 0.6, 0.8, 1.0)),
    Factor("late release", "release_delay_s", "ms", 1e3, (0.0, 0.002, 0.005, 0.01)),
    Factor("box mass", "mass_kg", "kg", 1.0, (0.1, 0.2, 0.3, 0.4)),
    Factor("early release", "release_delay_s", "ms", -1e3, (0.0, -0.002, -0.005, -0.01)),
    Factor("release jitter", "release_jitter_s", "ms, uniform +-", 1e3, (0.0, 0.002, 0.005, 0.01)),
    Factor("tracking lag", "tracking", "tracking model", 1.0, (0.0, 1.0), choices=("ideal", "lag")),
)
"""The study's factors; the nominal level of each is the default :class:`Perturbation`'s (friction
and mass: the box's own, 0.8 and 0.2 kg). Release jitter: each pose's flip opens a seeded fraction of
+-N ms late (:meth:`flipopt.bench.tasks.BenchTask.release_jitter_s`); tracking lag: the ``lag`` model
of the iiwa's joint control (:mod:`flipopt.sim.tracking`)."""


@dataclass(frozen=True)
class StudyRow:
    """One simulated flip of the study: the factor and level it ran at, and its benchmark row."""

    factor: str
    level: float
    row: BenchRow


def conditions() -> list[tuple[Factor, float, Perturbation]]:
    """Every (factor, level) of :data:`FACTORS` with the perturbation that realises it."""
    nominal = Perturbation()
    out = []
    for factor in FACTORS:
        for level in factor.levels:
            setting: dict = {factor.field: factor.value(level)}
            out.append((factor, level, replace(nominal, **setting)))
    return out


def run_study(problems: ProblemSet, planner_names: list[str], n_poses: int = 20, *,
              executor: Executor | None = None, progress: Progress | None = None,
              robot: str | None = None) -> list[StudyRow]:
    """Every factor and level of :data:`FACTORS` over the first ``n_poses`` poses with every planner,
    perception in the loop, on ``robot`` (a description's name or absolute path; None: flipopt's
    iiwa 14 + WSG-50). A perturbation equal to the nominal cell (e.g. friction 0.8 for a box of
    friction 0.8) is flown once and reported under every factor it belongs to."""
    check_planners(planner_names)
    base = problems.base
    subset = first_poses(problems, n_poses)
    poses = subset.poses
    studied = conditions()
    unique: dict[Perturbation, int] = {}
    for _, _, p in studied:
        unique.setdefault(_canonical(p, base.box), len(unique))
    tasks = [task for p in unique for task in bench_tasks(subset, planner_names, simulate=True, perturbation=p,
                                                                    robots=None if robot is None else [robot])]
    rows = (executor or make_executor()).run(tasks, progress)
    per_condition = len(planner_names) * len(poses)
    out = []
    for factor, level, p in studied:
        k = unique[_canonical(p, base.box)]
        out += [StudyRow(factor.name, level, r) for r in rows[k * per_condition:(k + 1) * per_condition]]
    return out


def _canonical(p: Perturbation, box: Box) -> Perturbation:
    """``p`` with friction and mass written out, so that 'the box's own' and its value are one condition."""
    return replace(p, friction=p.sim_box(box).friction, mass_kg=p.sim_box(box).mass)


def write_study(rows: list[StudyRow], path: Path) -> Path:
    """``robustness.csv``: factor, level, then the benchmark's columns."""
    path.parent.mkdir(parents=True, exist_ok=True)
    with path.open("w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=("factor", "level") + RESULT_COLUMNS)
        writer.writeheader()
        for r in rows:
            writer.writerow({"factor": r.factor, "level": repr(r.level),
                             **{k: format_cell(v) for k, v in asdict(r.row).items()}})
    return path


def read_study(path: Path) -> list[StudyRow]:
    """The rows of a ``robustness.csv`` written by :func:`write_study`."""
    with Path(path).open(newline="") as f:
        reader = csv.DictReader(f)
        check_header(reader.fieldnames, path, ("factor", "level"))
        try:
            return [StudyRow(r["factor"], float(r["level"]), row_from_record(r)) for r in reader]
        except ValueError as exc:
            raise ResultsFileError(f"{path}:{reader.line_num}: {exc}") from exc


def success_table(rows: list[StudyRow]) -> dict[tuple[str, float, str], tuple[int, int]]:
    """(factor, level, planner) -> (upright, flown)."""
    table: dict[tuple[str, float, str], list[int]] = {}
    for r in rows:
        cell = table.setdefault((r.factor, r.level, r.row.planner), [0, 0])
        cell[0] += r.row.sim_success == "true"
        cell[1] += 1
    return {k: (v[0], v[1]) for k, v in table.items()}


def summarise_study(rows: list[StudyRow], problems: ProblemSet, n_poses: int, run_info: str = "") -> str:
    """``robustness.md``'s text: per factor, success of each planner at each level."""
    table = success_table(rows)
    planners = list(dict.fromkeys(r.row.planner for r in rows))
    box = problems.base.box
    lines = [f"# Robustness: {problems.name}, first {n_poses} poses, perception in the loop", "",
             f"One factor at a time moves from the nominal cell (1 mm depth noise, centred grasp, friction "
             f"{box.friction:g}, release on time without jitter, {box.mass:g} kg, ideal tracking); the planners plan "
             "for the nominal box. Upright / flown, and the Wilson 95 % interval.", ""]
    for factor in FACTORS:
        unit = f"{factor.unit} (planned for {box.mass:g})" if factor.field == "mass_kg" else factor.unit
        lines += [f"## {factor.name} [{unit}]", "",
                  "| level | " + " | ".join(planners) + " |", "|---" * (len(planners) + 1) + "|"]
        for level in factor.levels:
            cells = []
            for name in planners:
                ups, n = table.get((factor.name, level, name), (0, 0))
                lo, hi = wilson_interval(ups, n)
                cells.append(f"{ups}/{n} ({100 * lo:.0f}-{100 * hi:.0f} %)")
            lines.append(f"| {factor.shown(level)} | " + " | ".join(cells) + " |")
        lines.append("")
    spins = {name: np.median([r.row.release_spin for r in rows if r.row.planner == name and r.row.solved])
             for name in planners}
    lines += ["Median spin at release [rad/s]: " + ", ".join(f"{n} {s:.3f}" for n, s in spins.items()), "",
              f"Machine: {machine_summary()}", ""] + ([run_info, ""] if run_info else [])
    return "\n".join(lines)


def plot_sensitivity(rows: list[StudyRow], path: Path) -> Path:
    """Success rate against each factor's level, one panel per factor, a line per planner with its
    Wilson 95 % interval."""
    plt = _pyplot()
    table = success_table(rows)
    planners = list(dict.fromkeys(r.row.planner for r in rows))
    columns = 4
    n_rows = -(-len(FACTORS) // columns)
    fig, grid = plt.subplots(n_rows, columns, figsize=(3.3 * columns, 3.4 * n_rows), sharey=True, squeeze=False)
    axes = grid.ravel()
    for ax in axes[len(FACTORS):]:
        ax.set_visible(False)
    for ax, factor in zip(axes, FACTORS, strict=False):
        x = np.array(factor.levels) * (1.0 if factor.choices else factor.scale)
        for k, name in enumerate(planners):
            counts = [table.get((factor.name, level, name), (0, 0)) for level in factor.levels]
            rate = np.array([100 * u / n if n else np.nan for u, n in counts])
            bounds = np.array([wilson_interval(u, n) for u, n in counts]) * 100
            style = ("o-", "s--", "^:", "d-.")[k % 4]  # distinct styles: equal rates overlap
            line, = ax.plot(x, rate, style, label=name, markersize=7 - 1.5 * (k % 4), alpha=0.9)
            ax.fill_between(x, bounds[:, 0], bounds[:, 1], color=line.get_color(), alpha=0.12)
        if factor.choices:
            ax.set_xticks(x, [factor.shown(level) for level in factor.levels])
        ax.set_title(factor.name, fontsize=9)
        ax.set_xlabel(factor.unit, fontsize=8)
        ax.set_ylim(0, 102)
        ax.grid(alpha=0.3)
    for row in grid:
        row[0].set_ylabel("upright [%]")
    axes[len(FACTORS) - 1].legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
