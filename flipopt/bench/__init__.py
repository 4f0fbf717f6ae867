"""The planner-comparison benchmark: every pose of a problem set with every planner.

:func:`run_benchmark` builds one :class:`~flipopt.bench.tasks.BenchTask` per pose and planner and
hands them to an executor (:mod:`flipopt.bench.executors`: serial, a local process pool, or Dask);
:mod:`flipopt.bench.summary` writes ``results.csv`` and ``summary.md``, :mod:`flipopt.bench.plots`
the figures, :mod:`flipopt.bench.robustness` the Monte Carlo study, and :mod:`flipopt.bench.report`
the results page in ``docs/``.

Planning times are wall times of ``Planner.plan`` (IK, programme solve and the contract check) in the
process that ran the task; each process plans a planner's first task once untimed, so that building
its programmes (done once per box and flip) is not counted against a pose.
"""

from __future__ import annotations

from collections.abc import Sequence

from flipopt.bench.executors import Executor, Progress, make_executor
from flipopt.bench.summary import RESULT_COLUMNS, read_results, summarise, wilson_interval, write_results
from flipopt.bench.tasks import BenchRow, BenchTask, Perturbation
from flipopt.errors import InvalidValueError
from flipopt.planners.registry import get_planner
from flipopt.robot.model import DEFAULT_ROBOT
from flipopt.scenario import ProblemSet

__all__ = ["RESULT_COLUMNS", "BenchRow", "BenchTask", "Perturbation", "bench_tasks", "check_planners", "first_poses",
           "make_executor",
           "read_results", "run_benchmark", "summarise", "wilson_interval", "write_results"]


def bench_tasks(problems: ProblemSet, planner_names: list[str], *, simulate: bool = False, perceive: bool = True,
                perturbation: Perturbation | None = None, engine: str = "pybullet",
                robots: Sequence[str] | None = None) -> list[BenchTask]:
    """One task per robot, planner and pose: robot by robot (``robots``: names in ``robots/`` or absolute
    paths of descriptions; None: flipopt's iiwa 14 + WSG-50), planner by planner, in the set's pose
    order; ``engine`` judges simulated landings (``flipopt.bench.tasks.ENGINES``)."""
    base = problems.base
    extra: dict = {} if perturbation is None else {"perturbation": perturbation}
    if engine != "pybullet":
        extra["engine"] = engine
    return [BenchTask(pose_id, name, pose, base.box, base.turn, base.aim, base.table_height, simulate, perceive,
                      land_at=problems.land_at.get(pose_id), robot=robot, **extra)
            for robot in (robots or [DEFAULT_ROBOT]) for name in planner_names for pose_id, pose in problems.poses]


def first_poses(problems: ProblemSet, n: int | None) -> ProblemSet:
    """``problems`` cut to its first ``n`` poses (None: all of them), with the paper's outcomes and the
    targets of those poses only (``flipopt bench --limit``, the robustness study's ``n_poses``).

    Raises:
        InvalidValueError: ``n`` is below 1.
    """
    from dataclasses import replace

    if n is None:
        return problems
    if n < 1:
        raise InvalidValueError(f"the number of poses must be at least 1, got {n}")
    poses = problems.poses[:n]
    kept = {pid for pid, _ in poses}
    return replace(problems, poses=poses, paper_success={k: v for k, v in problems.paper_success.items() if k in kept},
                   land_at={k: v for k, v in problems.land_at.items() if k in kept})


def check_planners(planner_names: list[str]) -> None:
    """Fail before any work if a planner does not exist (the error lists those that do) or needs an
    extra that is not installed (the error says how to install it)."""
    if not planner_names:
        raise InvalidValueError("no planner named: give one or more, e.g. --planners opt,ik,ruckig")
    for name in planner_names:
        get_planner(name).check_available()


def run_benchmark(problems: ProblemSet, planner_names: list[str], *, simulate: bool = False, perceive: bool = True,
                  executor: Executor | None = None, progress: Progress | None = None,
                  perturbation: Perturbation | None = None, engine: str = "pybullet",
                  robots: Sequence[str] | None = None) -> list[BenchRow]:
    """Every pose with every planner on every robot (``robots``: names or description paths; None:
    flipopt's iiwa 14 + WSG-50; rows name theirs); with ``simulate``, each flip is also perceived (unless
    ``perceive`` is False), simulated and judged (its landing by ``engine``: pybullet, mujoco or
    both), in a cell that differs from the plan by ``perturbation`` (None: the nominal cell). Rows
    come robot by robot, planner by planner in the set's pose order, whichever executor (default: serial)
    ran them."""
    check_planners(planner_names)
    tasks = bench_tasks(problems, planner_names, simulate=simulate, perceive=perceive, perturbation=perturbation,
                        engine=engine, robots=robots)
    return (executor or make_executor()).run(tasks, progress)
