"""One unit of benchmark work: a pose planned (and optionally perceived, simulated and judged) by one
planner, under an optional :class:`Perturbation`.

A :class:`BenchTask` is a plain picklable value and :func:`run_task` a pure function of it: the same
task gives the same row in any process and in any order (only the wall-time column differs), which
is what lets the executors (:mod:`flipopt.bench.executors`) spread tasks over processes or machines.
Each process keeps its robot model and planners between tasks; a planner plans its first task once
untimed before the timed run, so that building its programmes is not counted against a pose. Each
simulated task builds its own PyBullet cell (about 26 ms): PyBullet carries state over from one flip
to the next in a reused world, which made edge landings differ between runs.
"""

from __future__ import annotations

import math
import time
import zlib
from dataclasses import dataclass, field, replace
from typing import TYPE_CHECKING

from flipopt.box import Box, BoxPose
from flipopt.errors import FlipoptError, InvalidValueError, UnknownNameError
from flipopt.physics import FlipSpec
from flipopt.planning import shared_planner, shared_robot
from flipopt.problem import PlanRequest
from flipopt.robot.model import DEFAULT_ROBOT
from flipopt.run import run_flip
from flipopt.sim.executor import ExecutionConfig
from flipopt.sim.mujoco_landing import judge_landing
from flipopt.sim.scene import SimConfig
from flipopt.sim.tracking import TRACKING_NAMES, TrackingModel
from flipopt.tolerance import with_tolerance

if TYPE_CHECKING:
    from flipopt.physics import BoxState
    from flipopt.planners.base import FlipPlan
    from flipopt.run import FlipRun

ENGINES = ("pybullet", "mujoco", "both")
"""Who judges a simulated flip's landing: PyBullet's cell (which always plays the arm to the release),
MuJoCo from the box state PyBullet measured when the fingers let go (:mod:`flipopt.sim.mujoco_landing`),
or both."""

DEFAULT_NOISE_SIGMA_M = 0.001
"""Depth noise of the overhead camera in benchmark runs with perception [m] (1 mm)."""


@dataclass(frozen=True)
class Perturbation:
    """What a simulated flip meets that its plan does not assume (the robustness study varies these).

    Attributes:
        noise_sigma_m: depth noise of the overhead camera [m] (with perception in the loop).
        grasp_offset_m: the plan grips the box this far off centre along its long edge [m].
        friction: the box's friction coefficient in the cell [-] (pads and table); None: the box's own.
        release_delay_s: the fingers open this long after the planned release [s] (negative: before
            it, an early release), in (-0.1, 0.1).
        mass_kg: the box's mass in the cell [kg]; None: the box's own.
        release_jitter_s: half-width of a uniform random release delay added per pose [s], in
            [0, 0.05): the flip of pose ``p`` opens ``release_jitter_s * u(p)`` late, ``u(p)`` in [-1, 1]
            drawn from a stable hash of the pose id (:meth:`BenchTask.release_jitter_s`), so the same
            pose meets the same fraction of the jitter at every level and in every process.
        tracking: how the arm follows the plan: ``"ideal"`` or ``"lag"`` (:mod:`flipopt.sim.tracking`).
        com_offset_m: the box's centre of mass in the cell, from its centre, box frame [m]
            (:attr:`flipopt.box.Box.com_offset`); None: the box's own.
    """

    noise_sigma_m: float = DEFAULT_NOISE_SIGMA_M
    grasp_offset_m: float = 0.0
    friction: float | None = None
    release_delay_s: float = 0.0
    mass_kg: float | None = None
    release_jitter_s: float = 0.0
    tracking: str = "ideal"
    com_offset_m: tuple[float, float, float] | None = None

    def __post_init__(self) -> None:
        if not 0 <= self.noise_sigma_m < 0.05:
            raise InvalidValueError(f"Perturbation.noise_sigma_m must lie in [0, 0.05) m, got {self.noise_sigma_m}")
        if not abs(self.grasp_offset_m) < 0.1:
            raise InvalidValueError(f"Perturbation.grasp_offset_m must be under 0.1 m, got {self.grasp_offset_m}")
        if not -0.1 < self.release_delay_s < 0.1:
            raise InvalidValueError(f"Perturbation.release_delay_s must lie in (-0.1, 0.1) s (negative: an early "
                                    f"release), got {self.release_delay_s}")
        if not 0 <= self.release_jitter_s < 0.05:
            raise InvalidValueError(f"Perturbation.release_jitter_s must lie in [0, 0.05) s, got "
                                    f"{self.release_jitter_s}")
        if abs(self.release_delay_s) + self.release_jitter_s >= 0.1:
            raise InvalidValueError(f"Perturbation: |release_delay_s| + release_jitter_s must stay under 0.1 s, got "
                                    f"{self.release_delay_s} and {self.release_jitter_s}")
        if self.tracking not in TRACKING_NAMES:
            raise UnknownNameError("tracking model", self.tracking, TRACKING_NAMES)

    def sim_box(self, box: Box) -> Box:
        """The box as it is in the cell: ``box`` with this friction, mass and centre of mass."""
        return replace(box, friction=box.friction if self.friction is None else self.friction,
                       mass=box.mass if self.mass_kg is None else self.mass_kg,
                       com_offset=box.com_offset if self.com_offset_m is None else self.com_offset_m)


