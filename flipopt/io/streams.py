"""Fixed-rate command streams: a planned flip resampled at exactly ``1 / rate`` for the controllers
people run, its own check against the robot's limits, and its writers (``docs/exchange-format.md``,
"Command streams").

* :func:`command_stream` samples the plan's own interpolant (:meth:`flipopt.trajectory.Trajectory.at_times`,
  never the CSV rows) at ticks ``t_k = k / rate`` [s] for ``k = 0 .. ceil(end * rate)``, ``end`` the end of
  the brake (the trajectory's last time); a tick past the end holds the final state.
* :meth:`CommandStream.check` compares every tick's position, and the velocity and acceleration a
  position-only driver sees (finite differences of the streamed positions), with the robot's limits;
  :meth:`CommandStream.require_within_limits` raises :class:`flipopt.errors.StreamLimitError` naming the
  joint, quantity, tick and time.
* the gripper's commands are events (:class:`GripperEvent`) derived from the trajectory's gripper column:
  one at the start (the width the plan starts with) and one each time the commanded width starts to
  change (a run of changes in one direction, as the plan ramps the fingers, is one command to its end).
* writers: ``stream.csv`` + ``gripper.csv`` (:func:`write_csv`), a rosbag2 directory and
  ``trajectory.yaml`` (:func:`write_ros2`, :func:`goal_yaml`), each written whole or not at all.

``rosbags`` (pure Python) is imported only by the rosbag2 writer.
"""

from __future__ import annotations

import json
import math
import os
import shutil
import tempfile
import tomllib
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Protocol

import numpy as np

from flipopt.errors import InvalidValueError, RobotDescriptionError, StreamLimitError
from flipopt.robot.limits import JointLimits
from flipopt.runtime.files import write_atomically
from flipopt.trajectory import LimitPeak, Trajectory

MAX_RATE_HZ = 10_000.0
"""The highest stream rate :func:`command_stream` takes [Hz] (rates lie in (0, 10 kHz])."""

MAX_TICK_S = 2**31 - 1
"""The longest tick period [s]: a ``builtin_interfaces/msg/Duration``'s ``sec`` is an int32."""

LIMIT_TOLERANCE = 1e-6
"""Relative slack of the stream's check, as :func:`flipopt.trajectory.first_limit_violation`'s."""

TRAJECTORY_TOPIC = "/joint_trajectory_controller/joint_trajectory"
"""The rosbag2 topic of the one ``trajectory_msgs/msg/JointTrajectory`` (ros2_control's
joint_trajectory_controller subscribes to it)."""

TRAJECTORY_TYPE = "trajectory_msgs/msg/JointTrajectory"

GRIPPER_TOPIC = "/flipopt/gripper_command"
"""The rosbag2 topic of the gripper's commands, one ``std_msgs/msg/String`` (a JSON object) each."""

GRIPPER_TYPE = "std_msgs/msg/String"

BAG_DIR = "rosbag2"
"""The rosbag2 directory's name inside the output directory."""

FORMATS = ("csv", "ros2", "all")
"""The export formats: ``csv`` (stream.csv, gripper.csv), ``ros2`` (rosbag2/, trajectory.yaml), ``all``."""

QUANTITY_UNITS = {"position": "rad", "velocity": "rad/s", "acceleration": "rad/s^2"}
COLUMN_PREFIX = {"position": "q", "velocity": "qd", "acceleration": "qdd"}


def check_rate(rate_hz: object, option: str = "--rate") -> float:
    """``rate_hz`` as a float [Hz]; InvalidValueError naming ``option`` unless it is a number in (0, 10000]."""
    if isinstance(rate_hz, bool) or not isinstance(rate_hz, (int, float, np.integer, np.floating)):
        raise InvalidValueError(f"{option} {rate_hz!r}: the stream's rate must be a number of Hz in "
                                f"(0, {MAX_RATE_HZ:g}], e.g. {option} 1000")
    rate = float(rate_hz)
    if not (math.isfinite(rate) and 0 < rate <= MAX_RATE_HZ):
        raise InvalidValueError(f"{option} {rate!r}: the stream's rate must lie in (0, {MAX_RATE_HZ:g}] Hz (a "
                                f"controller's command rate: 1000 for KUKA FRI and libfranka, 200 for Drake's iiwa "
                                f"driver), e.g. {option} 1000")
    if 1.0 / rate > MAX_TICK_S:
        raise InvalidValueError(f"{option} {rate!r}: one tick would last {1.0 / rate:.3g} s, longer than a ROS "
                                f"Duration holds ({MAX_TICK_S} s); give a controller's rate, e.g. {option} 1000")
    return rate


