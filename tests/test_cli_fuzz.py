"""Fuzzing the CLI's argument surface and the file readers (issue #12): no input gives a traceback;
an input that passes every check reaches the work (and, for a few, plans), a file that reads writes
back to the same thing.

The argument fuzz stands the long work (planning, simulating, benchmarking) in with stubs, so each
example costs milliseconds; a few examples of real planning follow at the end.
"""

from __future__ import annotations

import argparse
import contextlib
import io
import json
import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import flipopt.cli as cli
from flipopt.cli.parser import join_negative_numbers
from stubs import replace
from flipopt.box import Box, BoxPose
from flipopt.errors import FlipoptError, ScenarioFileError, TrajectoryFormatError
from flipopt.io import read_flip, read_trajectory_csv, write_flip
from flipopt.io.flipfile import record_to_json, write_trajectory_csv
from flipopt.records import FlipRecord, PredictedLanding, ReleaseState
from flipopt.trajectory import Trajectory

LONG_WORK = ("flipopt.planning.plan_flip", "flipopt.run.run_flip", "flipopt.demo.run_demo",
             "flipopt.bench.run_benchmark", "flipopt.bench.robustness.run_study",
             "flipopt.release.targets.ReleaseTargets.envelope", "flipopt.perception.pipeline.perceive",
             "flipopt.sim.scene.Scene", "flipopt.bench.report.write_page", "flipopt.bench.report.suite_commands")
"""What a command does once its arguments passed every check (each stubbed to raise ReachedWork), stubbed
wherever it is bound (tests/stubs.py)."""

FUZZ = settings(max_examples=300, suppress_health_check=[HealthCheck.function_scoped_fixture,
                                                          HealthCheck.too_slow])


class ReachedWork(Exception):
    """A stub of long work was called: the arguments were accepted."""


@pytest.fixture
def no_long_work(monkeypatch, tmp_path):
    """Long work stubbed; the working directory a fresh temporary one (report writes relative paths)."""
    def refuse(*args, **kwargs):
        raise ReachedWork

    for target in LONG_WORK:
        replace(monkeypatch, target, refuse)
    monkeypatch.chdir(tmp_path)
    (tmp_path / "a_file").write_text("not a directory\n")
    (tmp_path / "a_dir").mkdir()
    return tmp_path


def options_of_every_command() -> dict[str, list[argparse.Action]]:
    parser = cli.build_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return {name: [a for a in command._actions if not isinstance(a, argparse._HelpAction)]
            for name, command in sub.choices.items()}


COMMANDS = options_of_every_command()

NUMBERS = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True).map(repr),
    st.integers(min_value=-10**30, max_value=10**30).map(str),
    st.sampled_from(["0", "-0", "1e308", "-1e308", "1e-320", "inf", "-inf", "nan", "0.55", "0.1", "-1", "2"]),
)
WORDS = st.one_of(
    st.sampled_from(["auto", "opt", "ik", "ruckig", "drake-kto", "quarter", "half", "three-quarter", "paper_table1",
                     "random100", "iiwa14_wsg50", "serial", "process", "dask", "min-area-rect", "corners", "yes",
                     "no", "envelope", "a_file", "a_file/sub", "a_dir", "missing/x.csv", "a_dir/flip.csv", "", "-",
                     "--", "x=1", "1,2,,3", "ik,,opt"]),
    st.text(max_size=12),
)
VALUES = st.one_of(NUMBERS, WORDS)


@st.composite
def argvs(draw) -> list[str]:
    """A command and a sequence of its options (right or wrong values, some repeated or missing),
    with a stray token now and then."""
    command = draw(st.sampled_from(sorted(COMMANDS)))
    argv = [command]
    actions = COMMANDS[command]
    for _ in range(draw(st.integers(0, 8))):
        action = draw(st.sampled_from(actions))
        if not action.option_strings:  # a positional
            argv.append(draw(VALUES))
            continue
        flag = action.option_strings[-1]
        if action.nargs == 0:
            argv.append(flag)
        elif draw(st.booleans()):
            argv.append(f"{flag}={draw(VALUES)}")
        else:
            argv += [flag, *draw(st.lists(VALUES, min_size=1, max_size=3 if action.nargs == "+" else 1))]
    if draw(st.integers(0, 9)) == 0:
        argv.insert(draw(st.integers(0, len(argv))), draw(VALUES))
    return argv


def outcome(argv: list[str], capsys) -> tuple[str, int, str]:
    """("work" | "exit", status, stderr) of the CLI on ``argv``; any other exception escapes."""
    try:
        status = cli.main(argv)
    except ReachedWork:
        return "work", 0, capsys.readouterr().err
    except SystemExit as exc:  # argparse: usage errors (2) and --help (0)
        status = int(exc.code or 0)
    return "exit", status, capsys.readouterr().err