@dataclass(frozen=True)
class BenchTask:
    """One pose for one planner.

    Attributes:
        problem_id: the pose's id in its problem set; planner: the planner's registered name.
        pose: where the box lies (world x, y [m], yaw [rad]); box: the box planned for.
        turn, aim: the flip asked for (:class:`flipopt.physics.FlipSpec`); table_height: [m].
        simulate: also execute the plan in the PyBullet cell and judge it.
        perceive: with ``simulate``, plan for the pose the overhead camera estimates (else the truth).
        perturbation: what the cell differs in from the plan (with ``simulate``).
        engine: with ``simulate``, which engine judges the landing (:data:`ENGINES`).
        land_at: a flip to a place: where the box must come to rest, world x, y [m]; None: no target.
        robot: the robot that plans and flies: a description's name in ``robots/`` or the absolute path of
            a ``robot.toml`` (a worker process loads it by this: :func:`flipopt.planning.shared_robot`).
    """

    problem_id: str
    planner: str
    pose: BoxPose
    box: Box = field(default_factory=Box)
    turn: str | float = "quarter"
    aim: float | None = None
    table_height: float = 0.0
    simulate: bool = False
    perceive: bool = True
    perturbation: Perturbation = field(default_factory=Perturbation)
    engine: str = "pybullet"
    land_at: tuple[float, float] | None = None
    robot: str = DEFAULT_ROBOT

    def __post_init__(self) -> None:
        if self.engine not in ENGINES:
            raise InvalidValueError(f"BenchTask.engine must be one of {', '.join(ENGINES)}, got {self.engine!r}")

    def flip_spec(self) -> FlipSpec:
        """The flip asked for, as a :class:`flipopt.physics.FlipSpec`."""
        return FlipSpec(self.turn, self.aim)

    @property
    def seed(self) -> int:
        """The depth-noise seed: a stable hash of the pose id (the same in every process and run)."""
        return zlib.crc32(self.problem_id.encode())

    def release_jitter_s(self) -> float:
        """This pose's share of the perturbation's release jitter [s]: ``release_jitter_s * u`` with
        ``u`` uniform in [-1, 1] from a generator seeded by a stable hash of ``"release-jitter:" + pose id``
        (independent of the depth-noise seed)."""
        import numpy as np

        u = np.random.default_rng(zlib.crc32(f"release-jitter:{self.problem_id}".encode())).uniform(-1.0, 1.0)
        return self.perturbation.release_jitter_s * float(u)


@dataclass(frozen=True)
class BenchRow:
    """One pose planned by one planner (SI units; ratios to the published limits).

    ``sim_success`` is PyBullet's verdict, ``"true"``/``"false"`` for simulated runs and ``""``
    otherwise (or with the ``mujoco`` engine alone); ``final_tilt_deg`` the box's final tilt from upright
    in PyBullet [deg] ("" when not judged there). ``mujoco_success``: MuJoCo's verdict on the landing
    from the box state PyBullet measured when the fingers let go ("false" if the box never left them);
    ``mujoco_ideal_success``: MuJoCo's verdict from the plan's ideal release state; both "" when MuJoCo
    did not run. ``tolerance_*``: the plan's predicted tolerances (:mod:`flipopt.tolerance`: release
    late and early [ms], grasp offset [mm], spin either way [%]), computed after the plan is timed.
    ``target_x``, ``target_y``: a flip to a place's target [m] (nan without one); ``landing_error_m``: the
    distance from it to where the box's centre came to rest in PyBullet's cell [m] (nan where not
    simulated or without a target). ``robot``: the name of the robot that planned (and flew) it ("" in
    results files written before the column).
    """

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
    mujoco_success: str = ""
    mujoco_ideal_success: str = ""
    tolerance_late_ms: float = math.nan
    tolerance_early_ms: float = math.nan
    tolerance_offset_mm: float = math.nan
    tolerance_spin_pct: float = math.nan
    target_x: float = math.nan
    target_y: float = math.nan
    landing_error_m: float = math.nan
    robot: str = ""

    def outcome(self) -> tuple:
        """Every field but the wall time: what must agree between runs of the same task (nan as None, so that
        two not-applicable cells compare equal)."""
        return tuple(None if isinstance(v, float) and math.isnan(v) else v
                     for k, v in self.__dict__.items() if k != "plan_time_s")