# ----- the robot a stream is for -----------------------------------------------------------------------


class _Description(Protocol):
    @property
    def name(self) -> str: ...
    @property
    def arm_joints(self) -> tuple[str, ...]: ...
    @property
    def controller_rate_hz(self) -> float: ...
    @property
    def toml_path(self) -> Path: ...


class _Robot(Protocol):  # what StreamRobot.of reads of a flipopt.robot.model.RobotModel
    @property
    def limits(self) -> JointLimits: ...
    @property
    def description(self) -> _Description: ...


@dataclass(frozen=True, eq=False)
class StreamRobot:
    """What a command stream needs of the robot (:meth:`of` reads it from a
    :class:`flipopt.robot.model.RobotModel`).

    Attributes:
        name: the robot description's name.
        joint_names: the arm's joints in chain order, as the description names them.
        limits: the arm's joint limits (position [rad], velocity [rad/s], acceleration [rad/s^2]).
        controller_rate_hz: the description's controller rate (the default stream rate) [Hz].
        finger_speed_m_s: each finger's largest speed [m/s] (``[gripper] finger_speed``).
        finger_force_n: each finger's grip force [N] (``[gripper] finger_force``).
    """

    name: str
    joint_names: tuple[str, ...]
    limits: JointLimits
    controller_rate_hz: float
    finger_speed_m_s: float
    finger_force_n: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "joint_names", tuple(self.joint_names))
        if len(self.joint_names) != self.limits.dof:
            raise InvalidValueError(f"StreamRobot: {len(self.joint_names)} joint names for limits of "
                                    f"{self.limits.dof} joints")
        check_rate(self.controller_rate_hz, "StreamRobot.controller_rate_hz")
        for field, value in (("finger_speed_m_s", self.finger_speed_m_s), ("finger_force_n", self.finger_force_n)):
            if not (math.isfinite(value) and value > 0):
                raise InvalidValueError(f"StreamRobot.{field} must be a positive finite number, got {value!r}")

    @classmethod
    def of(cls, robot: _Robot) -> StreamRobot:
        """From a :class:`flipopt.robot.model.RobotModel`: its limits, its description's joint names and
        controller rate, and the ``[gripper]`` table's ``finger_speed`` and ``finger_force``."""
        description = robot.description
        path = description.toml_path
        table = tomllib.loads(path.read_text()).get("gripper", {})
        try:
            speed, force = float(table["finger_speed"]), float(table["finger_force"])
        except KeyError as exc:
            raise RobotDescriptionError(f"{path}: [gripper] needs {exc.args[0]!r} for the gripper's commands") from exc
        return cls(description.name, tuple(description.arm_joints), robot.limits, float(description.controller_rate_hz),
                   speed, force)

    @property
    def gripper_speed_m_s(self) -> float:
        """The gripper's speed finger to finger [m/s]: twice each finger's."""
        return 2.0 * self.finger_speed_m_s

    @property
    def gripper_force_n(self) -> float:
        """The gripper's grip force, the sum over its two fingers [N]."""
        return 2.0 * self.finger_force_n


# ----- the gripper's commands ----------------------------------------------------------------------------


@dataclass(frozen=True)
class GripperEvent:
    """One gripper command at its send time.

    Attributes:
        time_s: when it is sent, on the trajectory's clock [s].
        command: ``"grasp"`` (close on the object: the width decreases), ``"open"`` (widen at the release)
            or ``"move"`` (any other width: the first event, pre-positioning the fingers).
        width_m: the target gap between the fingers [m].
        speed_m_s: the speed finger to finger [m/s] (twice each finger's largest).
        force_n: the grip force, summed over both fingers [N].
    """

    time_s: float
    command: str
    width_m: float
    speed_m_s: float
    force_n: float

    def to_dict(self) -> dict[str, float | str]:
        return {"time_s": self.time_s, "command": self.command, "width_m": self.width_m,
                "speed_m_s": self.speed_m_s, "force_n": self.force_n}


