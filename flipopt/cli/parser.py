"""The ``flipopt`` command's argument tree: one parser per command, the argument groups several share
(the box's pose, the object, the cell's errors, the executor, the output) and the argument types; the
parsed options carry their command's parser (``command_parser``) for
:func:`flipopt.cli.common.command_line`."""

from __future__ import annotations

import argparse
import importlib
import math
import re
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

DESCRIPTION = ("Plan, check and simulate box flips with a 7-DoF arm and a parallel gripper: a KUKA iiwa 14 with a "
               "WSG-50 (the default), the Franka Panda, or a robot of your own (--robot).")

PLANNER_HELP = "auto (default), opt, ik, ruckig, or drake-kto (the paper's Drake/SNOPT set-up; needs the drake extra)"
DEFAULT_ROBOT = "iiwa14_wsg50"
"""The robot ``--robot`` names by default (:data:`flipopt.robot.model.DEFAULT_ROBOT`; written out here so
that parsing imports no robot model)."""

FLIP_HELP = ("the flip for every pose instead of the set's own: quarter, half, three-quarter or a rotation to "
             "upright [rad]")


# ----- the commands ----------------------------------------------------------------------------------


@dataclass(frozen=True)
class command:  # lower case: it reads as a function (``set_defaults(run=command("flip", "run"))``)
    """The command ``flipopt.cli.<module>.<function>``, imported when it runs.

    The CLI's one lazy import: parsing (``--help``, and every refusal of a bad flag) loads no command
    module, so none of the solvers, the cell or the plotting they import."""

    module: str
    function: str

    def __call__(self, args: argparse.Namespace) -> int:
        status: int = getattr(importlib.import_module(f"flipopt.cli.{self.module}"), self.function)(args)
        return status


# ----- argument types ---------------------------------------------------------------------------------


