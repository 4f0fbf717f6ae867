"""Fixed-rate command streams (issue #31, item 1): ``flipopt export`` and :mod:`flipopt.io.streams`.

A quarter flip, a half flip and a flip to a place of the iiwa (planned once for the module), and one Panda
flip: the ticks, the plan's own interpolant at them, the check by finite differences (and that it refuses a
flip made too fast), the files read back (the rosbag2 with ``rosbags``, the goal YAML, the CSV), and the bad
inputs refused with nothing left behind.

(No ``__init__.py`` here: a test package named ``io`` would shadow the standard library's.)
"""

from __future__ import annotations

import csv
import json
import math
import os
from pathlib import Path

import numpy as np
import pytest

import flipopt
import flipopt.cli as cli
from flipopt.errors import InvalidValueError, RobotDescriptionError, StreamLimitError, TrajectoryFormatError
from flipopt.io import read_flip, write_flip
from flipopt.io.streams import (
    BAG_DIR,
    GRIPPER_TOPIC,
    TRAJECTORY_TOPIC,
    StreamRobot,
    command_stream,
    stream_csv_header,
    write_stream,
)
from flipopt.robot.model import RobotDescription, RobotModel
from flipopt.trajectory import Trajectory

try:  # the goal is JSON too: without PyYAML it is parsed as JSON only
    import yaml
except ImportError:  # pragma: no cover - PyYAML is installed where the tests run
    yaml = None

POSE = (0.6, 0.1, 0.3)
FLIPS = {"quarter": {"flip": "quarter"}, "half": {"flip": "half"}, "place": {"land_at": (0.55, 0.3)}}
RATES = (1000.0, 500.0, 200.0)


NAMES = ("quarter", "half", pytest.param("place", marks=pytest.mark.slow))
"""The flips the tests parametrize over: a flip to a place solves releases of its own (about 20 s the first
time on a machine), so its cases run with the slower tests."""


class _Planned(dict):
    """Each flip's trajectory and the folder its flip.csv + flip.json are written to, planned on first use."""

    def __init__(self, factory: pytest.TempPathFactory):
        super().__init__()
        self.factory = factory

    def __missing__(self, name: str) -> tuple[Trajectory, Path]:
        plan = flipopt.plan_flip(POSE, **FLIPS[name])
        folder = self.factory.mktemp(name)
        plan.write(folder)
        self[name] = (plan.trajectory, folder)
        return self[name]


@pytest.fixture(scope="module")
def flips(tmp_path_factory) -> dict[str, tuple[Trajectory, Path]]:
    return _Planned(tmp_path_factory)


@pytest.fixture(scope="module")
def iiwa() -> StreamRobot:
    return StreamRobot.of(RobotModel())


def _ticks_inside(trajectory: Trajectory, t: np.ndarray) -> np.ndarray:
    return t[t <= trajectory.t[-1]]


# ----- the stream -----------------------------------------------------------------------------------------


@pytest.mark.parametrize("rate", RATES)
@pytest.mark.parametrize("name", NAMES)
def test_ticks_lie_exactly_one_over_the_rate_apart_and_hold_the_plans_interpolant(flips, iiwa, name, rate):
    trajectory, _ = flips[name]
    stream = command_stream(trajectory, iiwa, rate)
    n = len(stream)
    assert np.array_equal(stream.t, np.arange(n) / rate)
    end = float(trajectory.t[-1])
    assert stream.t[0] == 0.0 and stream.t[-1] >= end > stream.t[-2]  # to the end of the brake, no further
    inside = _ticks_inside(trajectory, stream.t)
    plan = trajectory.at_times(inside)
    k = len(inside)
    assert np.abs(stream.q[:k] - plan.q).max() <= 1e-12
    assert np.abs(stream.qd[:k] - plan.qd).max() <= 1e-12
    assert np.abs(stream.qdd[:k] - plan.qdd).max() <= 1e-12
    assert np.array_equal(stream.q[k:], np.broadcast_to(trajectory.q[-1], stream.q[k:].shape))  # holds the end
    release = trajectory.require_release()
    assert stream.t[stream.release_tick] <= release + 1e-9 < stream.t[stream.release_tick] + 1 / rate
    assert stream.release_offset_s == pytest.approx(release - stream.t[stream.release_tick], abs=1e-12)
    assert stream.joint_names == RobotModel().limits.names