def gripper_events(trajectory: Trajectory, robot: StreamRobot) -> tuple[GripperEvent, ...]:
    """The gripper's commands of ``trajectory``'s gripper column (a width a sample, held to the next):
    a ``move`` to the first width at the start, then one command where each run of changes in one
    direction over consecutive samples begins (the plan ramps the fingers closed over the grasp), to the
    width the run ends at: ``grasp`` when it closes, ``open`` when it opens at the release, else ``move``."""
    width = np.asarray(trajectory.gripper, dtype=float)
    speed, force = robot.gripper_speed_m_s, robot.gripper_force_n
    release = trajectory.release_time
    events = [GripperEvent(float(trajectory.t[0]), "move", float(width[0]), speed, force)]
    changes = np.flatnonzero(np.diff(width)) + 1  # samples whose width differs from the one before
    start = 0
    while start < len(changes):
        end, sign = start, np.sign(width[changes[start]] - width[changes[start] - 1])
        while (end + 1 < len(changes) and changes[end + 1] == changes[end] + 1
               and np.sign(width[changes[end + 1]] - width[changes[end]]) == sign):
            end += 1
        time_s = float(trajectory.t[changes[start]])
        at_release = release is not None and abs(time_s - release) <= 1e-9
        command = "grasp" if sign < 0 else "open" if at_release else "move"
        events.append(GripperEvent(time_s, command, float(width[changes[end]]), speed, force))
        start = end + 1
    return tuple(events)


# ----- the stream -----------------------------------------------------------------------------------------


@dataclass(frozen=True)
class StreamCheck:
    """The stream against the robot's limits: per quantity the largest ratio over joints and ticks.

    ``position``: ``|q - mid| / half range`` at the ticks; ``velocity`` and ``acceleration``: the finite
    differences of the streamed positions (``(q[k+1] - q[k]) * rate`` with index ``k``;
    ``(q[k+1] - 2 q[k] + q[k-1]) * rate^2`` at tick ``k``), what a position-only driver commands;
    ``sampled_velocity``, ``sampled_acceleration``: the streamed qd and qdd themselves (reported only).
    Each a :class:`flipopt.trajectory.LimitPeak` (its ``index``: the tick).
    """

    position: LimitPeak
    velocity: LimitPeak
    acceleration: LimitPeak
    sampled_velocity: LimitPeak
    sampled_acceleration: LimitPeak

    @property
    def within(self) -> bool:
        """True when position and the finite-difference velocity and acceleration are within the limits
        (to :data:`LIMIT_TOLERANCE`)."""
        return all(p.ratio <= 1.0 + LIMIT_TOLERANCE for p in (self.position, self.velocity, self.acceleration))

    def to_dict(self) -> dict[str, dict[str, float | int | str]]:
        return {name: {"joint": p.joint, "ratio": p.ratio, "tick": p.index, "time_s": p.time_s, "value": p.value,
                       "limit": p.limit, "unit": p.unit}
                for name, p in (("position", self.position), ("velocity_fd", self.velocity),
                                ("acceleration_fd", self.acceleration), ("velocity_sampled", self.sampled_velocity),
                                ("acceleration_sampled", self.sampled_acceleration))}