def finite_float(text: str) -> float:
    """An argparse type: a finite number (``inf`` and ``nan`` are no place on the table)."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a number, got {text!r}") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"must be a finite number, got {text!r}")
    return value


def lengths(count: int) -> Callable[[str], tuple[float, ...]]:
    """An argparse type: ``count`` positive finite lengths joined by commas [m], e.g. ``0.2,0.05,0.08``."""

    def parse(text: str) -> tuple[float, ...]:
        values = offsets(count)(text)
        if not all(v > 0 for v in values):
            raise argparse.ArgumentTypeError(f"lengths must be positive [m], got {text!r}")
        return values

    return parse


def offsets(count: int) -> Callable[[str], tuple[float, ...]]:
    """An argparse type: ``count`` finite lengths of either sign joined by commas [m], e.g. ``0.02,0,0``."""

    def parse(text: str) -> tuple[float, ...]:
        parts = text.split(",")
        if len(parts) != count:
            raise argparse.ArgumentTypeError(f"must be {count} lengths [m] joined by commas, got {text!r}")
        return tuple(finite_float(part) for part in parts)

    return parse


def robot_list(text: str) -> tuple[str, ...]:
    """An argparse type: robots (names in ``robots/`` or paths of descriptions) joined by commas, each once."""
    names = tuple(n.strip() for n in text.split(","))
    if not names or any(not n for n in names):
        raise argparse.ArgumentTypeError(f"must be robots (names or paths) joined by commas, e.g. "
                                         f"{DEFAULT_ROBOT},panda, got {text!r}")
    if len(set(names)) != len(names):
        raise argparse.ArgumentTypeError(f"names a robot twice: {text!r}")
    return names


# ----- argument groups that several commands share ----------------------------------------------------


def add_robot_arguments(parser: argparse.ArgumentParser, *, several: bool = False, recorded: bool = False) -> None:
    """--robot NAME|PATH (``several``: --robots A,B): the robot the command plans for and flies, a
    description's name in ``robots/`` or the path of a ``robot.toml`` (or its folder); ``recorded``: no
    default, the robot a file names (``play``)."""
    group = parser.add_argument_group("robot", "the robot (docs/robots.md); a name in robots/ or the path of a "
                                      "robot.toml or of the folder holding one")
    if several:
        group.add_argument("--robots", type=robot_list, default=None, metavar="NAME|PATH,...",
                           help="comma-separated robots, every planner on each (default: the problem set's [scene] "
                           f"robot, {DEFAULT_ROBOT} unless it names another); the results have a robot column")
    elif recorded:
        group.add_argument("--robot", default=None, metavar="NAME|PATH",
                           help="the description to play on (default: the robot flip.json names, by its name in "
                           "robots/); refused unless its name and description hash are flip.json's")
    else:
        group.add_argument("--robot", default=DEFAULT_ROBOT, metavar="NAME|PATH",
                           help=f"the robot: a name in robots/ or a description's path (default: {DEFAULT_ROBOT})")


def add_box_pose_arguments(parser: argparse.ArgumentParser) -> None:
    """--x, --y (required) and --yaw: where the box lies."""
    parser.epilog = "A negative number may follow its option (--yaw -1.5, --y -1e-1) or be joined to it (--yaw=-1.5)."
    parser.add_argument("--x", type=finite_float, required=True, help="box centre x [m], world frame")
    parser.add_argument("--y", type=finite_float, required=True, help="box centre y [m], world frame")
    parser.add_argument("--yaw", type=finite_float, default=0.0, help="box yaw about world z [rad] (default 0)")


def add_object_arguments(parser: argparse.ArgumentParser, default: str | None) -> None:
    """--object NAME, or a custom --box L,W,H / --cylinder D,L with --mass M (and --friction F); --com-offset."""
    group = parser.add_mutually_exclusive_group()
    group.add_argument("--object", default=None,
                       help="the object to flip, by catalogue name (default: "
                       f"{default or 'the problem set' + chr(39) + 's'}; docs/objects.md lists them)")
    group.add_argument("--box", type=lengths(3), default=None, metavar="L,W,H",
                       help="a custom box lying on the table: its length, width and height [m]; needs --mass")
    group.add_argument("--cylinder", type=lengths(2), default=None, metavar="D,L",
                       help="a custom cylinder lying on its side: its diameter and length [m]; needs --mass")
    parser.add_argument("--mass", type=finite_float, default=None, metavar="KG",
                        help="the custom object's mass [kg] (with --box or --cylinder)")
    parser.add_argument("--friction", type=finite_float, default=None,
                        help="the custom object's Coulomb friction (with --box or --cylinder; default 0.8)")
    parser.add_argument("--com-offset", type=offsets(3), default=None, metavar="X,Y,Z",
                        help="the object's centre of mass off its centre, box frame [m] (non-uniform density; "
                        "any object; write --com-offset=-0.02,0,0 for a negative first; docs/objects.md)")
    parser.set_defaults(default_object=default)


def add_cell_error_arguments(parser: argparse.ArgumentParser) -> None:
    """--release-delay, --grasp-offset, --tracking: the simulated cell's errors (with --sim)."""
    parser.add_argument("--release-delay", type=finite_float, default=None, metavar="SECONDS",
                        help="with --sim: the fingers open this long after the planned release, negative: before "
                        "it; the plan is not told (default 0)")
    parser.add_argument("--grasp-offset", type=finite_float, default=None, metavar="METRES",
                        help="with --sim: grip the box this far off centre along its long edge; the planner is not "
                        "told (default 0)")
    parser.add_argument("--tracking", choices=("ideal", "lag"), default=None,
                        help="with --sim: how the arm follows the plan: ideal, or lag (a model of the iiwa's joint "
                        "position control: docs/simulation.md) (default ideal)")


def add_executor_arguments(parser: argparse.ArgumentParser) -> None:
    """--workers, --executor, --scheduler: where a benchmark's tasks run."""
    parser.add_argument("--workers", type=int, default=1,
                        help="processes to run flips in (default 1); results are the same as a serial run's, but for a "
                             "simulated landing at the edge of what stands (docs/benchmark.md)")
    parser.add_argument("--executor", choices=("serial", "process", "dask"), default=None,
                        help="where tasks run (default: serial for 1 worker, else a local process pool); "
                             "dask needs the extra flipopt[dask]")
    parser.add_argument("--scheduler", default=None, help="with --executor dask: a Dask scheduler's address "
                                                          "(default: a local cluster of --workers processes)")


