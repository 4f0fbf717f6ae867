"""``flipopt export``: a planned flip (flip.csv + flip.json) as a fixed-rate command stream for a real
controller (:mod:`flipopt.io.streams`): ``stream.csv`` + ``gripper.csv``, a rosbag2 directory and a
``FollowJointTrajectory`` goal in ``trajectory.yaml``; and :func:`export_flip`, the API beside it
(``flipopt.export_flip``).

The robot is the one flip.json names, found and checked as ``flipopt play`` finds it
(:func:`flipopt.cli.play.recorded_robot`); the stream is refused, before anything is written, when a
position-only driver would see it beyond the robot's limits.
"""

from __future__ import annotations

import argparse
import os
from dataclasses import dataclass
from pathlib import Path

from flipopt.cli.common import check_out_dir
from flipopt.cli.output import Report
from flipopt.cli.play import recorded_robot
from flipopt.errors import InvalidValueError
from flipopt.io.flipfile import flip_paths, read_flip
from flipopt.io.streams import (
    FORMATS,
    CommandStream,
    StreamCheck,
    StreamRobot,
    check_rate,
    command_stream,
    write_stream,
)

ARG_MAX_BYTES = 128 * 1024
"""The longest single argument Linux passes to a program (MAX_ARG_STRLEN, 32 pages of 4 KiB): a
``trajectory.yaml`` above it cannot be pasted into ``ros2 action send_goal`` as one argument."""


@dataclass(frozen=True, eq=False)
class Export:
    """What :func:`export_flip` wrote.

    Attributes:
        stream: the command stream (rate, ticks, release tick, gripper events).
        check: its check against the robot's limits (finite differences; within them, or it was refused).
        paths: the files and the rosbag2 directory written.
        out: the directory they are in.
        default_rate: True when the rate is the robot description's controller rate.
    """

    stream: CommandStream
    check: StreamCheck
    paths: tuple[Path, ...]
    out: Path
    default_rate: bool


def export_flip(path: str | os.PathLike, rate_hz: float | None = None, fmt: str = "all",
                out: str | os.PathLike | None = None, robot: str | None = None) -> Export:
    """Export the flip at ``path`` (flip.csv, flip.json or their folder) as a command stream at ``rate_hz``
    (None: the robot description's controller rate) in format ``fmt`` (``csv``, ``ros2`` or ``all``) into
    ``out`` (None: ``export/`` beside flip.json); ``robot``: a description's name or path instead of the
    one flip.json names (it must be that robot, as for ``flipopt play --robot``).

    Raises:
        InvalidValueError: a rate outside (0, 10 kHz] (naming ``--rate``), an unknown format, or an ``out``
            that is a file or cannot be written (naming ``--out``).
        TrajectoryFormatError: ``path`` missing or not a flip of a schema this flipopt reads.
        RobotDescriptionError: flip.json's robot unknown here, or another description than it was planned with.
        StreamLimitError: the stream beyond the robot's limits at some tick (nothing is written).
    """
    rate = None if rate_hz is None else check_rate(rate_hz)
    if fmt not in FORMATS:
        raise InvalidValueError(f"--format {fmt!r}: give one of {', '.join(FORMATS)}")
    trajectory, record = read_flip(path)
    source = flip_paths(path)[1]
    target = Path(out) if out is not None else source.parent / "export"
    check_out_dir(str(target))
    stream = command_stream(trajectory, StreamRobot.of(recorded_robot(record, robot, source)), rate)
    check = stream.require_within_limits(f"{source} streamed at {stream.rate_hz:g} Hz")
    paths = write_stream(stream, target, fmt)
    return Export(stream, check, tuple(paths), target, rate is None)


def run(args: argparse.Namespace) -> int:
    done = export_flip(args.flip, args.rate, args.format, args.out, args.robot)
    report = Report()
    add_export(report, done)
    report.emit(as_json=args.json, verbose=args.verbose)
    return 0


def add_export(report: Report, done: Export) -> None:
    """The export's lines: what was written, the rate and ticks, the release against the ticks, the gripper's
    commands and the stream's largest ratios to the limits."""
    stream, check = done.stream, done.check
    report.line("wrote", ", ".join(str(p) for p in done.paths))
    source = "the robot description's controller rate" if done.default_rate else "--rate"
    report.line("rate", f"{stream.rate_hz:g} Hz ({source}), robot {stream.robot.name}")
    report.line("ticks", f"{len(stream)}, every {1e3 / stream.rate_hz:g} ms from 0 to {stream.t[-1]:.6g} s")
    tick_s = float(stream.t[stream.release_tick])
    where = ("on tick" if stream.release_on_tick
             else f"{stream.release_offset_s * 1e3:.4g} ms after tick")
    report.line("release", f"{where} {stream.release_tick} (t = {tick_s:.6g} s)")
    report.line("gripper", ", ".join(f"{e.command} to {e.width_m * 1e3:.1f} mm at {e.time_s:.4f} s"
                                     for e in stream.gripper_events))
    report.line("within the limits", "largest ratios by finite differences: " + ", ".join(
        f"{name} {p.ratio:.3f} ({p.joint}, tick {p.index})" for name, p in
        (("position", check.position), ("velocity", check.velocity), ("acceleration", check.acceleration))))
    report.line("sampled", f"velocity {check.sampled_velocity.ratio:.3f} ({check.sampled_velocity.joint}), "
                f"acceleration {check.sampled_acceleration.ratio:.3f} ({check.sampled_acceleration.joint}) of the "
                "limits", detail=True)
    report.facts["export"] = {
        "paths": [str(p) for p in done.paths], "out": str(done.out), "rate_hz": stream.rate_hz,
        "default_rate": done.default_rate, "robot": stream.robot.name, "ticks": len(stream),
        "end_s": float(stream.t[-1]), "release_tick": stream.release_tick,
        "release_offset_s": stream.release_offset_s, "release_on_tick": stream.release_on_tick,
        "gripper_events": [e.to_dict() for e in stream.gripper_events], "check": check.to_dict()}
    add_goal_size(report, done)


def add_goal_size(report: Report, done: Export) -> None:
    """trajectory.yaml's size, and whether ``ros2 action send_goal`` can take it as one argument."""
    goal = next((p for p in done.paths if p.name == "trajectory.yaml"), None)
    if goal is None:
        return
    size = goal.stat().st_size
    fits = size <= ARG_MAX_BYTES
    report.line("trajectory.yaml", f"{size / 1024:.0f} KiB" + ("" if fits else (
        f", above the {ARG_MAX_BYTES // 1024} KiB one shell argument takes: send it from a script "
        "(docs/exchange-format.md) or export at a lower --rate")))
    report.facts["export"].update(goal_bytes=size, goal_fits_one_argument=fits)
