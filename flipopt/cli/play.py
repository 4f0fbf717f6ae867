"""``flipopt play``: play a flip.csv (+ flip.json beside it) in the simulated cell and judge it, on the
robot flip.json names (its description loaded by name, or from ``--robot PATH``), and only if this
flipopt's description of that robot is the one the flip was planned with (its hash)."""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import numpy as np

from flipopt.cli.common import robot_of
from flipopt.cli.output import Report
from flipopt.errors import RobotDescriptionError
from flipopt.io.flipfile import flip_paths, read_flip
from flipopt.problem import RobotIdentity
from flipopt.records import FlipRecord
from flipopt.robot.model import RobotDescription, RobotModel
from flipopt.sim.executor import execute
from flipopt.sim.judge import judge
from flipopt.sim.scene import Scene
from flipopt.trajectory import check_within_limits


def run(args: argparse.Namespace) -> int:
    trajectory, record = read_flip(args.flip)
    source = flip_paths(args.flip)[1]
    robot = recorded_robot(record, args.robot, source)
    check_within_limits(trajectory, robot.limits, robot.finger_stroke, source=str(flip_paths(args.flip)[0]))
    with Scene(record.box, robot=robot, table_height=record.table_height) as scene:
        execution = execute(scene, trajectory, record.box_pose)
    verdict = judge(record.box, execution, record.predicted_landing.window_deg[1])
    spin = math.nan if execution.release_state is None else float(
        sum(w * w for w in execution.release_state.omega_world) ** 0.5)
    report = Report()
    report.line("UPRIGHT" if verdict.upright else "FAILED", verdict.reason)
    report.line("robot", robot.name)
    report.line("first contact", f"{verdict.first_contact_tilt_deg:.1f} deg (planned "
                f"{record.predicted_landing.tilt_deg:.1f} deg)")
    report.line("spin at separation", f"{spin:.3f} rad/s")
    report.line("tracking error", f"{execution.max_tracking_error_rad:.2e} rad")
    report.emit()
    return 0 if verdict.upright else 1


def recorded_robot(record: FlipRecord, given: str | None, source: Path) -> RobotModel:
    """The robot ``record`` was planned for, its base where the record puts it: its description by the
    recorded name, or ``given`` (``--robot NAME|PATH``), which must be that robot.

    Raises:
        RobotDescriptionError: this flipopt knows no robot of the recorded name, ``given`` is another
            robot, or the description's hash differs from the one the file records (a file without one,
            written before flipopt recorded it, is taken by its name).
    """
    name = record.robot_name
    if given is None:
        try:
            description = RobotDescription.load(name)
        except RobotDescriptionError as exc:
            raise RobotDescriptionError(f"{source} was planned for robot {name!r}, which this flipopt does not know "
                                        f"({exc}): pass --robot PATH to the description it was planned with") from exc
    else:
        description = RobotDescription.load(robot_of(given))
        if description.name != name:
            raise RobotDescriptionError(f"{source} was planned for robot {name!r}; --robot {given!r} is robot "
                                        f"{description.name!r}: play it on {name!r}, or replan it for "
                                        f"{description.name!r}")
    robot = RobotModel(description)
    recorded = record.robot_description_sha256
    here = RobotIdentity.of(robot).files_sha256
    if recorded is not None and recorded != here:
        where = "this flipopt's" if given is None else f"--robot {given!r}'s description of"
        raise RobotDescriptionError(f"{source} was planned for robot {name!r} (description sha256 {recorded}); "
                                    f"{where} {name!r} has {here}: replan, or pass --robot PATH to the description "
                                    "it was planned with")
    if not np.array_equal(record.T_world_base, np.eye(4)):
        robot = robot.at_base(record.T_world_base)
    return robot
