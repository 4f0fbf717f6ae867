"""Issue #12's battery of bad inputs: each is a one-line error naming the input, a non-zero exit, no
traceback, and is refused before any long work (planning, building the simulated cell)."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

import flipopt.cli as cli
from flipopt.cli.parser import join_negative_numbers
from stubs import replace
from flipopt.box import Box, BoxPose
from flipopt.errors import (
    InvalidValueError,
    ScenarioFileError,
    TrajectoryFormatError,
    TrajectoryLimitError,
    UnreachableError,
)
from flipopt.io import write_flip
from flipopt.runtime.files import write_atomically
from flipopt.records import FlipRecord, PredictedLanding, ReleaseState
from flipopt.trajectory import Trajectory, first_limit_violation

PROJECT = Path(__file__).resolve().parents[1]


class ReachedWork(Exception):
    """Raised by a stub standing in for long work: the input got past every check."""


def stub_work(monkeypatch, *targets: str) -> None:
    """Replace each dotted ``module.attribute`` with a function raising ReachedWork, wherever it is bound."""
    def refuse(*args, **kwargs):
        raise ReachedWork

    for target in targets:
        replace(monkeypatch, target, refuse)


def run(argv: list[str], capsys) -> tuple[int, str]:
    """(exit status, stderr) of the CLI on ``argv``; argparse's own exits count as statuses."""
    try:
        status = cli.main(argv)
    except SystemExit as exc:
        status = int(exc.code or 0)
    return status, capsys.readouterr().err


def assert_one_line_error(status: int, err: str, *named: str) -> None:
    assert status == 2, err
    assert "Traceback" not in err
    assert len(err.strip().splitlines()) == 1, err
    for text in named:
        assert text in err, (text, err)


# ----- poses out of reach ---------------------------------------------------------------------------


@pytest.mark.parametrize("pose", [("1e308", "0"), ("0", "1e308"), ("-1e308", "-1e308"), ("1.3", "0")])
def test_poses_out_of_reach_are_refused_before_any_solver(pose, capsys, monkeypatch, tmp_path, robot):
    from flipopt.grasp import plan_grasp

    plan_grasp(Box(), BoxPose(0.6, 0.0), robot)  # the reach band measured with the IK (and stored) first
    stub_work(monkeypatch, "flipopt.robot.ik.PoseIK.solve")
    status, err = run(["flip", f"--x={pose[0]}", f"--y={pose[1]}", "--out", str(tmp_path)], capsys)
    assert_one_line_error(status, err, "reach")


def test_plan_flip_refuses_a_huge_coordinate_as_unreachable():
    from flipopt.planning import plan_flip

    with pytest.raises(UnreachableError) as info:
        plan_flip((1e308, 0.1, 0.3), planner="ik")
    assert info.value.status == "out_of_reach"


def test_the_measured_reach_holds_every_pose_of_the_random_sets_and_the_817_mm_that_plans(robot):
    from flipopt.grasp import plan_grasp
    from flipopt.scenario import load_problem_set

    problems = load_problem_set("random200")
    for _, pose in problems.poses:
        plan_grasp(problems.base.box, pose, robot)  # no UnreachableError
    plan_grasp(Box(), BoxPose(0.817, 0.0), robot)
    with pytest.raises(UnreachableError):
        plan_grasp(Box(), BoxPose(0.83, 0.0), robot)


def test_a_problem_set_with_a_far_pose_reports_that_pose_as_failed(tmp_path):
    from flipopt.bench import run_benchmark
    from flipopt.scenario import load_problem_set

    path = tmp_path / "far.toml"
    path.write_text('name = "far"\n[box]\nsize = [0.2, 0.05, 0.08]\nmass = 0.2\nfriction = 0.8\n'
                    '[[pose]]\nid = "far"\nx = 1e308\ny = 0.0\n')
    rows = run_benchmark(load_problem_set(path), ["ik"])
    assert [(r.problem_id, r.solved) for r in rows] == [("far", False)]
    assert "UnreachableError" in rows[0].error


# ----- output directories ---------------------------------------------------------------------------