def add_output_arguments(parser: argparse.ArgumentParser, *, json: bool = True) -> None:
    """--verbose (details: the solver's status, residuals, load times; a run's summary page) and --json
    (one JSON document)."""
    parser.add_argument("--verbose", action="store_true",
                        help="also print the details (how a plan was made; a benchmark's summary page)")
    if json:
        parser.add_argument("--json", action="store_true",
                            help="print one JSON document on stdout with the same facts instead of text")


# ----- the commands -----------------------------------------------------------------------------------

Commands = Any  # argparse's _SubParsersAction (private in typeshed's terms)


def add_demo(sub: Commands) -> None:
    demo_ = sub.add_parser("demo", help="the main job on the built-in default scenario (or a scenario file)")
    demo_.add_argument("--scenario", default=None, help="scenario TOML (default: problems/default.toml)")
    demo_.add_argument("--pose", default=None, help="id of the [[pose]] to use (default: the first)")
    demo_.add_argument("--out", default="out", help="output directory (default: out)")
    demo_.add_argument("--planner", default="auto", help=PLANNER_HELP)
    demo_.add_argument("--no-pictures", action="store_true", help="skip flip.gif and joint_velocities.png")
    add_robot_arguments(demo_)
    add_output_arguments(demo_)
    demo_.set_defaults(run=command("demo", "run"))


def add_flip(sub: Commands) -> None:
    flip_ = sub.add_parser("flip", help="plan a flip of the box at (x, y, yaw) and write flip.csv + flip.json")
    add_box_pose_arguments(flip_)
    flip_.add_argument("--planner", default="auto", help=PLANNER_HELP)
    flip_.add_argument("--flip", default="quarter",
                       help="quarter (default), half, three-quarter, or a rotation to upright [rad]")
    add_object_arguments(flip_, "default-box")
    flip_.add_argument("--land-at", type=finite_float, nargs=2, default=None, metavar=("X", "Y"),
                       help="flip to a place: the box comes to rest standing with its centre at world (X, Y) [m] "
                       "(refused, with the reachable region, where it cannot)")
    flip_.add_argument("--out", default="out", help="output directory (default: out)")
    flip_.add_argument("--sim", action="store_true",
                       help="perceive, plan, simulate and judge in the PyBullet cell; flip.json gets sim and timings")
    flip_.add_argument("--noise", type=float, default=None, help="with --sim: depth noise sigma [m] (default 0)")
    flip_.add_argument("--seed", type=int, default=None, help="with --sim: seed of the depth noise (default 0)")
    add_cell_error_arguments(flip_)
    add_robot_arguments(flip_)
    add_output_arguments(flip_)
    flip_.set_defaults(run=command("flip", "run"))


def add_play_and_perceive(sub: Commands) -> None:
    play_ = sub.add_parser("play", help="play a flip.csv (+ flip.json beside it) in the simulated cell and judge it")
    play_.add_argument("flip", help="flip.csv, flip.json or the directory holding both")
    add_robot_arguments(play_, recorded=True)
    play_.set_defaults(run=command("play", "run"))

    per = sub.add_parser("perceive", help="place an object (the default box), render the overhead camera, estimate "
                         "its pose")
    add_box_pose_arguments(per)
    add_object_arguments(per, "default-box")
    per.add_argument("--estimator", default=None, help="min-area-rect (a box's default), corners (the paper's), "
                     "cylinder (a cylinder's default, lying or standing) or standing-cylinder")
    per.add_argument("--standing", action="store_true", help="stand the cylinder on an end instead of laying it on "
                     "its side (--yaw then turns it about its axis)")
    per.add_argument("--noise", type=float, default=0.0, help="depth noise sigma [m] (default 0)")
    per.add_argument("--seed", type=int, default=0, help="seed of the depth noise (default 0)")
    add_robot_arguments(per)
    per.set_defaults(run=command("perceive", "run"))