@pytest.mark.parametrize("rate", RATES)
@pytest.mark.parametrize("name", NAMES)
def test_every_stream_is_within_the_limits_by_finite_differences(flips, iiwa, name, rate):
    trajectory, _ = flips[name]
    stream = command_stream(trajectory, iiwa, rate)
    check = stream.require_within_limits()
    limits, slack = iiwa.limits, 1 + 1e-6
    velocity = np.diff(stream.q, axis=0) * rate  # what a position-only driver commands, computed here again
    acceleration = np.diff(stream.q, n=2, axis=0) * rate**2
    assert np.all(stream.q >= limits.lower - 1e-9) and np.all(stream.q <= limits.upper + 1e-9)
    assert np.all(np.abs(velocity) <= limits.velocity * slack)
    assert np.all(np.abs(acceleration) <= limits.acceleration * slack)
    assert check.velocity.ratio == pytest.approx(np.max(np.abs(velocity) / limits.velocity), rel=1e-12)
    assert check.acceleration.ratio == pytest.approx(np.max(np.abs(acceleration) / limits.acceleration), rel=1e-12)
    assert check.sampled_velocity.ratio == pytest.approx(np.max(np.abs(stream.qd) / limits.velocity), rel=1e-12)


def _faster(trajectory: Trajectory, factor: float) -> Trajectory:
    """``trajectory`` played ``factor`` times faster: the same path, times divided by it (qd times it, qdd
    times its square)."""
    return Trajectory(t=trajectory.t / factor, q=trajectory.q, qd=trajectory.qd * factor,
                      qdd=trajectory.qdd * factor**2, gripper=trajectory.gripper, phase=trajectory.phase,
                      release_time=trajectory.require_release() / factor)


def test_a_flip_made_too_fast_is_refused_naming_joint_quantity_tick_and_time(flips, iiwa, tmp_path):
    trajectory, folder = flips["quarter"]
    stream = command_stream(_faster(trajectory, 1.25), iiwa, 1000.0)
    assert not stream.check().within
    with pytest.raises(StreamLimitError) as caught:
        stream.require_within_limits()
    error = caught.value
    assert error.joint in iiwa.joint_names and error.quantity in ("velocity", "acceleration")
    assert error.time_s == stream.t[error.tick] and abs(error.value) > abs(error.limit)
    assert f"tick {error.tick}" in str(error) and error.joint in str(error)
    # the file of such a flip is refused by export, and nothing is written
    fast = tmp_path / "fast"
    write_flip(fast, _faster(trajectory, 1.25), read_flip(folder)[1])
    with pytest.raises(StreamLimitError):
        flipopt.export_flip(fast, rate_hz=1000)
    assert not (fast / "export").exists()


def test_the_gripper_commands_come_from_the_gripper_column(flips, iiwa):
    trajectory, _ = flips["quarter"]
    events = command_stream(trajectory, iiwa, 1000.0).gripper_events
    assert [e.command for e in events] == ["move", "grasp", "open"]
    move, grasp, release = events
    assert move.time_s == 0.0 and move.width_m == trajectory.gripper[0]
    first_change = int(np.flatnonzero(np.diff(trajectory.gripper))[0]) + 1
    assert grasp.time_s == trajectory.t[first_change] and grasp.width_m == trajectory.gripper.min()
    assert release.time_s == pytest.approx(trajectory.require_release(), abs=1e-12)
    assert release.width_m == trajectory.gripper[-1]
    gripper = _gripper_table("iiwa14_wsg50")
    assert all(e.speed_m_s == 2 * gripper["finger_speed"] and e.force_n == 2 * gripper["finger_force"] for e in events)


def _gripper_table(robot: str) -> dict:
    """The ``[gripper]`` table of the robot's robot.toml, read here on its own."""
    import tomllib

    return tomllib.loads(RobotDescription.load(robot).toml_path.read_text())["gripper"]