@pytest.mark.parametrize("command", [
    ["flip", "--x", "0.55", "--y", "0"],
    ["flip", "--x", "0.55", "--y", "0", "--sim"],
    ["demo"],
    ["bench", "--problems", "paper_table1"],
    ["robustness", "--poses", "1"],
    ["feasibility", "--margins", "0.9"],
])
@pytest.mark.parametrize("below", [False, True])
def test_an_unusable_out_is_refused_before_planning(command, below, capsys, monkeypatch, tmp_path):
    stub_work(monkeypatch, "flipopt.planning.plan_flip", "flipopt.run.run_flip", "flipopt.demo.run_demo",
              "flipopt.bench.run_benchmark", "flipopt.bench.robustness.run_study",
              "flipopt.release.targets.ReleaseTargets.envelope")
    file = tmp_path / "a_file"
    file.write_text("")
    out = file / "sub" if below else file
    status, err = run([*command, "--out", str(out)], capsys)
    assert_one_line_error(status, err, "--out", str(out))


# ----- noise, seed, margins -------------------------------------------------------------------------


@pytest.mark.parametrize("command, named", [
    (["flip", "--x", "0.55", "--y", "0", "--sim", "--seed=-1"], "--seed"),
    (["perceive", "--x", "0.55", "--y", "0", "--seed=-1"], "--seed"),
    (["flip", "--x", "0.55", "--y", "0", "--sim", "--noise", "0.5"], "--noise"),
    (["perceive", "--x", "0.55", "--y", "0", "--noise", "0.5"], "--noise"),
    (["perceive", "--x", "0.55", "--y", "0", "--noise", "nan"], "--noise"),
    (["perceive", "--x", "0.55", "--y", "0", "--standing"], "--standing"),
    (["feasibility", "--margins=-1"], "--margins"),
    (["feasibility", "--margins", "0"], "--margins"),
])
def test_bad_noise_seed_and_margins_are_named(command, named, capsys, monkeypatch, tmp_path):
    stub_work(monkeypatch, "flipopt.sim.scene.Scene", "flipopt.release.targets.ReleaseTargets.envelope")
    status, err = run([*command, *(["--out", str(tmp_path)] if command[0] == "flip" else [])], capsys)
    assert_one_line_error(status, err, named)


@pytest.mark.parametrize("command, named", [
    (["flip", "--x", "0.55", "--y", "0", "--sim", "--release-delay", "0.1"], "--release-delay"),
    (["flip", "--x", "0.55", "--y", "0", "--sim", "--release-delay=-0.2"], "--release-delay"),
    (["flip", "--x", "0.55", "--y", "0", "--sim", "--grasp-offset", "0.1"], "--grasp-offset"),
    (["bench", "--problems", "paper_table1", "--sim", "--release-delay", "1"], "--release-delay"),
    (["bench", "--problems", "paper_table1", "--sim", "--grasp-offset=-0.15"], "--grasp-offset"),
    (["bench", "--problems", "paper_table1", "--sim", "--release-jitter", "0.05"], "--release-jitter"),
    (["bench", "--problems", "paper_table1", "--sim", "--release-jitter=-0.001"], "--release-jitter"),
    (["bench", "--problems", "paper_table1", "--sim", "--release-delay=0.06", "--release-jitter=0.045"],
     "--release-jitter"),
])
def test_cell_errors_out_of_range_are_named_before_any_work(command, named, capsys, monkeypatch, tmp_path):
    stub_work(monkeypatch, "flipopt.sim.scene.Scene", "flipopt.planning.plan_flip", "flipopt.bench.run_benchmark",
              "flipopt.scenario.load_problem_set")
    status, err = run([*command, "--out", str(tmp_path)], capsys)
    assert_one_line_error(status, err, named)


@pytest.mark.parametrize("option", ["--release-delay", "--grasp-offset"])
def test_cell_errors_must_be_finite(option, capsys):
    status, err = run(["flip", "--x", "0.55", "--y", "0", "--sim", option, "nan"], capsys)
    assert status == 2 and option in err and "finite" in err and "Traceback" not in err


def test_run_flip_refuses_a_grasp_offset_off_the_box_before_the_cell(monkeypatch):
    from flipopt.run import run_flip

    stub_work(monkeypatch, "flipopt.sim.scene.Scene")
    with pytest.raises(InvalidValueError, match="grasp_offset_m"):
        run_flip((0.55, 0.0, 0.0), grasp_offset_m=0.12)


def test_run_flip_refuses_too_much_noise_by_name_before_the_cell(monkeypatch):
    from flipopt.run import run_flip

    stub_work(monkeypatch, "flipopt.sim.scene.Scene")
    with pytest.raises(InvalidValueError, match="noise_sigma"):
        run_flip((0.55, 0.0, 0.0), noise_sigma=0.5)
    with pytest.raises(InvalidValueError, match="seed"):
        run_flip((0.55, 0.0, 0.0), seed=-1)