@dataclass(frozen=True, eq=False)
class CommandStream:
    """A flip resampled at a fixed rate (:func:`command_stream`).

    Attributes:
        rate_hz: ticks per second [Hz].
        t: tick times ``k / rate_hz`` (N,) [s], from 0 (the trajectory's start).
        q, qd, qdd: positions [rad], velocities [rad/s], accelerations [rad/s^2] at the ticks, (N, 7): the
            plan's interpolant; ticks past the trajectory's end hold its final state.
        joint_names: the arm's joints, the columns' order.
        release_tick: the last tick at or before the release (a release up to 1 ns before a tick is on it).
        release_offset_s: the release's time after that tick [s], in (-1e-9, 1 / rate_hz) (0: on the tick).
        gripper_events: the gripper's commands (:func:`gripper_events`).
        robot: the robot it is for (its limits check the stream).
    """

    rate_hz: float
    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray
    joint_names: tuple[str, ...]
    release_tick: int
    release_offset_s: float
    gripper_events: tuple[GripperEvent, ...]
    robot: StreamRobot

    def __len__(self) -> int:
        return len(self.t)

    @property
    def release_on_tick(self) -> bool:
        """True when the release lies on a tick (within 1 ns)."""
        return abs(self.release_offset_s) <= 1e-9

    def finite_differences(self) -> tuple[np.ndarray, np.ndarray]:
        """(velocity (N-1, 7) [rad/s], the interval from tick k to k+1; acceleration (N-2, 7) [rad/s^2],
        centred on ticks 1 .. N-2) by finite differences of the streamed positions."""
        velocity = np.diff(self.q, axis=0) * self.rate_hz
        acceleration = (self.q[2:] - 2.0 * self.q[1:-1] + self.q[:-2]) * self.rate_hz ** 2
        return velocity, acceleration

    def check(self) -> StreamCheck:
        """The largest ratios to the robot's limits (see :class:`StreamCheck`)."""
        limits = self.robot.limits
        velocity, acceleration = self.finite_differences()
        mid, half = 0.5 * (limits.upper + limits.lower), 0.5 * (limits.upper - limits.lower)
        bound = np.where(self.q >= mid, limits.upper, limits.lower)
        return StreamCheck(
            position=self._peak("position", np.abs(self.q - mid) / half, self.q, bound, 0),
            velocity=self._peak("velocity", np.abs(velocity) / limits.velocity, velocity, limits.velocity, 0),
            acceleration=self._peak("acceleration", np.abs(acceleration) / limits.acceleration, acceleration,
                                    limits.acceleration, 1),
            sampled_velocity=self._peak("velocity", np.abs(self.qd) / limits.velocity, self.qd, limits.velocity, 0),
            sampled_acceleration=self._peak("acceleration", np.abs(self.qdd) / limits.acceleration, self.qdd,
                                            limits.acceleration, 0),
        )

    def _peak(self, quantity: str, ratio: np.ndarray, value: np.ndarray, limit: np.ndarray, first: int) -> LimitPeak:
        """The largest of ``ratio`` (rows: ticks from ``first``) as a LimitPeak."""
        k, j = np.unravel_index(int(np.argmax(ratio)), ratio.shape)
        bound = np.broadcast_to(limit, ratio.shape)[k, j]
        tick = int(k) + first
        return LimitPeak(joint=self.joint_names[j], quantity=quantity, ratio=float(ratio[k, j]),
                         time_s=float(self.t[tick]), index=tick, value=float(value[k, j]),
                         limit=float(np.sign(value[k, j]) * bound if quantity != "position" else bound),
                         unit=QUANTITY_UNITS[quantity])

    def require_within_limits(self, source: str = "the stream") -> StreamCheck:
        """The :meth:`check`, or :class:`flipopt.errors.StreamLimitError` for the earliest tick beyond a
        limit (positions, finite-difference velocities and accelerations), naming ``source``."""
        found = self.check()
        if found.within:
            return found
        limits = self.robot.limits
        velocity, acceleration = self.finite_differences()
        mid, half = 0.5 * (limits.upper + limits.lower), 0.5 * (limits.upper - limits.lower)
        candidates = []
        for quantity, ratio, first in (("position", np.abs(self.q - mid) / half, 0),
                                       ("velocity", np.abs(velocity) / limits.velocity, 0),
                                       ("acceleration", np.abs(acceleration) / limits.acceleration, 1)):
            bad = np.argwhere(ratio > 1.0 + LIMIT_TOLERANCE)
            if len(bad):
                k, j = bad[0]  # argwhere is row-major: the earliest tick, then the first joint
                candidates.append((int(k) + first, int(j), quantity))
        tick, joint, quantity = min(candidates)
        raise self._limit_error(source, tick, joint, quantity, velocity, acceleration)

    def _limit_error(self, source: str, tick: int, joint: int, quantity: str, velocity: np.ndarray,
                     acceleration: np.ndarray) -> StreamLimitError:
        limits, name, unit = self.robot.limits, self.joint_names[joint], QUANTITY_UNITS[quantity]
        if quantity == "position":
            value = float(self.q[tick, joint])
            limit = float(limits.upper[joint] if value > limits.upper[joint] else limits.lower[joint])
            what = "position"
        else:
            value = float((velocity if quantity == "velocity" else acceleration)[tick - (quantity == "acceleration"),
                                                                                   joint])
            bound = limits.velocity if quantity == "velocity" else limits.acceleration
            limit = float(math.copysign(bound[joint], value))
            what = f"{quantity} by finite differences of the streamed positions"
        return StreamLimitError(
            f"{source}: {name} {what} is {value:.6g} {unit} at tick {tick} (t = {self.t[tick]:.6g} s, "
            f"{self.rate_hz:g} Hz), beyond its limit {limit:.6g} {unit}: a position-only driver would command "
            "more than the robot's limits; re-plan the flip slower, or stream it at another --rate",
            joint=name, quantity=quantity, tick=tick, time_s=float(self.t[tick]), value=value, limit=limit,
            unit=unit, column=f"{COLUMN_PREFIX[quantity]}{joint + 1}")


