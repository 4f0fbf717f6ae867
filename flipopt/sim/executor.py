"""Playing a trajectory in the simulated cell, as a real controller would.

Every physics step the arm's joints get a position-control command (position and velocity from
:meth:`flipopt.trajectory.Trajectory.at_time`) with ``maxVelocity`` = the published velocity limit and
``force`` = the joint's torque limit, so the simulated arm can never move faster than the real one.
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
from flipopt.sim.judge import REST_SPEED_M_S, REST_SPIN_RAD_S
from flipopt.trajectory import Trajectory

if TYPE_CHECKING:
    from flipopt.box import BoxPose
    from flipopt.sim.scene import Scene
    from flipopt.physics import BoxState


VELOCITY_TOLERANCE = 1e-3
"""A joint faster than (1 + this) times its published velocity limit fails the run."""


@dataclass(frozen=True)
class ExecutionConfig:
    """How a trajectory is played.

    Attributes:
        settle_s: simulated time after the release before judging [s] (a landed box can rock on its
            end for seconds: docs/experiments.md).
        tracking_bound_rad: largest joint tracking error allowed until the release [rad]; above it the
            run fails rather than scoring a flip the real arm could not do.
        position_gain, velocity_gain: PyBullet's position-control gains.
        record_dt_s: how often the box's state is recorded after the release [s].
        release_grip_force_n: grip force the fingers relax to just before the release [N] (the full
            80 N holds through the throw; docs/simulation.md has the measurements).
        release_ramp_s: how long before the release the grip relaxes from the full force [s].
        rest_stop_s: once the motion is over and the box has been at rest (the judge's thresholds)
            this long without a break, the run stops early: nothing at rest starts moving by itself.
        release_delay_s: the fingers start to open this long after the planned release [s] (a late
            gripper or controller; 0 in normal runs, varied by the robustness study). The arm's motion
            and the grip-force ramp keep to the plan's clock shifted by the delay.
    """

    settle_s: float = 4.0
    tracking_bound_rad: float = 0.02
    position_gain: float = 0.3
    velocity_gain: float = 1.0
    record_dt_s: float = 0.002
    release_grip_force_n: float = 30.0
    release_ramp_s: float = 0.005
    rest_stop_s: float = 0.3
    release_delay_s: float = 0.0

    def __post_init__(self) -> None:
        if not 0 <= self.release_delay_s < 1.0:
            raise InvalidValueError(f"ExecutionConfig.release_delay_s must lie in [0, 1) s, got {self.release_delay_s}")


@dataclass(frozen=True, eq=False)
class BoxTrack:
    """The box after the release: times [s] (trajectory time), states, and table contact per sample."""

    t: np.ndarray
    states: tuple
    on_table: np.ndarray
    touching_robot: np.ndarray


@dataclass(frozen=True, eq=False)
class Execution:
    """What happened when a trajectory was played.

    Attributes:
        t: step times [s]; q_actual, q_planned: (M, 7) joints reached and commanded [rad].
        max_tracking_error_rad: largest |q_actual - q_planned| until the release [rad].
        separation_time: when the box stopped touching the robot after the release [s] (nan: never).
        release_state: the box's :class:`flipopt.physics.BoxState` at separation.
        track: the box from the release on.
    """

    t: np.ndarray
    q_actual: np.ndarray
    q_planned: np.ndarray
    max_tracking_error_rad: float
    separation_time: float
    release_state: BoxState | None
    track: BoxTrack


def _gripper_command(trajectory: Trajectory, t: float, release: float, delay: float) -> float:
    """The finger gap commanded at time t [m]: the trajectory's, with everything from the release on
    played ``delay`` seconds late (closed until then)."""
    if t < release or delay == 0.0:
        return float(trajectory.at_time(min(t, float(trajectory.t[-1]))).gripper)
    late = t - delay
    if late < release:
        return float(trajectory.gripper[np.searchsorted(trajectory.t, release, side="left") - 1])
    return float(trajectory.at_time(min(late, float(trajectory.t[-1]))).gripper)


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
        TrackingError: the arm's tracking error exceeded ``config.tracking_bound_rad`` before the release.
    """
    pb, c, robot_id = scene.pb, scene.client, scene.robot_id
    lim = scene.robot.limits
    dt = scene.config.time_step_s
    scene.reset_arm(trajectory.q[0], float(trajectory.gripper[0]))
    scene.place_box(box_pose)
    release = trajectory._require_release()
    opening = release + config.release_delay_s
    t_end_motion = float(trajectory.t[-1])
    t_end = max(t_end_motion, release + config.settle_s)
    n_steps = math.ceil(t_end / dt)
    record_every = max(1, round(config.record_dt_s / dt))
    times, q_act, q_plan = [], [], []
    track_t, track_states, on_table, on_robot = [], [], [], []
    separation, release_state = math.nan, None
    worst = 0.0
    rest_since = None
    for k in range(n_steps):
        t = k * dt
        sample = trajectory.at_time(min(t, t_end_motion))
        qd_cmd = sample.qd if t <= t_end_motion else np.zeros(7)
        for j, idx in enumerate(scene.arm_joints):
            pb.setJointMotorControl2(robot_id, idx, pb.POSITION_CONTROL, targetPosition=float(sample.q[j]),
                                     targetVelocity=float(qd_cmd[j]), force=float(lim.effort[j]),
                                     maxVelocity=float(lim.velocity[j]), positionGain=config.position_gain,
                                     velocityGain=config.velocity_gain, physicsClientId=c)
        pb.setJointMotorControl2(robot_id, scene.finger_joints[0], pb.POSITION_CONTROL,
                                 targetPosition=0.5 * _gripper_command(trajectory, t, release, config.release_delay_s),
                                 force=_grip_force(scene, config, t, opening),
                                 maxVelocity=scene.finger_speed, physicsClientId=c)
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
            if worst > config.tracking_bound_rad:
                raise TrackingError(
                    f"the simulated arm lags the trajectory by {worst:.4f} rad at t = {t_next:.3f} s (bound "
                    f"{config.tracking_bound_rad} rad): the real arm could not follow it either",
                    quantity="tracking error", value=worst, bound=config.tracking_bound_rad, time_s=t_next)
            continue
        touching = scene.box_touches("robot")
        if release_state is None and not touching:
            separation, release_state = t_next, scene.box_state()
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
    return Execution(np.array(times), np.array(q_act), np.array(q_plan), worst, separation, release_state, track)