# ----- options that do nothing in the chosen mode -----------------------------------------------------


@pytest.mark.parametrize("command, named", [
    (["flip", "--x", "0.55", "--y", "0", "--noise", "0.001"], "--noise"),
    (["flip", "--x", "0.55", "--y", "0", "--seed", "3"], "--seed"),
    (["bench", "--problems", "paper_table1", "--no-perception"], "--no-perception"),
    (["flip", "--x", "0.55", "--y", "0", "--release-delay=-0.005"], "--release-delay"),
    (["flip", "--x", "0.55", "--y", "0", "--grasp-offset", "0.005"], "--grasp-offset"),
    (["flip", "--x", "0.55", "--y", "0", "--tracking", "lag"], "--tracking"),
    (["bench", "--problems", "paper_table1", "--release-delay", "0.005"], "--release-delay"),
    (["bench", "--problems", "paper_table1", "--grasp-offset", "0.005"], "--grasp-offset"),
    (["bench", "--problems", "paper_table1", "--tracking", "ideal"], "--tracking"),
    (["bench", "--problems", "paper_table1", "--release-jitter", "0.005"], "--release-jitter"),
    (["bench", "--problems", "paper_table1", "--engine", "mujoco"], "--engine"),
    (["bench", "--problems", "paper_table1", "--sim", "--engine", "bullet"], "--engine bullet"),
    (["report", "--workers", "3"], "--workers"),
    (["report", "--only", "envelope"], "--only"),
])
def test_options_that_would_do_nothing_are_refused(command, named, capsys, monkeypatch, tmp_path):
    stub_work(monkeypatch, "flipopt.planning.plan_flip", "flipopt.bench.run_benchmark")
    status, err = run([*command, *(["--out", str(tmp_path)] if command[0] != "report" else [])], capsys)
    assert_one_line_error(status, err, named)


def test_a_double_dash_given_as_a_value_is_a_usage_error(capsys):
    """argparse strips ``--`` from ``--problems=--`` and leaves no value (a fuzz test found it)."""
    with pytest.raises(SystemExit) as info:
        cli.main(["bench", "--problems", "paper_table1", "--problems=--"])
    assert info.value.code == 2 and "--problems needs a value" in capsys.readouterr().err


# ----- problem files --------------------------------------------------------------------------------


def test_a_problem_toml_that_is_not_utf8_is_named(tmp_path, capsys):
    path = tmp_path / "latin1.toml"
    path.write_bytes('name = "caf\u00e9"\n'.encode("latin-1"))
    with pytest.raises(ScenarioFileError) as info:
        from flipopt.scenario import load_problem_set

        load_problem_set(path)
    assert str(path) in str(info.value) and "UTF-8" in str(info.value)
    status, err = run(["bench", "--problems", str(path), "--out", str(tmp_path / "out")], capsys)
    assert_one_line_error(status, err, str(path))


# ----- play: files and the robot's limits -----------------------------------------------------------


def held_trajectory(n: int = 10, **changes) -> Trajectory:
    """The arm at rest at zero with the gripper open 5 cm, released half-way; ``changes`` override arrays."""
    values = dict(t=np.linspace(0.0, 0.9, n), q=np.zeros((n, 7)), qd=np.zeros((n, 7)), qdd=np.zeros((n, 7)),
                  gripper=np.full(n, 0.05), phase="hold", release_time=0.5)
    values.update(changes)
    return Trajectory(**values)


def record() -> FlipRecord:
    return FlipRecord(planner="test", robot_name="iiwa14_wsg50", T_world_base=np.eye(4), table_height=0.0, box=Box(),
                      box_pose=BoxPose(0.55, 0.0), T_link7_box=np.eye(4),
                      release=ReleaseState([0.5, 0.0, 0.5], [0.0, 0.0, 1.0], [0.0, 5.0, 0.0]),
                      predicted_landing=PredictedLanding(time=0.9, tilt_deg=5.0, window_deg=(0.0, 20.0), xy=[0.6, 0.0]))


def test_a_trajectory_within_the_limits_passes(robot):
    assert first_limit_violation(held_trajectory(), robot.limits, robot.finger_stroke) is None