def tick_times(start_s: float, end_s: float, rate_hz: float) -> np.ndarray:
    """``k / rate_hz`` [s] for ``k = 0 .. K``, K the first with ``start + K / rate >= end``."""
    duration = end_s - start_s
    last = math.ceil(duration * rate_hz)
    while last / rate_hz < duration:  # float rounding of duration * rate
        last += 1
    return np.arange(last + 1, dtype=float) / rate_hz


def release_tick(t: np.ndarray, release_s: float) -> int:
    """The last of the ticks ``t`` [s] at or before ``release_s`` [s] (a release within 1 ns after a tick
    counts as on it)."""
    return max(0, int(np.searchsorted(t, release_s + 1e-9, side="right")) - 1)


def command_stream(trajectory: Trajectory, robot: StreamRobot | _Robot, rate_hz: float | None = None) -> CommandStream:
    """``trajectory`` sampled at exactly ``1 / rate_hz`` (see the module docstring); ``robot``: a
    :class:`StreamRobot` or a :class:`flipopt.robot.model.RobotModel`; ``rate_hz`` None: the robot
    description's controller rate.

    Raises:
        InvalidValueError: a rate outside (0, 10 kHz] (naming ``--rate``), a trajectory without a release
            or with another number of joints than the robot.
    """
    target = robot if isinstance(robot, StreamRobot) else StreamRobot.of(robot)
    rate = check_rate(target.controller_rate_hz if rate_hz is None else rate_hz)
    if trajectory.dof != len(target.joint_names):
        raise InvalidValueError(f"the trajectory has {trajectory.dof} joints, robot {target.name!r} "
                                f"{len(target.joint_names)}")
    release = trajectory.require_release()
    start, end = float(trajectory.t[0]), float(trajectory.t[-1])
    t = tick_times(start, end, rate)
    samples = trajectory.at_times(np.minimum(start + t, end))
    tick = release_tick(t, release - start)
    offset = (release - start) - float(t[tick])
    return CommandStream(rate_hz=rate, t=_frozen(t), q=_frozen(samples.q), qd=_frozen(samples.qd),
                         qdd=_frozen(samples.qdd), joint_names=target.joint_names, release_tick=tick,
                         release_offset_s=offset, gripper_events=gripper_events(trajectory, target), robot=target)


def _frozen(values: np.ndarray) -> np.ndarray:
    out = np.array(values, dtype=float)
    out.setflags(write=False)
    return out


# ----- writers -------------------------------------------------------------------------------------------


