"""``run_flip``: the whole loop in the simulated cell: perceive, plan, simulate, judge, export.

The arm waits straight up (out of the overhead camera's view of the table) while the camera looks;
the plan then starts from the home posture; the executor plays it with the real limits and the judge
scores the landing. Timings of each stage are recorded, and ``flip.json`` gets ``sim`` and
``timings``.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from flipopt.box import Box, BoxPose
from flipopt.errors import InvalidValueError
from flipopt.grasp import plan_grasp
from flipopt.io.flipfile import write_flip
from flipopt.perception.pipeline import perceive_box
from flipopt.perception.segmentation import SegmentationConfig
from flipopt.placement import as_target, check_target
from flipopt.planning import plan_flip, planner_of
from flipopt.sim.executor import ExecutionConfig, execute
from flipopt.sim.judge import judge
from flipopt.sim.scene import Scene
from flipopt.tolerance import with_tolerance
from flipopt.validation import random_seed

if TYPE_CHECKING:
    from flipopt.perception import BoxEstimate
    from flipopt.physics import FlipSpec
    from flipopt.planners.base import FlipPlan, FlipPlanner
    from flipopt.sim.executor import Execution
    from flipopt.sim.judge import Verdict
    from flipopt.sim.media import FrameRecorder


@dataclass(frozen=True, eq=False)
class FlipRun:
    """One flip, end to end.

    Attributes:
        truth: where the box really lay; estimate: what perception saw (None without perception).
        plan: the :class:`flipopt.planners.base.FlipPlan` (planned for the estimated pose).
        execution: the :class:`flipopt.sim.executor.Execution`; verdict: the judge's
            :class:`flipopt.sim.judge.Verdict`.
        timings: seconds per stage (``perception_s``, ``planning_s``, ``simulation_s``, ``total_s``).
        files: flip.csv and flip.json when written.
    """

    truth: BoxPose
    estimate: BoxEstimate | None
    plan: FlipPlan
    execution: Execution
    verdict: Verdict
    timings: dict[str, float]
    files: tuple[Path, ...] = ()

    @property
    def success(self) -> bool:
        """Whether the box ended upright and at rest."""
        return bool(self.verdict.upright)

    @property
    def landing_error_m(self) -> float:
        """A flip to a place: the distance from the target to where the box's centre came to rest [m]
        (nan without a target)."""
        target = self.plan.request.land_at
        if target is None:
            return math.nan
        return math.hypot(self.verdict.final_xy[0] - target[0], self.verdict.final_xy[1] - target[1])

    def sim_record(self) -> dict[str, Any]:
        """flip.json's ``sim`` section: the verdict, the measured release beside the planned one, tracking."""
        ex, plan = self.execution, self.plan
        rs = ex.release_state
        d = self.verdict.to_dict()
        if self.plan.request.land_at is not None:
            d["land_at"] = list(self.plan.request.land_at)
            d["landing_error_m"] = self.landing_error_m if math.isfinite(self.landing_error_m) else None
        d["tracking_error_rad"] = ex.max_tracking_error_rad
        d["command_error_rad"] = ex.max_command_error_rad
        d["separation_delay_s"] = ex.separation_time - plan.release_time if math.isfinite(ex.separation_time) else None
        if rs is not None:
            d["release_measured"] = {"position": rs.position.tolist(), "velocity": rs.velocity.tolist(),
                                     "angular_velocity": rs.omega_world.tolist()}
            d["spin_error"] = float(np.linalg.norm(rs.omega_world) / plan.spin - 1.0)
        if self.estimate is not None:
            d["perception"] = {"x": self.estimate.x, "y": self.estimate.y, "yaw": self.estimate.yaw,
                               "truth": {"x": self.truth.x, "y": self.truth.y, "yaw": self.truth.yaw}}
        return d

    def summary(self) -> str:
        v, t = self.verdict, self.timings
        return (f"{'UPRIGHT' if v.upright else 'FAILED'}: {v.reason}; first contact {v.first_contact_tilt_deg:.1f} deg "
                f"(planned {self.plan.predicted_landing.tilt_deg:.1f}); {t['total_s']:.2f} s "
                f"(perception {t['perception_s']:.2f}, planning {t['planning_s']:.2f}, "
                f"simulation {t['simulation_s']:.2f})")