def add_export(sub: Commands) -> None:
    exp = sub.add_parser("export", help="a flip.csv (+ flip.json) as a fixed-rate command stream for a controller: "
                         "stream.csv + gripper.csv, a rosbag2 and a FollowJointTrajectory goal "
                         "(docs/exchange-format.md)")
    exp.add_argument("flip", help="flip.csv, flip.json or the directory holding both")
    exp.add_argument("--rate", type=float, default=None, metavar="HZ",
                     help="ticks per second, in (0, 10000] (default: the robot description's controller rate)")
    exp.add_argument("--format", choices=("csv", "ros2", "all"), default="all",
                     help="csv (stream.csv, gripper.csv), ros2 (rosbag2/, trajectory.yaml) or all (default)")
    exp.add_argument("--out", default=None, metavar="DIR", help="output directory (default: export/ beside flip.json)")
    add_robot_arguments(exp, recorded=True)
    add_output_arguments(exp)
    exp.set_defaults(run=command("export", "run"))


def add_problem_set_arguments(parser: argparse.ArgumentParser, problems: str | None, planners: str) -> None:
    """--problems, --planners, --flip and the object: what ``bench`` and ``robustness`` run."""
    if problems is None:
        parser.add_argument("--problems", required=True,
                            help="problem set: a TOML file or a built-in set's name (e.g. random200, paper_table1)")
    else:
        parser.add_argument("--problems", default=problems, help=f"problem set (default: {problems})")
    parser.add_argument("--planners", default=planners, help=f"comma-separated planner names (default: {planners}; "
                        "also drake-kto, with the drake extra)")
    parser.add_argument("--flip", default=None, help=FLIP_HELP)
    add_object_arguments(parser, None)


def add_bench(sub: Commands) -> None:
    bench_ = sub.add_parser("bench", help="plan (and with --sim fly) every pose of a problem set with every planner; "
                            "results.csv, summary.md and plots")
    add_problem_set_arguments(bench_, None, "opt,ik,ruckig")
    add_robot_arguments(bench_, several=True)
    bench_.add_argument("--limit", type=int, default=None, metavar="N",
                        help="only the set's first N poses (default: every pose)")
    bench_.add_argument("--sim", action="store_true", help="also perceive, simulate and judge every flip")
    bench_.add_argument("--no-perception", action="store_true", default=None,
                        help="with --sim: plan for the true pose")
    add_cell_error_arguments(bench_)
    bench_.add_argument("--release-jitter", type=finite_float, default=None, metavar="SECONDS",
                        help="with --sim: each flip's fingers open a further delay drawn uniformly from [-S, S] (from "
                        "a stable hash of the pose id), e.g. 0.005; the plan is not told (default 0)")
    bench_.add_argument("--cell-com-offset", type=offsets(3), default=None, metavar="X,Y,Z",
                        help="with --sim: the box in the cell has its centre of mass here, from its centre, box frame "
                        "[m]; the plan is not told (it plans for --com-offset, default the object's own)")
    bench_.add_argument("--engine", default=None,
                        help="with --sim: who judges the landing (default: pybullet): pybullet, mujoco (PyBullet's "
                        "cell still plays the arm; MuJoCo flies and lands the box from the state PyBullet measured "
                        "when the fingers let go, and from the plan's ideal release) or both (results.csv's "
                        "mujoco_success beside sim_success; summary.md reports their agreement)")
    add_executor_arguments(bench_)
    bench_.add_argument("--out", default="bench-out", help="output directory (default: bench-out)")
    bench_.add_argument("--no-plots", action="store_true",
                        help="skip outcomes_xy.png, outcomes_yaw.png, plan_times.png")
    add_output_arguments(bench_, json=False)
    bench_.set_defaults(run=command("bench", "run_bench"))

    rob = sub.add_parser("robustness", help="Monte Carlo over what goes wrong on a real cell: success against "
                                            "perception noise, grasp offset, friction, late or early release, "
                                            "release jitter, box mass, tracking lag")
    add_problem_set_arguments(rob, "random100", "ik,ruckig,opt")
    add_robot_arguments(rob)
    rob.add_argument("--poses", type=int, default=20, help="the set's first N poses (default 20)")
    add_executor_arguments(rob)
    rob.add_argument("--out", default="robustness-out", help="output directory (default: robustness-out)")
    add_output_arguments(rob, json=False)
    rob.set_defaults(run=command("bench", "run_robustness"))


