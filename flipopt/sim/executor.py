"""Playing a trajectory in the simulated cell, as a real controller would.

Every physics step the arm's joints get a position-control command with ``maxVelocity`` = the
published velocity limit and ``force`` = the joint's torque limit, so the simulated arm can never move
faster than the real one. The command is the plan's own position and velocity
(:meth:`flipopt.trajectory.Trajectory.at_time`) with the ``ideal`` tracking model, or the motion of a
modelled iiwa joint controller following the plan with ``lag`` (:mod:`flipopt.sim.tracking`).
The fingers follow the trajectory's gripper command (one finger driven, the other geared to it) with
the WSG-50's force and speed. The executor records the joints it actually reached, the box's state at
the moment it leaves the fingers, and the box's flight and landing for the judge.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from flipopt.errors import InvalidValueError, TrackingError
from flipopt.sim.track import REST_SPEED_M_S, REST_SPIN_RAD_S, BoxTrack
from flipopt.sim.tracking import TRACKING_MODELS, TrackingModel
from flipopt.trajectory import Trajectory

if TYPE_CHECKING:
    from flipopt.box import BoxPose
    from flipopt.sim.scene import Scene
    from flipopt.physics import BoxState


IDEAL = TRACKING_MODELS["ideal"]
"""The default tracking model: the plan itself is commanded."""

VELOCITY_TOLERANCE = 1e-3
"""A joint faster than (1 + this) times its published velocity limit fails the run."""


RELEASE_DELAY_RANGE_S = (-0.1, 0.1)
"""The fingers' delay after the planned release the cell can play [s], open at both ends (negative: early):
beyond 0.1 s either way the release is no longer an error of the planned one."""


@dataclass(frozen=True)
class ExecutionConfig:
    """How a trajectory is played.

    Attributes:
        settle_s: simulated time after the release before judging [s] (a landed box can rock on its
            end for seconds: docs/notebook/experiments.md).
        tracking_bound_rad: largest error allowed between the joints reached and the joints commanded
            until the release [rad]; above it the run fails rather than scoring a flip the real arm
            could not do. With the ``ideal`` tracking model the command is the plan; with ``lag`` it is
            the modelled arm's motion, whose lag behind the plan is the model's and is reported
            (``Execution.max_tracking_error_rad``), not bounded.
        position_gain, velocity_gain: PyBullet's position-control gains.
        record_dt_s: how often the box's state is recorded after the release [s].
        release_grip_force_n: grip force the fingers relax to just before the release [N] (the full
            80 N holds through the lift and most of the throw; docs/simulation.md has the measurements).
        release_ramp_s: how long before the release the grip relaxes linearly from the full force [s],
            in (0, 0.5). Slowly: the pads hold a twist of the box about its own height that a sudden
            relaxation lets go of as a spin about that axis, which topples light boxes (80 ms against
            5 ms: the gelatin box's median 0.3 rad/s of it fell to 0.03, docs/simulation.md).
        rest_stop_s: once the motion is over and the box has been at rest (the judge's thresholds)
            this long without a break, the run stops early: nothing at rest starts moving by itself.
        release_delay_s: the fingers start to open this long after the planned release [s] (a late
            gripper or controller; negative: that long before it, an early one; 0 in normal runs,
            varied by the robustness study), in (-0.1, 1). The gripper's whole command from the
            release on (the grip-force ramp before it, the opening) moves by the delay; the arm keeps
            to the plan's clock.
        tracking: how the arm follows the plan (:class:`flipopt.sim.tracking.TrackingModel`).
    """

    settle_s: float = 4.0
    tracking_bound_rad: float = 0.02
    position_gain: float = 0.3
    velocity_gain: float = 1.0
    record_dt_s: float = 0.002
    release_grip_force_n: float = 30.0
    release_ramp_s: float = 0.08
    rest_stop_s: float = 0.3
    release_delay_s: float = 0.0
    tracking: TrackingModel = IDEAL

    def __post_init__(self) -> None:
        lo, hi = RELEASE_DELAY_RANGE_S
        if not (math.isfinite(self.release_delay_s) and lo < self.release_delay_s < hi):
            raise InvalidValueError(f"ExecutionConfig.release_delay_s must lie in ({lo:g}, {hi:g}) s (negative: an "
                                    f"early release), got {self.release_delay_s}")
        if not (math.isfinite(self.release_ramp_s) and 0 < self.release_ramp_s < 0.5):
            raise InvalidValueError(f"ExecutionConfig.release_ramp_s must lie in (0, 0.5) s, got {self.release_ramp_s}")
        if not (math.isfinite(self.release_grip_force_n) and self.release_grip_force_n > 0):
            raise InvalidValueError(f"ExecutionConfig.release_grip_force_n must be a positive force [N], got "
                                    f"{self.release_grip_force_n}")
        if not isinstance(self.tracking, TrackingModel):
            raise InvalidValueError(f"ExecutionConfig.tracking must be a TrackingModel (e.g. "
                                    f"TrackingModel.named('lag')), got {self.tracking!r}")


@dataclass(frozen=True, eq=False)
class Execution:
    """What happened when a trajectory was played.

    Attributes:
        t: step times [s]; q_actual, q_planned: (M, 7) joints reached and planned [rad].
        max_tracking_error_rad: largest |q_actual - q_planned| until the release [rad] (the lag behind
            the plan).
        separation_time: when the box stopped touching the robot after the fingers began to open [s]
            (nan: never).
        release_state: the box's :class:`flipopt.physics.BoxState` at separation.
        track: the box from the release (or an earlier opening) on.
        max_command_error_rad: largest |q_actual - q_commanded| until the release [rad], the figure
            ``ExecutionConfig.tracking_bound_rad`` bounds (the same as ``max_tracking_error_rad`` with
            the ``ideal`` tracking model).
    """

    t: np.ndarray
    q_actual: np.ndarray
    q_planned: np.ndarray
    max_tracking_error_rad: float
    separation_time: float
    release_state: BoxState | None
    track: BoxTrack
    max_command_error_rad: float = math.nan


def _gripper_command(trajectory: Trajectory, t: float, release: float, delay: float) -> float:
    """The finger gap commanded at time t [m]: the trajectory's, with everything from the release on
    played ``delay`` seconds late (early for a negative delay); the grip before the release is held
    until the fingers open at ``release + delay``."""
    end = float(trajectory.t[-1])
    if delay == 0.0:
        return float(trajectory.at_time(min(t, end)).gripper)
    if t < release + delay:
        if t < release:
            return float(trajectory.at_time(t).gripper)
        return float(trajectory.gripper[np.searchsorted(trajectory.t, release, side="left") - 1])
    return float(trajectory.at_time(min(max(t - delay, release), end)).gripper)


def _grip_closed_time(trajectory: Trajectory, release: float) -> float:
    """When the fingers last stopped moving before the release [s]: the grip on the box is complete."""
    before = trajectory.t < release
    gap = trajectory.gripper[before]
    changes = np.flatnonzero(np.diff(gap) != 0.0)
    return float(trajectory.t[before][changes[-1] + 1]) if len(changes) else float(trajectory.t[0])


def _grip_force(scene: Scene, config: ExecutionConfig, t: float, release: float) -> float:
    """The finger force [N] at time t: the full grip force, relaxed linearly to
    ``config.release_grip_force_n`` over the ``release_ramp_s`` before the release; full force again
    (to open fast) from the release on."""
    if t >= release or t <= release - config.release_ramp_s:
        return scene.finger_force
    s = (release - t) / config.release_ramp_s
    return config.release_grip_force_n + s * (scene.finger_force - config.release_grip_force_n)


def execute(scene: Scene, trajectory: Trajectory, box_pose: BoxPose, config: ExecutionConfig = ExecutionConfig(),
            on_step: Callable[[float, Scene], None] | None = None) -> Execution:
    """Play ``trajectory`` in ``scene`` with the box starting at rest at ``box_pose``.

    ``on_step(t, scene)``, if given, is called after every physics step (e.g. to render frames).

    Raises:
        TrackingError: the arm's error against its command exceeded ``config.tracking_bound_rad`` before
            the release, or a joint its velocity limit.
        InvalidValueError: a release (early with ``config.release_delay_s`` < 0, or after too short a
            hold) whose grip would relax before the fingers have closed on the box.
    """
    pb, c, robot_id = scene.pb, scene.client, scene.robot_id
    lim = scene.robot.limits
    dt = scene.config.time_step_s
    scene.reset_arm(trajectory.q[0], float(trajectory.gripper[0]))
    scene.place_box(box_pose)
    release = trajectory.require_release()
    opening = release + config.release_delay_s
    relaxing, closed = opening - config.release_ramp_s, _grip_closed_time(trajectory, release)
    if relaxing <= closed:
        raise InvalidValueError(
            f"the grip would start to relax at t = {relaxing:.3f} s ({config.release_ramp_s * 1e3:.0f} ms before the "
            f"fingers open at {opening:.3f} s), before the fingers have closed on the box (t = {closed:.3f} s); "
            "give a smaller early release (release_delay_s), a shorter release_ramp_s or a trajectory that holds "
            "the box longer before its release")
    watch_from = min(release, opening)  # the box is watched for its separation from here on
    t_end_motion = float(trajectory.t[-1])
    t_end = max(t_end_motion, release + config.settle_s)
    n_steps = math.ceil(t_end / dt)
    lagging = config.tracking.name != "ideal"
    if lagging:  # the modelled arm's motion, commanded at each step's start
        q_cmd_all, qd_cmd_all = config.tracking.commands(trajectory, np.arange(n_steps + 1) * dt)
    record_every = max(1, round(config.record_dt_s / dt))
    times, q_act, q_plan = [], [], []
    track_t, track_states, on_table, on_robot = [], [], [], []
    separation, release_state = math.nan, None
    worst = worst_command = 0.0
    rest_since = None
    for k in range(n_steps):
        t = k * dt
        if lagging:
            q_cmd, qd_cmd = q_cmd_all[k], qd_cmd_all[k]
        else:
            sample = trajectory.at_time(min(t, t_end_motion))
            q_cmd, qd_cmd = sample.q, (sample.qd if t <= t_end_motion else np.zeros(7))
        for j, idx in enumerate(scene.arm_joints):
            pb.setJointMotorControl2(robot_id, idx, pb.POSITION_CONTROL, targetPosition=float(q_cmd[j]),
                                     targetVelocity=float(qd_cmd[j]), force=float(lim.effort[j]),
                                     maxVelocity=float(lim.velocity[j]), positionGain=config.position_gain,
                                     velocityGain=config.velocity_gain, physicsClientId=c)
        pb.setJointMotorControl2(robot_id, scene.finger_joints[0], pb.POSITION_CONTROL,
                                 targetPosition=0.5 * _gripper_command(trajectory, t, release, config.release_delay_s),
                                 force=_grip_force(scene, config, t, opening),
                                 maxVelocity=scene.finger_speed, physicsClientId=c)
        if k == 1:  # the box's contact with the table is made: in the hand from here until it leaves the fingers
            scene.hold_contacts(True)
        scene.step()
        t_next = (k + 1) * dt
        if on_step is not None:
            on_step(t_next, scene)
        q, qd = scene.arm_state()
        over = np.abs(qd) / lim.velocity
        if over.max() > 1.0 + VELOCITY_TOLERANCE:
            j = int(np.argmax(over))
            raise TrackingError(
                f"joint {j + 1} reached {over[j]:.3f} of its published velocity limit at t = {t_next:.3f} s: "
                "PyBullet's motor overshot the command, and a real arm would not; the run is not scored",
                quantity="velocity", value=float(over[j]), bound=1.0 + VELOCITY_TOLERANCE, time_s=t_next,
                joint=lim.names[j])
        planned = trajectory.at_time(min(t_next, t_end_motion)).q
        times.append(t_next)
        q_act.append(q)
        q_plan.append(planned)
        if t_next <= release:
            worst = max(worst, float(np.abs(q - planned).max()))
            commanded = q_cmd_all[k + 1] if lagging else planned
            worst_command = max(worst_command, float(np.abs(q - commanded).max()))
            if worst_command > config.tracking_bound_rad:
                following = "the modelled arm's motion" if lagging else "the trajectory"
                raise TrackingError(
                    f"the simulated arm lags {following} by {worst_command:.4f} rad at t = {t_next:.3f} s (bound "
                    f"{config.tracking_bound_rad} rad): the real arm could not follow it either",
                    quantity="tracking error", value=worst_command, bound=config.tracking_bound_rad, time_s=t_next)
        if t_next <= watch_from:
            continue
        touching = scene.box_touches("robot")
        if release_state is None and not touching:
            separation, release_state = t_next, scene.box_state()
            scene.hold_contacts(False)  # out of the hand: the landing's contacts as always
        if k % record_every == 0:
            state = scene.box_state()
            track_t.append(t_next)
            track_states.append(state)
            on_table.append(scene.box_touches("table"))
            on_robot.append(touching)
            resting = (np.linalg.norm(state.velocity) < REST_SPEED_M_S
                       and np.linalg.norm(state.omega_world) < REST_SPIN_RAD_S
                       and not touching and t_next > t_end_motion)
            rest_since = (rest_since if rest_since is not None else t_next) if resting else None
            if rest_since is not None and t_next - rest_since >= config.rest_stop_s:
                break
    track = BoxTrack(np.array(track_t), tuple(track_states), np.array(on_table), np.array(on_robot))
    return Execution(np.array(times), np.array(q_act), np.array(q_plan), worst, separation, release_state, track,
                     worst_command)