def run_flip(box_pose: BoxPose | tuple[float, float, float], *, box: Box | None = None,
             planner: str | FlipPlanner = "auto", flip: FlipSpec | str | float | None = None, perceive: bool = True,
             estimator: str | None = None, noise_sigma: float = 0.0, seed: int = 0, table_height: float = 0.0,
             out_dir: str | Path | None = None, scene: Scene | None = None, recorder: FrameRecorder | None = None,
             sim_box: Box | None = None, grasp_offset_m: float = 0.0, execution_config: ExecutionConfig | None = None,
             land_at: tuple[float, float] | None = None, robot: str | Path | None = None) -> FlipRun:
    """Flip ``box`` lying at ``box_pose`` (x, y [m], yaw [rad]) in the simulated cell.

    Raises:
        InvalidValueError: an unusable ``noise_sigma`` or ``seed``; UnreachableError, GraspError: the
            box cannot be picked where it lies (all three before the cell is built); PlanningError and
            its children from planning.

    Args:
        planner: a planner's name (this process's shared planner of that name, for flipopt's iiwa 14 at the
            origin, or for ``robot``) or a planner object (:class:`flipopt.planners.base.FlipPlanner`): its
            robot, wherever its base stands, is the one the cell holds and flies.
        robot: the robot a planner named by ``planner`` plans for and the cell flies: a description's name
            in ``robots/`` or the path of a ``robot.toml`` (:func:`flipopt.planning.plan_flip`); None:
            flipopt's iiwa 14 + WSG-50 (a planner object brings its own robot).
        perceive: estimate the pose from the overhead depth camera (else plan for the true pose). The
            camera's yaw is known only to a half turn, so a plan from it drops the horizontal part of
            ``box``'s centre-of-mass offset (:meth:`flipopt.box.Box.seen_from_above`; the cell keeps it).
        estimator, noise_sigma, seed: perception's estimator (None: the shape's default), depth noise [m]
            and its seed.
        out_dir: where to write flip.csv and flip.json (with ``sim`` and ``timings``); None: nowhere.
        scene: a :class:`flipopt.sim.scene.Scene` to reuse (it must hold the same box); None: a new one.
        recorder: a :class:`flipopt.sim.media.FrameRecorder` to render frames around the release.
        sim_box: the box in the simulated cell when it differs from ``box``, the one planned for (a
            mass or friction the planner does not know); None: ``box``.
        grasp_offset_m: plan for the box shifted this far [m] along its longest axis, so that the
            gripper takes it off centre (a grasp error the planner does not know); under 0.1 m either way.
        land_at: a flip to a place, world (x, y) [m] (:func:`flipopt.planning.plan_flip`); checked before
            the cell is built; :attr:`FlipRun.landing_error_m` says how close the box came to rest.
        execution_config: how the executor plays the plan (:class:`flipopt.sim.executor.ExecutionConfig`,
            e.g. an early or late release, the ``lag`` tracking model); None: the defaults. flip.json's
            ``sim.cell`` records the release delay, the grasp offset and the tracking model.
    """
    box = box or Box()
    truth = box_pose if isinstance(box_pose, BoxPose) else BoxPose(*box_pose)
    # what can be refused is refused before the cell is built: the noise, its seed, the reach and the grasp
    if perceive:
        SegmentationConfig.for_noise(noise_sigma, "noise_sigma")
        random_seed(seed)
    if not (math.isfinite(grasp_offset_m) and abs(grasp_offset_m) < 0.1):
        raise InvalidValueError(f"grasp_offset_m must be under 0.1 m either way, got {grasp_offset_m}")
    chosen = planner_of(planner, robot)
    model = chosen.robot
    plan_grasp(box, truth, model, table_height=table_height)
    target = as_target(land_at)
    if target is not None:
        check_target(target, box, truth, (float(model.T_world_base[0, 3]), float(model.T_world_base[1, 3])))
    started = time.perf_counter()
    own = scene is None
    scene_box = sim_box or box
    scene = scene or Scene(scene_box, robot=model, table_height=table_height)
    try:
        estimate = None
        pose = truth
        if perceive:
            scene.reset_arm(scene.robot.description.perception_q)
            scene.place_box(truth)
            estimate = perceive_box(scene.render(), estimator=estimator, noise_sigma=noise_sigma, seed=seed,
                                    table_height=table_height, shape=box.shape)
            pose = estimate.pose_for(box)
        planned = box.seen_from_above() if perceive else box
        if grasp_offset_m:
            pose = pose.shifted_along(box, grasp_offset_m)
        t_perceived = time.perf_counter()
        plan = plan_flip(pose, box=planned, planner=chosen, flip=flip, table_height=table_height, land_at=target)
        t_planned = time.perf_counter()
        plan = with_tolerance(model, plan)
        on_step = recorder.around_release(plan.release_time) if recorder is not None else None
        execution = execute(scene, plan.trajectory, truth, execution_config or ExecutionConfig(), on_step=on_step)
        verdict = judge(scene_box, execution, math.degrees(plan.landing.window_top))
        t_done = time.perf_counter()
    finally:
        if own:
            scene.close()
    timings = {"perception_s": t_perceived - started, "planning_s": t_planned - t_perceived,
               "simulation_s": t_done - t_planned, "total_s": t_done - started}
    run = FlipRun(truth, estimate, plan, execution, verdict, timings)
    if out_dir is not None:
        config = execution_config or ExecutionConfig()
        sim = {**run.sim_record(), "cell": {"release_delay_s": config.release_delay_s, "grasp_offset_m": grasp_offset_m,
                                            "tracking": config.tracking.name, "release_ramp_s": config.release_ramp_s,
                                            "com_offset_m": list(scene_box.com_offset)}}
        record = replace(plan.record(), box_pose=truth, sim=sim, timings=timings)
        run = replace(run, files=tuple(write_flip(Path(out_dir), plan.trajectory, record)))
    return run
