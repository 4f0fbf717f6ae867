"""What the gripper's finger speed does to the release in the cell: the same plans flown with the
fingers opening at the description's speed and at others.

Each pose of a robot's own random set is perceived (noise-free depth) and planned as ``flipopt bench
--sim`` does, for the robot as described; the plan is then flown in one fresh cell per finger speed, each built from a
copy of the robot's description that differs only in ``[gripper] finger_speed``. The table gives, per
speed, how many stood, when the box stopped touching the robot after the planned release (the fingers'
last contact, within PyBullet's contact-breaking distance) and the spin's error at that moment::

    python tools/finger_speed.py --robot panda --flip three-quarter --start 40 --poses 40 --speeds 0.05,0.42

(the Franka Hand's 0.05 m/s a finger against the WSG-50's 0.42 m/s in the cell;
docs/robots.md, "The Franka Hand's slow fingers").
"""

from __future__ import annotations

import argparse
import math
import re
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from flipopt.planning import planner_of
from flipopt.robot.model import RobotDescription, RobotModel
from flipopt.run import run_flip
from flipopt.scenario import load_problem_set
from flipopt.sim.scene import Scene


@dataclass(frozen=True)
class Flight:
    """One plan flown with one finger speed: the pose's id, the speed [m/s a finger], whether it stood,
    the separation after the planned release [ms] and the spin's error at it [-]."""

    pose_id: str
    finger_speed_m_s: float
    upright: bool
    separation_ms: float
    spin_error: float


def with_finger_speed(description: RobotDescription, speed: float, folder: Path) -> RobotDescription:
    """A copy of ``description`` written to ``folder`` whose fingers open at ``speed`` [m/s each]."""
    text = description.toml_path.read_text()
    changed, n = re.subn(r"(?m)^finger_speed\s*=\s*[0-9.eE+-]+", f"finger_speed = {speed!r}", text)
    if n != 1:
        raise SystemExit(f"{description.toml_path}: expected one [gripper] finger_speed line, found {n}")
    path = folder / f"speed_{speed:g}" / "robot.toml"
    path.parent.mkdir(parents=True)
    path.write_text(changed.replace(f'name = "{description.name}"', f'name = "{description.name}_fingers_{speed:g}"'))
    return RobotDescription.load(path)


def measure(robot: str, flip: str, poses: int, speeds: tuple[float, ...], start: int = 0) -> list[Flight]:
    """``poses`` poses of ``robot``'s random set from its ``start``-th on, each flown at every speed (planned
    for the robot as described: the same plan at every speed, planning being deterministic)."""
    problem_set = load_problem_set(f"random200_{robot}")
    box, planner = problem_set.base.box, planner_of("auto", robot)
    out = []
    with tempfile.TemporaryDirectory() as folder:
        cells = {s: RobotModel(with_finger_speed(planner.robot.description, s, Path(folder))) for s in speeds}
        for pose_id, pose in problem_set.poses[start:start + poses]:
            for speed, model in cells.items():
                with Scene(box, robot=model) as scene:
                    run = run_flip(pose, box=box, planner=planner, flip=flip, scene=scene)
                record = run.sim_record()
                separation = record["separation_delay_s"]
                out.append(Flight(pose_id, speed, run.success,
                                  1e3 * separation if separation is not None else math.nan,
                                  record.get("spin_error", math.nan)))
    return out


def table(flights: list[Flight]) -> str:
    """Per finger speed: upright count, separation median and range [ms], |spin error| median and max."""
    lines = ["| fingers open at [m/s each] | upright | separation after the planned release [ms], median (range) "
             "| spin error at separation, median (largest) |", "|---|---|---|---|"]
    for speed in dict.fromkeys(f.finger_speed_m_s for f in flights):
        fs = [f for f in flights if f.finger_speed_m_s == speed]
        sep = np.array([f.separation_ms for f in fs])
        spin = np.abs([100 * f.spin_error for f in fs])
        lines.append(f"| {speed:g} | {sum(f.upright for f in fs)}/{len(fs)} | {np.nanmedian(sep):.1f} "
                     f"({np.nanmin(sep):.1f} to {np.nanmax(sep):.1f}) | {np.nanmedian(spin):.2f} % "
                     f"({np.nanmax(spin):.1f} %) |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--robot", default="panda", help="a shipped robot with its own random set (default panda)")
    parser.add_argument("--flip", default="three-quarter", help="the flip (default three-quarter)")
    parser.add_argument("--poses", type=int, default=40, help="how many poses of the set (default 40)")
    parser.add_argument("--start", type=int, default=40,
                        help="the first pose's index (default 40: r040 on, poses SLOW_HAND_AFTER_S was not chosen on)")
    parser.add_argument("--speeds", default="0.05,0.42", help="finger speeds [m/s each], comma-separated")
    args = parser.parse_args(argv)
    speeds = tuple(float(s) for s in args.speeds.split(",") if s.strip())
    print(table(measure(args.robot, args.flip, args.poses, speeds, args.start)))


if __name__ == "__main__":
    main()