def test_rates_outside_0_to_10_khz_are_refused_naming_the_option(flips, iiwa, capsys):
    trajectory, folder = flips["quarter"]
    for rate in (0, -5, math.nan, math.inf, 20000, 10000.5, 1e-12):
        with pytest.raises(InvalidValueError, match="--rate"):
            command_stream(trajectory, iiwa, rate)
        with pytest.raises(InvalidValueError, match="--rate"):
            flipopt.export_flip(folder, rate_hz=rate, out=folder / "never")
        assert cli.main(["export", str(folder), f"--rate={rate}", "--out", str(folder / "never")]) == 2
        err = capsys.readouterr().err
        assert err.startswith("flipopt export: error: --rate") and len(err.strip().splitlines()) == 1
    assert not (folder / "never").exists()
    assert len(command_stream(trajectory, iiwa, 10000.0)) == math.ceil(trajectory.t[-1] * 10000) + 1


# ----- the files ------------------------------------------------------------------------------------------


@pytest.mark.parametrize("rate", RATES)
@pytest.mark.parametrize("name", NAMES)
def test_the_rosbag2_reads_back_with_rosbags(flips, name, rate, tmp_path):
    from rosbags.rosbag2 import Reader
    from rosbags.typesys import Stores, get_typestore

    trajectory, folder = flips[name]
    done = flipopt.export_flip(folder, rate_hz=rate, fmt="ros2", out=tmp_path / "out")
    store = get_typestore(Stores.ROS2_JAZZY)
    with Reader(tmp_path / "out" / BAG_DIR) as reader:
        topics = {c.topic: c.msgtype for c in reader.connections}
        assert topics == {TRAJECTORY_TOPIC: "trajectory_msgs/msg/JointTrajectory", GRIPPER_TOPIC: "std_msgs/msg/String"}
        messages = [(c.topic, stamp, store.deserialize_cdr(raw, c.msgtype)) for c, stamp, raw in reader.messages()]
    trajectories = [m for topic, _, m in messages if topic == TRAJECTORY_TOPIC]
    assert len(trajectories) == 1
    message = trajectories[0]
    assert list(message.joint_names) == list(RobotModel().limits.names)
    ns = np.array([p.time_from_start.sec * 10**9 + p.time_from_start.nanosec for p in message.points])
    assert ns[0] == 0 and np.all(np.abs(np.diff(ns) - 1e9 / rate) <= 1)  # the rate, to the nanosecond
    assert 1e9 / np.mean(np.diff(ns)) == pytest.approx(rate, rel=1e-9)
    positions = np.array([p.positions for p in message.points])
    inside = _ticks_inside(trajectory, done.stream.t)
    assert len(positions) == len(done.stream)
    assert np.abs(positions[: len(inside)] - trajectory.at_times(inside).q).max() <= 1e-9  # every point, the plan
    assert np.abs(positions[len(inside):] - trajectory.q[-1]).max() <= 1e-9
    assert np.array_equal(np.array([p.velocities for p in message.points]), done.stream.qd)
    assert np.array_equal(np.array([p.accelerations for p in message.points]), done.stream.qdd)
    commands = [(stamp, json.loads(m.data)) for topic, stamp, m in messages if topic == GRIPPER_TOPIC]
    assert [c for _, c in commands] == [e.to_dict() for e in done.stream.gripper_events]
    assert [stamp for stamp, _ in commands] == [round(e.time_s * 1e9) for e in done.stream.gripper_events]


@pytest.mark.parametrize("name", NAMES)
def test_the_goal_yaml_parses_into_the_same_points(flips, name, tmp_path):
    _, folder = flips[name]
    done = flipopt.export_flip(folder, rate_hz=200, fmt="ros2", out=tmp_path)
    text = (tmp_path / "trajectory.yaml").read_text()
    documents = [json.loads(text)] + ([yaml.safe_load(text)] if yaml is not None else [])  # PyYAML: what ros2 reads
    for goal in documents:
        assert set(goal) == {"trajectory"}
        points = goal["trajectory"]["points"]
        assert goal["trajectory"]["joint_names"] == list(done.stream.joint_names)
        assert len(points) == len(done.stream)
        for key, values in (("positions", done.stream.q), ("velocities", done.stream.qd),
                            ("accelerations", done.stream.qdd)):
            parsed = np.array([p[key] for p in points])
            assert parsed.dtype == float and np.array_equal(parsed, values), key  # lossless, floats to YAML 1.1 too
        ns = [p["time_from_start"]["sec"] * 10**9 + p["time_from_start"]["nanosec"] for p in points]
        assert ns == [round(k * 1e9 / 200) for k in range(len(done.stream))]