def stream_csv_header(joint_names: Sequence[str]) -> list[str]:
    """``t`` then ``<joint>_pos``, ``<joint>_vel``, ``<joint>_acc`` per joint."""
    return ["t"] + [f"{name}_{part}" for name in joint_names for part in ("pos", "vel", "acc")]


GRIPPER_CSV_HEADER = ("time_s", "command", "width_m", "speed_m_s", "force_n")


def _stream_csv_lines(stream: CommandStream) -> Iterator[str]:
    yield ",".join(stream_csv_header(stream.joint_names)) + "\n"
    for k in range(len(stream)):
        cells = [repr(float(stream.t[k]))]
        for j in range(len(stream.joint_names)):
            cells += [repr(float(stream.q[k, j])), repr(float(stream.qd[k, j])), repr(float(stream.qdd[k, j]))]
        yield ",".join(cells) + "\n"


def _gripper_csv_lines(stream: CommandStream) -> Iterator[str]:
    yield ",".join(GRIPPER_CSV_HEADER) + "\n"
    for e in stream.gripper_events:
        yield f"{e.time_s!r},{e.command},{e.width_m!r},{e.speed_m_s!r},{e.force_n!r}\n"


def csv_files(stream: CommandStream, out: Path) -> list[tuple[Path, Iterator[str]]]:
    """``stream.csv`` and ``gripper.csv`` in ``out`` as (path, text chunks) for
    :func:`flipopt.runtime.files.write_atomically`."""
    return [(out / "stream.csv", _stream_csv_lines(stream)), (out / "gripper.csv", _gripper_csv_lines(stream))]


def write_csv(stream: CommandStream, out: str | os.PathLike) -> tuple[Path, Path]:
    """Write ``stream.csv`` and ``gripper.csv`` into the directory ``out`` (made if missing), atomically."""
    files = csv_files(stream, _directory(out))
    write_atomically(files)
    return files[0][0], files[1][0]


def duration_of(seconds_ns: int) -> dict[str, int]:
    """A ``builtin_interfaces/msg/Duration`` as a mapping (``sec``, ``nanosec``) of ``seconds_ns`` [ns] >= 0."""
    sec, nanosec = divmod(int(seconds_ns), 1_000_000_000)
    return {"sec": sec, "nanosec": nanosec}


def tick_ns(stream: CommandStream) -> list[int]:
    """Each tick's ``time_from_start`` in whole nanoseconds (``round(k * 1e9 / rate)``)."""
    return [round(k * 1e9 / stream.rate_hz) for k in range(len(stream))]


def _yaml_float(value: float) -> str:
    """``repr(value)`` as YAML 1.1 (PyYAML, so ``ros2 action send_goal``) reads a float: with a point
    in the mantissa (``1e-05`` is a string to YAML 1.1, ``1.0e-05`` a float); also valid JSON."""
    text = repr(float(value))
    mantissa, e, exponent = text.partition("e")
    return f"{mantissa}.0e{exponent}" if e and "." not in mantissa else text


def _yaml_list(values: np.ndarray) -> str:
    return "[" + ", ".join(_yaml_float(v) for v in values) + "]"


def goal_yaml_chunks(stream: CommandStream) -> Iterator[str]:
    """The stream as a ``control_msgs/action/FollowJointTrajectory`` goal: YAML in flow style that is
    also JSON (``{"trajectory": {"header": ..., "joint_names": [...], "points": [...]}}``), a point a line."""
    names = ", ".join(json.dumps(n) for n in stream.joint_names)
    yield ('{"trajectory": {"header": {"stamp": {"sec": 0, "nanosec": 0}, "frame_id": ""}, '
           f'"joint_names": [{names}], "points": [\n')
    ns = tick_ns(stream)
    for k in range(len(stream)):
        d = duration_of(ns[k])
        sep = ",\n" if k + 1 < len(stream) else "\n"
        yield (f'  {{"positions": {_yaml_list(stream.q[k])}, "velocities": {_yaml_list(stream.qd[k])}, '
               f'"accelerations": {_yaml_list(stream.qdd[k])}, '
               f'"time_from_start": {{"sec": {d["sec"]}, "nanosec": {d["nanosec"]}}}}}{sep}')
    yield "]}}\n"