def limit_cases(robot):
    """(changes to held_trajectory, column, row) of trajectories beyond one limit from row 3 on."""
    q, qd, qdd, gripper = np.zeros((10, 7)), np.zeros((10, 7)), np.zeros((10, 7)), np.full(10, 0.05)
    q[3:, 6] = robot.limits.upper[6] + 0.05
    qd[3:, 1] = -2.0 * robot.limits.velocity[1]
    qdd[3:, 4] = 1.5 * robot.limits.acceleration[4]
    gripper[3:] = 0.5
    return [({"q": q}, "q7"), ({"qd": qd}, "qd2"), ({"qdd": qdd}, "qdd5"), ({"gripper": gripper}, "gripper")]


@pytest.mark.parametrize("case", range(4))
def test_play_names_the_first_limit_violation_before_simulating(case, robot, tmp_path, capsys, monkeypatch):
    changes, column = limit_cases(robot)[case]
    csv_path, _ = write_flip(tmp_path, held_trajectory(**changes), record())
    with pytest.raises(TrajectoryLimitError) as info:
        from flipopt.trajectory import check_within_limits

        check_within_limits(held_trajectory(**changes), robot.limits, robot.finger_stroke)
    assert (info.value.column, info.value.row) == (column, 3)
    assert abs(info.value.value) > abs(info.value.limit)
    stub_work(monkeypatch, "flipopt.sim.scene.Scene")
    status, err = run(["play", str(tmp_path)], capsys)
    assert_one_line_error(status, err, str(csv_path), column, "line 5")


def test_play_names_the_missing_file_the_user_gave(tmp_path, capsys):
    given = tmp_path / "missing" / "flip.csv"
    status, err = run(["play", str(given)], capsys)
    assert_one_line_error(status, err, str(given))
    assert str(given.with_suffix(".json")) not in err


def test_play_of_a_csv_without_its_json_names_the_json(tmp_path, capsys):
    csv_path, json_path = write_flip(tmp_path, held_trajectory(), record())
    json_path.unlink()
    status, err = run(["play", str(csv_path)], capsys)
    assert_one_line_error(status, err, str(json_path))
    with pytest.raises(TrajectoryFormatError):
        from flipopt.io import read_flip

        read_flip(csv_path)


# ----- Ctrl-C ---------------------------------------------------------------------------------------


def test_ctrl_c_is_one_line_and_status_130(capsys, monkeypatch, tmp_path):
    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    replace(monkeypatch, "flipopt.planning.plan_flip", interrupted)
    status, err = run(["flip", "--x", "0.55", "--y", "0", "--out", str(tmp_path)], capsys)
    assert status == cli.INTERRUPTED_STATUS == 130
    assert err.strip() == "flipopt flip: interrupted"


def test_an_interrupt_a_library_turned_into_another_error_is_still_an_interrupt(capsys, monkeypatch, tmp_path):
    """CasADi's C code, interrupted inside a Python callback (OptiSol.value's conversions), returns with the
    KeyboardInterrupt set and Python raises SystemError from it (seen in CI): one line and status 130."""
    def interrupted_in_a_callback(*args, **kwargs):
        try:
            raise KeyboardInterrupt
        except KeyboardInterrupt as exc:
            raise SystemError("<built-in function OptiSol_value> returned a result with an exception set") from exc

    replace(monkeypatch, "flipopt.planning.plan_flip", interrupted_in_a_callback)
    status, err = run(["flip", "--x", "0.55", "--y", "0", "--out", str(tmp_path)], capsys)
    assert status == cli.INTERRUPTED_STATUS and err.strip() == "flipopt flip: interrupted"

    def failed(*args, **kwargs):
        raise SystemError("a real bug")

    replace(monkeypatch, "flipopt.planning.plan_flip", failed)
    with pytest.raises(SystemError, match="a real bug"):  # not an interrupt: it stays a traceback
        cli.main(["flip", "--x", "0.55", "--y", "0", "--out", str(tmp_path)])


def test_the_solvers_interrupt_warning_is_kept_off_stderr():
    import io

    from flipopt.runtime.interrupts import SOLVER_INTERRUPT_WARNING, _WithoutSolverInterruptWarnings

    stream = io.StringIO()
    filtered = _WithoutSolverInterruptWarnings(stream)
    for piece in ["CasADi - 2026 ", SOLVER_INTERRUPT_WARNING, " [ipopt_nlp.cpp:95]\n", "kept\n", "partial"]:
        filtered.write(piece)
    filtered.flush()
    assert stream.getvalue() == "kept\npartial"


def test_an_interrupted_write_leaves_no_temporary_file(tmp_path):
    def chunks():
        yield "half a file\n"
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        write_atomically([(tmp_path / "a.csv", iter(["whole\n"])), (tmp_path / "b.json", chunks())])
    assert list(tmp_path.iterdir()) == []