@pytest.mark.parametrize("name", NAMES)
def test_the_csv_reads_back(flips, name, tmp_path):
    _, folder = flips[name]
    done = flipopt.export_flip(folder, rate_hz=200, fmt="csv", out=tmp_path)
    assert sorted(p.name for p in done.paths) == ["gripper.csv", "stream.csv"] and not (tmp_path / BAG_DIR).exists()
    with open(tmp_path / "stream.csv", newline="") as f:
        rows = list(csv.reader(f))
    names = done.stream.joint_names
    assert rows[0] == stream_csv_header(names) and rows[0][:4] == ["t", f"{names[0]}_pos", f"{names[0]}_vel",
                                                                   f"{names[0]}_acc"]
    table = np.array(rows[1:], dtype=float)
    assert np.array_equal(table[:, 0], done.stream.t)
    assert np.array_equal(table[:, 1::3], done.stream.q)  # full precision: bit-identical
    assert np.array_equal(table[:, 2::3], done.stream.qd)
    assert np.array_equal(table[:, 3::3], done.stream.qdd)
    with open(tmp_path / "gripper.csv", newline="") as f:
        events = list(csv.DictReader(f))
    assert [{k: (v if k == "command" else float(v)) for k, v in e.items()} for e in events] == [
        e.to_dict() for e in done.stream.gripper_events]


def test_the_command_prints_what_it_wrote_and_the_check(flips, tmp_path, capsys):
    _, folder = flips["half"]
    assert cli.main(["export", str(folder / "flip.json"), "--out", str(tmp_path / "a")]) == 0
    text = capsys.readouterr().out
    assert "rate: 1000 Hz (the robot description's controller rate)" in text
    assert "release:" in text and "largest ratios by finite differences" in text
    assert all((tmp_path / "a" / n).exists() for n in ("stream.csv", "gripper.csv", "trajectory.yaml", BAG_DIR))
    assert cli.main(["export", str(folder), "--rate", "200", "--format", "csv", "--out", str(tmp_path / "b"),
                     "--json"]) == 0
    facts = json.loads(capsys.readouterr().out)["export"]
    assert facts["rate_hz"] == 200 and facts["ticks"] == len(command_stream(read_flip(folder)[0], RobotModel(), 200))
    assert facts["check"]["velocity_fd"]["ratio"] <= 1 and {e["command"] for e in facts["gripper_events"]} == {
        "move", "grasp", "open"}
    assert sorted(os.listdir(tmp_path / "b")) == ["gripper.csv", "stream.csv"]


def test_the_default_out_is_export_beside_flip_json(flips, tmp_path):
    trajectory, folder = flips["quarter"]
    copy = tmp_path / "flip"
    write_flip(copy, trajectory, read_flip(folder)[1])
    done = flipopt.export_flip(copy / "flip.csv", fmt="csv")
    assert done.out == copy / "export" and (copy / "export" / "stream.csv").is_file()


# ----- bad inputs, and nothing half-written ----------------------------------------------------------


def test_a_missing_file_or_another_schema_is_refused(flips, tmp_path):
    with pytest.raises(TrajectoryFormatError, match="no such file"):
        flipopt.export_flip(tmp_path / "nothing.json")
    trajectory, folder = flips["quarter"]
    other = tmp_path / "other"
    write_flip(other, trajectory, read_flip(folder)[1])
    doc = json.loads((other / "flip.json").read_text())
    (other / "flip.json").write_text(json.dumps({**doc, "schema": "flipopt.flip/99"}))
    with pytest.raises(TrajectoryFormatError, match="schema"):
        flipopt.export_flip(other)
    assert cli.main(["export", str(other)]) == 2
    assert not (other / "export").exists()


def test_an_out_that_is_a_file_or_below_one_is_refused(flips, tmp_path):
    _, folder = flips["quarter"]
    a_file = tmp_path / "a_file"
    a_file.write_text("not a directory\n")
    for out in (a_file, a_file / "below"):
        with pytest.raises(InvalidValueError, match="--out"):
            flipopt.export_flip(folder, out=out)
        assert cli.main(["export", str(folder), "--out", str(out)]) == 2
    assert a_file.read_text() == "not a directory\n"


