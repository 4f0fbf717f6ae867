"""The first plan in a fresh process: what one ``flipopt flip`` pays, measured beside a benchmark.

The benchmark's own plan times are those of a warm planner (each worker plans a planner's first task
once untimed, :mod:`flipopt.bench.tasks`). :func:`measure_first_plan` measures the other figure: a new
Python process (the same interpreter and environment as this one, so the same ``PYTHONPATH`` and
release-target store, :mod:`flipopt.release.store`) that imports flipopt's planning path, builds the
planner and plans one task, as ``flipopt flip`` does: it starts reading what the planner reads from disk
before building it (:func:`flipopt.planning.read_ahead`). The child runs :data:`CHILD_CODE` (``python
-c``), which imports only what ``flipopt flip`` imports to plan, not the benchmark; this process times it
from start to exit.
"""

from __future__ import annotations

import json
import math
import subprocess
import sys
import time
from dataclasses import asdict, dataclass
from typing import TYPE_CHECKING

from flipopt.bench.tasks import series_label
from flipopt.errors import FlipoptError
from flipopt.planning import shared_robot

if TYPE_CHECKING:
    from flipopt.bench.tasks import BenchTask

FIRST_PLAN_TIMEOUT_S = 900.0
"""Longest a first-plan process may run [s] (an empty store solves the release target: tens of seconds)."""

CHILD_CODE = """
import json, sys, time
started = time.perf_counter()
from flipopt.box import Box, BoxPose
from flipopt.errors import FlipoptError
from flipopt.problem import PlanRequest
from flipopt.planning import read_ahead, shared_planner
from flipopt.physics import FlipSpec
spec = json.loads(sys.argv[1])
request = PlanRequest(box=Box(**spec["box"]), box_pose=BoxPose(*spec["pose"]), flip=FlipSpec(spec["turn"], spec["aim"]),
                      table_height=spec["table_height"])
read_ahead(spec["planner"], request)
planner = shared_planner(spec["planner"], spec["robot"])
loaded = time.perf_counter()
out = {"load_s": loaded - started, "solved": False, "error": "", "plan_s": float("nan"), "setup_s": float("nan")}
try:
    plan = planner.plan(request)
    out.update(solved=True, plan_s=plan.diagnostics.plan_time_s, setup_s=plan.diagnostics.setup_s)
except FlipoptError as exc:
    out["error"] = f"{type(exc).__name__}: {exc}"
out["in_process_s"] = time.perf_counter() - started
print(json.dumps(out))
"""
"""What the fresh process runs: the planning path's imports, the planner, one plan; JSON on stdout."""


@dataclass(frozen=True)
class FirstPlan:
    """One planner's first plan in a fresh process.

    Attributes:
        planner: the planner's name; problem_id: the pose planned (the set's first).
        process_s: the whole process, start to exit, as this process timed it (interpreter start,
            imports, the planner's models, the plan, the contract check, exit) [s].
        load_s: in it, importing the planning path and building the planner (imports and models) [s].
        plan_s: the plan's ``plan_time_s`` (what ``flipopt flip`` prints as "planned in") [s]; NaN if
            it failed.
        setup_s: of ``plan_s``, the one-off work kept for later plans (the release target, ``opt``'s
            programme) [s]; NaN if it failed.
        solved: the plan passed the contract; error: why not ("" if it did).
    """

    planner: str
    problem_id: str
    process_s: float
    load_s: float
    plan_s: float
    setup_s: float
    solved: bool
    error: str = ""

    def as_dict(self) -> dict:
        """The fields, NaN as None (JSON has no NaN)."""
        return {k: (None if isinstance(v, float) and math.isnan(v) else v) for k, v in asdict(self).items()}

    @classmethod
    def from_dict(cls, data: dict) -> FirstPlan:
        """The inverse of :meth:`as_dict` (``run.json``'s ``first_plan`` entries)."""
        def seconds(key: str) -> float:
            return math.nan if data.get(key) is None else float(data[key])

        return cls(str(data["planner"]), str(data["problem_id"]), seconds("process_s"), seconds("load_s"),
                   seconds("plan_s"), seconds("setup_s"), bool(data["solved"]), str(data.get("error", "")))


def measure_first_plan(task: BenchTask, timeout_s: float = FIRST_PLAN_TIMEOUT_S) -> FirstPlan:
    """Plan ``task`` (its pose, box, flip and planner; planning only) as the first plan of a fresh process.

    Raises:
        FlipoptError: the process did not end with its JSON line (it crashed or timed out); the message
            carries the end of its stderr.
    """
    spec = {"planner": task.planner, "robot": task.robot, "pose": [task.pose.x, task.pose.y, task.pose.yaw],
            "turn": task.turn, "aim": task.aim, "table_height": task.table_height,
            "box": {"size": list(task.box.size), "mass": task.box.mass, "friction": task.box.friction,
                    "restitution": task.box.restitution, "shape": task.box.shape,
                    "com_offset": list(task.box.com_offset)}}
    started = time.perf_counter()
    try:
        done = subprocess.run([sys.executable, "-c", CHILD_CODE, json.dumps(spec)], capture_output=True, text=True,
                              timeout=timeout_s, check=False)
    except subprocess.TimeoutExpired as exc:
        raise FlipoptError(f"the first-plan process for {task.planner} ran over {timeout_s:.0f} s") from exc
    process_s = time.perf_counter() - started
    lines = done.stdout.strip().splitlines()
    try:
        out = json.loads(lines[-1])
    except (IndexError, json.JSONDecodeError):
        raise FlipoptError(f"the first-plan process for {task.planner} ended with status {done.returncode} and no "
                           f"result: {done.stderr.strip()[-500:]}") from None
    return FirstPlan(task.planner, task.problem_id, process_s, out["load_s"], out["plan_s"], out["setup_s"],
                     out["solved"], out["error"])


def first_plans(tasks: list[BenchTask]) -> dict[str, FirstPlan]:
    """Per planner (and robot), the first plan of its first task in ``tasks`` in a fresh process, one
    after another; keyed by the planner's name, or where the tasks hold several robots by
    :func:`flipopt.bench.tasks.series_label` (``"ik (panda)"``)."""
    from dataclasses import replace

    several = len({task.robot for task in tasks}) > 1
    firsts: dict[str, BenchTask] = {}
    for task in tasks:
        firsts.setdefault(series_label(task.planner, shared_robot(task.robot).name, several), task)
    return {name: measure_first_plan(replace(task, simulate=False)) for name, task in firsts.items()}