def _cli_import_s(env: dict) -> float:
    """How long a fresh process takes to import the CLI here and now [s] (a loaded machine takes longer;
    a signal before the CLI runs is Python's, not flipopt's)."""
    started = time.perf_counter()
    subprocess.run([sys.executable, "-c", "import flipopt.cli"], env=env, check=True)
    return time.perf_counter() - started


def test_an_interrupt_lost_while_a_programme_was_built_stops_the_next_solve(robot):
    # CasADi's bindings drop a KeyboardInterrupt raised while they convert an argument (as the programme is
    # built); the SIGINT is still noted, and the next solve raises it instead of running
    from flipopt.runtime import interrupts
    from flipopt.grasp import plan_grasp
    from flipopt.physics import FlipSpec
    from flipopt.problem import FlipProblem, RobotIdentity
    from flipopt.release.programme import ReleaseProgramme

    grasp = plan_grasp(Box(), BoxPose(0.55, 0.1, 0.0), robot)
    problem = FlipProblem.of_grasp(RobotIdentity.of(robot), grasp, FlipSpec("quarter"))
    programme = ReleaseProgramme(robot, problem, in_flight_clearance=False)
    with interrupts.interrupts_noted():
        interrupts._requested.set()  # what the handler left behind when CasADi swallowed its exception
        with pytest.raises(KeyboardInterrupt):
            programme.solve(n_starts=1)


@pytest.mark.parametrize("after_s", [1.0, 5.0])  # starting up; inside the planner's solves (IPOPT catches it)
def test_ctrl_c_during_a_simulated_flip_exits_130_without_a_traceback_or_temporary_file(after_s, tmp_path):
    out = tmp_path / "out"
    # without the release-target store the release programme is solved: the signal lands inside IPOPT
    env = {**os.environ, "PYTHONPATH": str(PROJECT), "FLIPOPT_CACHE_DIR": "off"}
    after_s += _cli_import_s(env)
    process = subprocess.Popen(
        [sys.executable, "-m", "flipopt.cli", "flip", "--x", "0.55", "--y", "0.1", "--sim", "--out", str(out)],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env, cwd=tmp_path,
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))  # a background job's SIGINT is ignored
    time.sleep(after_s)
    process.send_signal(signal.SIGINT)
    _, err = process.communicate(timeout=120)
    assert process.returncode == 130, err
    assert err.strip() == "flipopt flip: interrupted"  # no traceback, no solver's warning
    assert not out.exists() or not [p for p in out.iterdir() if p.suffix == ".tmp"]


# ----- help and parsing -----------------------------------------------------------------------------


def subcommand_parsers():
    import argparse

    parser = cli.build_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return parser, sub.choices


def test_help_opens_for_users_and_shows_every_default():
    parser, commands = subcommand_parsers()
    assert "argument parsing" not in parser.description and "flip" in parser.description
    for name, command in commands.items():
        for action in command._actions:
            if action.default in (None, False, "==SUPPRESS==") or action.help is None:
                continue
            assert "default" in action.help, (name, action.option_strings)


@pytest.mark.parametrize("value", ["-1.5", "-1e-1", "-.5", "-2"])
def test_a_negative_number_may_follow_its_option(value):
    args = cli.build_parser().parse_args(join_negative_numbers(["flip", "--x", "0.5", "--y", value, "--yaw",
                                                                     value]))
    assert args.y == args.yaw == float(value)


def test_yaw_minus_inf_is_named_as_not_finite(capsys):
    status, err = run(["flip", "--x", "0.5", "--y", "0", "--yaw", "-inf"], capsys)
    assert status == 2 and "--yaw" in err and "finite" in err and "Traceback" not in err


def test_importing_pybullet_prints_no_banner():
    code = "from flipopt.sim.scene import import_pybullet; import_pybullet()"
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True,
                            env={**os.environ, "PYTHONPATH": str(PROJECT)})
    assert result.stderr == "" and result.stdout == ""


@pytest.mark.parametrize("out", ["new_dir", "new_dir/deeper", "a_dir", "a_dir/flip.csv", "new_dir/x.json"])
def test_a_usable_out_reaches_planning(out, capsys, monkeypatch, tmp_path):
    stub_work(monkeypatch, "flipopt.planning.plan_flip")
    (tmp_path / "a_dir").mkdir()
    with pytest.raises(ReachedWork):
        cli.main(["flip", "--x", "0.55", "--y", "0", "--out", str(tmp_path / out)])