@FUZZ
@given(argv=argvs())
def test_no_argument_list_gives_a_traceback(argv, no_long_work, capsys):
    kind, status, err = outcome(argv, capsys)
    assert "Traceback" not in err
    if kind == "work":  # what reached the work passed the checks that can be made before it
        args = cli.build_parser().parse_args(join_negative_numbers(argv))
        for name in ("out", "results"):
            value = getattr(args, name, None)
            if value is not None:
                assert not any(p.is_file() for p in (Path(value), *Path(value).parents)), argv
        seed, noise = getattr(args, "seed", None), getattr(args, "noise", None)
        assert seed is None or seed >= 0, argv
        assert noise is None or (math.isfinite(noise) and 0 <= noise), argv
    if kind == "exit" and status != 0:
        assert status == 2, (argv, err)
        assert err.strip(), argv
        if "usage:" not in err:  # a flipopt error: one line naming the command
            assert len(err.strip().splitlines()) == 1 and err.startswith(f"flipopt {argv[0]}"), (argv, err)


@FUZZ
@given(x=NUMBERS, y=NUMBERS, yaw=NUMBERS, sim=st.booleans(), noise=st.none() | NUMBERS, seed=st.none() | NUMBERS)
def test_an_accepted_flip_reaches_planning_with_a_finite_pose(x, y, yaw, sim, noise, seed, no_long_work, capsys,
                                                             monkeypatch):
    asked = {}

    def plan(box_pose, **kwargs):
        asked["pose"] = box_pose
        raise ReachedWork

    replace(monkeypatch, "flipopt.planning.plan_flip", plan)
    argv = ["flip", f"--x={x}", f"--y={y}", f"--yaw={yaw}", "--planner", "ik", "--out", "out"]
    argv += ["--sim"] * sim + [f"--noise={noise}"] * (noise is not None) + [f"--seed={seed}"] * (seed is not None)
    kind, status, err = outcome(argv, capsys)
    assert "Traceback" not in err
    if kind == "work":
        assert (noise is None and seed is None) or sim
        if not sim:
            assert all(math.isfinite(v) for v in asked["pose"])
    else:
        assert status == 2 and len(err.strip().splitlines()) >= 1


# ----- the readers ----------------------------------------------------------------------------------


def good_trajectory(n: int = 6) -> Trajectory:
    t = np.linspace(0.0, 0.5, n)
    q = np.outer(t, np.arange(1, 8)) * 0.1
    return Trajectory(t=t, q=q, qd=np.tile(np.arange(1, 8) * 0.1, (n, 1)), qdd=np.zeros((n, 7)),
                      gripper=np.full(n, 0.05), phase=("grasp",) * 3 + ("toss",) * (n - 3), release_time=0.3)


def good_record() -> FlipRecord:
    return FlipRecord(planner="fuzz", robot_name="iiwa14_wsg50", T_world_base=np.eye(4), table_height=0.0, box=Box(),
                      box_pose=BoxPose(0.55, 0.0, 0.2), T_link7_box=np.eye(4),
                      release=ReleaseState([0.5, 0.0, 0.5], [0.0, 0.0, 1.0], [0.0, 5.0, 0.0]),
                      predicted_landing=PredictedLanding(time=0.9, tilt_deg=5.0, window_deg=(0.0, 20.0),
                                                         xy=[0.6, 0.0]))


def mutated_text(draw, text: str) -> str:
    """``text`` with a few edits: a field replaced, a line dropped or doubled, characters inserted or
    deleted, or cut short."""
    lines = text.split("\n")
    for _ in range(draw(st.integers(1, 3))):
        kind = draw(st.sampled_from(["field", "drop", "double", "insert", "delete", "cut"]))
        i = draw(st.integers(0, max(0, len(lines) - 1)))
        if kind == "field" and lines[i]:
            cells = lines[i].split(",")
            j = draw(st.integers(0, len(cells) - 1))
            cells[j] = draw(VALUES)
            lines[i] = ",".join(cells)
        elif kind == "drop" and len(lines) > 1:
            del lines[i]
        elif kind == "double":
            lines.insert(i, lines[i])
        elif kind == "insert":
            k = draw(st.integers(0, len(lines[i])))
            lines[i] = lines[i][:k] + draw(st.text(max_size=4)) + lines[i][k:]
        elif kind == "delete" and lines[i]:
            k = draw(st.integers(0, len(lines[i]) - 1))
            lines[i] = lines[i][:k] + lines[i][k + 1:]
        elif kind == "cut":
            lines = lines[:i + 1]
            lines[-1] = lines[-1][:draw(st.integers(0, len(lines[-1])))]
    return "\n".join(lines)