def test_an_out_that_cannot_be_written_is_refused_with_nothing_left(flips, tmp_path):
    _, folder = flips["quarter"]
    locked = tmp_path / "locked"
    locked.mkdir()
    locked.chmod(0o500)
    try:
        if not os.access(locked, os.W_OK):
            with pytest.raises(InvalidValueError, match=r"--out .*not writable"):
                flipopt.export_flip(folder, out=locked)
            with pytest.raises(InvalidValueError, match="--out"):
                flipopt.export_flip(folder, out=locked / "sub")
            assert os.listdir(locked) == []
        elif Path("/proc").is_dir():  # root writes a read-only directory; nobody makes one in /proc
            with pytest.raises(InvalidValueError, match="--out /proc/flipopt-export: cannot make the directory"):
                flipopt.export_flip(folder, out="/proc/flipopt-export")
        else:
            pytest.skip("running as root without /proc: a read-only directory stays writable "
                        "(test_an_out_that_is_a_file_or_below_one_is_refused covers --out for root)")
    finally:
        locked.chmod(0o700)


def test_a_failure_while_writing_leaves_nothing_behind(flips, iiwa, tmp_path, monkeypatch):
    import flipopt.io.streams as streams

    trajectory, _ = flips["quarter"]
    stream = command_stream(trajectory, iiwa, 500.0)
    out = tmp_path / "out"
    write_stream(stream, out, "all")
    before = {p.name: p.stat().st_mtime_ns for p in out.iterdir()}
    (out / "stream.csv").write_text("the old one\n")

    def half_a_bag(stream, bag):
        bag.mkdir()
        (bag / "metadata.yaml").write_text("half\n")
        raise OSError("disk full")

    monkeypatch.setattr(streams, "write_bag", half_a_bag)
    with pytest.raises(OSError, match="disk full"):
        write_stream(stream, out, "all")
    assert sorted(p.name for p in out.iterdir()) == sorted(before)  # no temporary file or directory left
    assert (out / "stream.csv").read_text() == "the old one\n"  # nothing replaced
    assert (out / BAG_DIR / "metadata.yaml").read_text() != "half\n"


# ----- another robot ----------------------------------------------------------------------------------------


@pytest.mark.slow
def test_a_panda_flip_exports_with_its_joint_names_at_its_controller_rate(tmp_path):
    from rosbags.rosbag2 import Reader
    from rosbags.typesys import Stores, get_typestore

    plan = flipopt.plan_flip((0.5, 0.0, 0.0), robot="panda")
    plan.write(tmp_path / "flip")
    done = flipopt.export_flip(tmp_path / "flip", out=tmp_path / "out")
    names = tuple(f"panda_joint{j}" for j in range(1, 8))
    assert done.default_rate and done.stream.rate_hz == 1000.0 == RobotDescription.load("panda").controller_rate_hz
    assert done.stream.joint_names == names and done.check.within
    assert (tmp_path / "out" / "stream.csv").read_text().split("\n", 1)[0].split(",")[1:4] == [
        "panda_joint1_pos", "panda_joint1_vel", "panda_joint1_acc"]
    store = get_typestore(Stores.ROS2_JAZZY)
    with Reader(tmp_path / "out" / BAG_DIR) as reader:
        connection = next(c for c in reader.connections if c.topic == TRAJECTORY_TOPIC)
        message = store.deserialize_cdr(next(raw for _, _, raw in reader.messages([connection])), connection.msgtype)
    assert tuple(message.joint_names) == names
    with pytest.raises(RobotDescriptionError, match="planned for robot 'panda'"):  # play's lookup, reused
        flipopt.export_flip(tmp_path / "flip", out=tmp_path / "never", robot="iiwa14_wsg50")
    assert not (tmp_path / "never").exists()
    gripper = _gripper_table("panda")
    assert {(e.speed_m_s, e.force_n) for e in done.stream.gripper_events} == {
        (2 * gripper["finger_speed"], 2 * gripper["finger_force"])}