def series_label(planner: str, robot: str, several: bool) -> str:
    """How a planner's results are named where several robots ran (``"ik (panda)"``); its name alone
    where one did."""
    return f"{planner} ({robot})" if several else planner


_warmed: set[tuple[str, str]] = set()


def run_task(task: BenchTask) -> BenchRow:
    """Plan ``task`` (and with ``task.simulate``, perceive, execute and judge it); a FlipoptError
    becomes an unsolved row carrying the error's type and message."""
    planner = shared_planner(task.planner, task.robot)
    request = PlanRequest(box=task.box, box_pose=task.pose, flip=task.flip_spec(),
                          table_height=task.table_height, land_at=task.land_at)
    if (task.planner, task.robot) not in _warmed:
        _warmed.add((task.planner, task.robot))
        try:
            planner.plan(request)
        except FlipoptError:
            pass
    if task.simulate:
        return _simulated_row(task)
    started = time.perf_counter()
    try:
        plan = planner.plan(request)
    except FlipoptError as exc:
        return _failed_row(task, exc, time.perf_counter() - started)
    return _row(task, plan, time.perf_counter() - started)


def _failed_row(task: BenchTask, exc: FlipoptError, plan_time_s: float) -> BenchRow:
    tx, ty = task.land_at or (math.nan, math.nan)
    return BenchRow(task.problem_id, task.planner, False, f"{type(exc).__name__}: {exc}", plan_time_s,
                    target_x=tx, target_y=ty, robot=shared_robot(task.robot).name)


def _row(task: BenchTask, plan: FlipPlan, plan_time_s: float, landing_error_m: float = math.nan, **sim: str
         ) -> BenchRow:
    res = plan.diagnostics.residuals
    tx, ty = task.land_at or (math.nan, math.nan)
    robot = shared_planner(task.planner, task.robot).robot
    tolerance = with_tolerance(robot, plan).predicted_landing.tolerance
    assert tolerance is not None  # with_tolerance fills it
    return BenchRow(task.problem_id, task.planner, True, "", plan_time_s, plan.trajectory.duration,
                    res["max_velocity_ratio"], res["max_acceleration_ratio"], plan.spin,
                    plan.predicted_landing.tilt_deg, **sim, tolerance_late_ms=tolerance.late_ms,
                    tolerance_early_ms=tolerance.early_ms, tolerance_offset_mm=tolerance.offset_mm,
                    tolerance_spin_pct=tolerance.spin_pct, landing_error_m=landing_error_m, target_x=tx, target_y=ty,
                    robot=robot.name)


def _simulated_row(task: BenchTask) -> BenchRow:
    p = task.perturbation
    sim_box = p.sim_box(task.box)
    started = time.perf_counter()
    try:
        run = run_flip(task.pose, box=task.box, planner=task.planner, robot=task.robot, flip=task.flip_spec(),
                       perceive=task.perceive, noise_sigma=p.noise_sigma_m if task.perceive else 0.0,
                       seed=task.seed, table_height=task.table_height,
                       sim_box=sim_box, grasp_offset_m=p.grasp_offset_m, land_at=task.land_at,
                       execution_config=ExecutionConfig(release_delay_s=p.release_delay_s + task.release_jitter_s(),
                                                        tracking=TrackingModel.named(p.tracking)))
    except FlipoptError as exc:
        return _failed_row(task, exc, time.perf_counter() - started)
    cells: dict[str, str] = {}
    if task.engine != "mujoco":
        cells.update(sim_success=str(run.success).lower(), final_tilt_deg=f"{run.verdict.final_tilt_deg:.2f}")
    if task.engine != "pybullet":
        cells.update(_mujoco_cells(task, run, sim_box))
    error = run.landing_error_m if task.engine != "mujoco" else math.nan
    return _row(task, run.plan, run.timings["planning_s"], error, **cells)


def _mujoco_cells(task: BenchTask, run: FlipRun, sim_box: Box) -> dict[str, str]:
    """MuJoCo's verdicts on the landing from PyBullet's measured release and from the plan's ideal one,
    judged when PyBullet's cell judges (``settle_s`` after the planned release)."""
    plan, ex = run.plan, run.execution
    def upright(state: BoxState, start_time_s: float) -> bool:
        return judge_landing(sim_box, state, window_top_deg=math.degrees(plan.landing.window_top),
                             table_height=task.table_height,
                             table_friction=SimConfig().table_friction,
                             start_time_s=start_time_s, release_time_s=plan.release_time).upright

    measured = False if ex.release_state is None else upright(ex.release_state, ex.separation_time)
    ideal = upright(plan.box_state, plan.release_time)
    return {"mujoco_success": str(measured).lower(), "mujoco_ideal_success": str(ideal).lower()}