def add_report(sub: Commands) -> None:
    rep = sub.add_parser("report", help="write the results page from the standard runs (with --run: make them first)")
    rep.add_argument("--results", default="docs/results", help="where the runs are (default: docs/results)")
    rep.add_argument("--page", default="docs/results/README.md",
                     help="the page to write (default: docs/results/README.md)")
    rep.add_argument("--run", action="store_true", dest="make_runs",
                     help="make every run of the suite first (long: see docs/benchmark.md)")
    rep.add_argument("--workers", type=int, default=None, help="with --run: worker processes (default 2)")
    rep.add_argument("--only", default=None,
                     help="with --run: make only these runs of the suite (comma-separated names, e.g. envelope,"
                     "random200-sim-half); the page is written from every run found")
    rep.add_argument("--drake", choices=("auto", "yes", "no"), default=None,
                     help="with --run: also run the Drake comparator (auto: if the drake extra is installed; "
                     "default auto)")
    rep.set_defaults(run=command("report", "run"))


def add_feasibility_and_robot(sub: Commands) -> None:
    feas = sub.add_parser("feasibility", help="the largest in-air rotation of the default box within the limits, "
                          "and which named flips land")
    feas.add_argument("--margins", type=float, nargs="+", default=[1.0, 0.9],
                      help="fractions of the velocity limits to study, in (0, 1] (default: 1.0 0.9); smaller "
                      "margins are followed down from the largest by continuation")
    add_object_arguments(feas, "default-box")
    feas.add_argument("--out", default=None, help="also write envelope.json and run.json into this directory")
    add_robot_arguments(feas)
    add_output_arguments(feas)
    feas.set_defaults(run=command("feasibility", "run"))

    robot_ = sub.add_parser("robot", help="print the robot description's joints, limits and frames")
    add_robot_arguments(robot_)
    robot_.set_defaults(run=command("robot", "run"))


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of the ``flipopt`` command."""
    parser = argparse.ArgumentParser(prog="flipopt", description=DESCRIPTION)
    sub = parser.add_subparsers(dest="command", required=True)
    for add in (add_demo, add_flip, add_play_and_perceive, add_export, add_bench, add_report,
                add_feasibility_and_robot):
        add(sub)
    for command in sub.choices.values():  # what common.command_line writes a run's command back from
        command.set_defaults(command_parser=command)
    return parser


def subcommand(parser: argparse.ArgumentParser, name: str) -> argparse.ArgumentParser:
    """The parser of the command ``name``."""
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    found: argparse.ArgumentParser = sub.choices[name]
    return found


# ----- from argv to options, and back -----------------------------------------------------------------

_NUMBER = re.compile(r"-(\d+\.?\d*|\.\d+)(e[+-]?\d+)?|-inf(inity)?|-nan", re.IGNORECASE)
"""A negative number as float() reads it (argparse alone takes only ``-1`` and ``-1.5`` for one)."""


def join_negative_numbers(argv: list[str]) -> list[str]:
    """``--opt -1e3`` as ``--opt=-1e3``, so that argparse does not take a negative number argparse
    cannot recognise (``-inf``, ``-1e3``) for an option."""
    joined: list[str] = []
    for token in argv:
        previous = joined[-1] if joined else ""
        if (_NUMBER.fullmatch(token) and previous.startswith("--") and "=" not in previous
                and previous != "--"):
            joined[-1] = f"{previous}={token}"
        else:
            joined.append(token)
    return joined


def refuse_empty_values(parser: argparse.ArgumentParser, args: argparse.Namespace) -> None:
    """argparse strips a ``--`` given as a value (``--problems=--``) and leaves an empty list where one
    value belongs: refuse it as a usage error naming the option."""
    command = subcommand(parser, args.command)
    for action in command._actions:
        if action.nargs is None and action.option_strings and getattr(args, action.dest, None) == []:
            command.error(f"{action.option_strings[-1]} needs a value, got '--'")