@FUZZ
@given(data=st.data(), as_bytes=st.binary(max_size=40), raw=st.booleans())
def test_a_csv_reads_and_writes_back_the_same_or_is_a_format_error(data, as_bytes, raw, tmp_path):
    path = tmp_path / "fuzz.csv"
    write_trajectory_csv(path, good_trajectory())
    if raw:
        path.write_bytes(path.read_bytes()[:data.draw(st.integers(0, 400))] + as_bytes)
    else:
        path.write_text(mutated_text(data.draw, path.read_text()), encoding="utf-8")
    try:
        trajectory = read_trajectory_csv(path)
    except TrajectoryFormatError:
        return
    again = tmp_path / "again.csv"
    write_trajectory_csv(again, trajectory)
    back = read_trajectory_csv(again)
    assert np.array_equal(back.as_table(), trajectory.as_table()) and back.phase == trajectory.phase


JSON_VALUES = st.recursive(
    st.none() | st.booleans() | st.integers(-10**20, 10**20) | st.floats(allow_nan=False) | st.text(max_size=8),
    lambda inner: st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=6), inner, max_size=3),
    max_leaves=8,
)


def paths_in(doc, prefix=()) -> list[tuple]:
    found = [prefix] if prefix else []
    if isinstance(doc, dict):
        for key, value in doc.items():
            found += paths_in(value, prefix + (key,))
    elif isinstance(doc, list):
        for i, value in enumerate(doc):
            found += paths_in(value, prefix + (i,))
    return found


@FUZZ
@given(data=st.data())
def test_a_flip_json_reads_and_writes_back_the_same_or_is_a_format_error(data, tmp_path):
    _, json_path = write_flip(tmp_path / "in", good_trajectory(), good_record())
    doc = json.loads(json_path.read_text())
    for _ in range(data.draw(st.integers(1, 3))):
        where = data.draw(st.sampled_from(paths_in(doc)))
        parent = doc
        for key in where[:-1]:
            parent = parent[key]
        if data.draw(st.booleans()) and isinstance(parent, dict):
            del parent[where[-1]]
        else:
            parent[where[-1]] = data.draw(JSON_VALUES)
        if not paths_in(doc):
            break
    text = json.dumps(doc) if data.draw(st.booleans()) else mutated_text(data.draw, json.dumps(doc, indent=1))
    json_path.write_text(text, encoding="utf-8")
    try:
        trajectory, record = read_flip(json_path)
    except TrajectoryFormatError:
        return
    _, again = write_flip(tmp_path / "out", trajectory, record)
    trajectory_back, record_back = read_flip(again)
    assert record_to_json(record_back, trajectory_back.release_time) == record_to_json(record, trajectory.release_time)
    assert np.array_equal(trajectory_back.as_table(), trajectory.as_table())


PROBLEM_TOML = Path(__file__).resolve().parents[1] / "problems" / "paper_table1.toml"


@FUZZ
@given(data=st.data(), as_bytes=st.binary(max_size=40), raw=st.booleans())
def test_a_problem_toml_loads_with_poses_the_planner_can_take_or_is_a_scenario_error(data, as_bytes, raw, robot,
                                                                                      tmp_path):
    from flipopt.grasp import plan_grasp

    path = tmp_path / "fuzz.toml"
    text = PROBLEM_TOML.read_text(encoding="utf-8")
    if raw:
        path.write_bytes(text.encode()[:data.draw(st.integers(0, 600))] + as_bytes)
    else:
        path.write_text(mutated_text(data.draw, text).replace(",", " = ", data.draw(st.integers(0, 1))),
                        encoding="utf-8")
    try:
        problems = load(path)
    except ScenarioFileError:
        return
    problems.base.flip_spec()
    for _, pose in problems.poses:
        try:
            plan_grasp(problems.base.box, pose, robot, table_height=problems.base.table_height)
        except FlipoptError:
            pass  # refused with a typed error (too tall, out of reach): the planner is never handed it


def load(path):
    from flipopt.scenario import load_problem_set

    return load_problem_set(path)


# ----- a few accepted inputs, planned for real ------------------------------------------------------


@settings(max_examples=2)
@given(radius=st.floats(0.45, 0.78), azimuth=st.floats(-2.3, 2.3), yaw=st.floats(-10.0, 10.0))
def test_an_accepted_pose_plans_and_its_files_read_back(radius, azimuth, yaw, tmp_path_factory):
    out = tmp_path_factory.mktemp("plan")
    argv = ["flip", f"--x={radius * math.cos(azimuth)!r}", f"--y={radius * math.sin(azimuth)!r}", f"--yaw={yaw!r}",
            "--planner", "ik", "--out", str(out)]
    stderr = io.StringIO()
    with contextlib.redirect_stderr(stderr), contextlib.redirect_stdout(io.StringIO()):
        status = cli.main(argv)
    err = stderr.getvalue()
    assert "Traceback" not in err
    assert status == 0, err  # inside the band where the IK finds picks (docs/problem-sets.md), every pose plans
    _, record = read_flip(out)
    assert record.box_pose == BoxPose(radius * math.cos(azimuth), radius * math.sin(azimuth), yaw)