def write_bag(stream: CommandStream, bag: Path) -> None:
    """Write the rosbag2 directory ``bag`` (which must not exist): one ``trajectory_msgs/msg/JointTrajectory``
    on :data:`TRAJECTORY_TOPIC` at time 0 whose points are the ticks, and each gripper event as a
    ``std_msgs/msg/String`` (its JSON object) on :data:`GRIPPER_TOPIC` at its send time."""
    from rosbags.rosbag2 import Writer
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS2_JAZZY)
    types = store.types
    duration, time = types["builtin_interfaces/msg/Duration"], types["builtin_interfaces/msg/Time"]
    point_type = types["trajectory_msgs/msg/JointTrajectoryPoint"]
    points = [point_type(positions=np.array(stream.q[k]), velocities=np.array(stream.qd[k]),
                         accelerations=np.array(stream.qdd[k]), effort=np.zeros(0), time_from_start=duration(**d))
              for k, d in enumerate(duration_of(ns) for ns in tick_ns(stream))]
    message = types[TRAJECTORY_TYPE](header=types["std_msgs/msg/Header"](stamp=time(sec=0, nanosec=0), frame_id=""),
                                     joint_names=list(stream.joint_names), points=points)
    with Writer(bag, version=8) as writer:
        trajectory = writer.add_connection(TRAJECTORY_TOPIC, TRAJECTORY_TYPE, typestore=store)
        gripper = writer.add_connection(GRIPPER_TOPIC, GRIPPER_TYPE, typestore=store)
        writer.write(trajectory, 0, store.serialize_cdr(message, TRAJECTORY_TYPE))
        for event in stream.gripper_events:
            text = types[GRIPPER_TYPE](data=json.dumps(event.to_dict()))
            writer.write(gripper, round(event.time_s * 1e9), store.serialize_cdr(text, GRIPPER_TYPE))


def write_stream(stream: CommandStream, out: str | os.PathLike, fmt: str = "all") -> list[Path]:
    """Write ``stream`` in format ``fmt`` (:data:`FORMATS`) into the directory ``out`` (made if missing);
    returns the paths written. Nothing is half-written: the rosbag2 directory is written beside its
    target and moved in last, the files written to temporary files and moved over theirs; on any
    failure no target is touched and nothing temporary remains."""
    if fmt not in FORMATS:
        raise InvalidValueError(f"--format {fmt!r}: give one of {', '.join(FORMATS)}")
    directory = _directory(out)
    files = csv_files(stream, directory) if fmt in ("csv", "all") else []
    if fmt == "csv":
        write_atomically(files)
        return [path for path, _ in files]
    files.append((directory / "trajectory.yaml", goal_yaml_chunks(stream)))
    staging = Path(tempfile.mkdtemp(dir=directory, prefix=f".{BAG_DIR}.", suffix=".tmp"))
    try:
        write_bag(stream, staging / BAG_DIR)
        write_atomically(files)
        _move_in(staging / BAG_DIR, directory / BAG_DIR, staging)
    finally:
        shutil.rmtree(staging, ignore_errors=True)
    return [path for path, _ in files] + [directory / BAG_DIR]


def _move_in(new: Path, target: Path, staging: Path) -> None:
    """Move the directory ``new`` onto ``target``; an old ``target`` is first moved into ``staging``
    (removed with it)."""
    if target.exists():
        os.replace(target, staging / "old")
    os.replace(new, target)


def _directory(out: str | os.PathLike) -> Path:
    """``out`` made if missing; InvalidValueError naming ``--out`` when it is a file or cannot be written."""
    path = Path(out)
    if path.exists() and not path.is_dir():
        raise InvalidValueError(f"--out {path}: exists and is not a directory; give a directory (it is made if "
                                "missing) or remove the file")
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise InvalidValueError(f"--out {path}: cannot make the directory ({exc.strerror}); give a directory you "
                                "can write") from exc
    if not os.access(path, os.W_OK | os.X_OK):
        raise InvalidValueError(f"--out {path}: the directory is not writable; give one you can write, or change "
                                "its permissions")
    return path
