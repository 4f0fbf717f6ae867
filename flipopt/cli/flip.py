"""``flipopt flip``: plan a flip of the box at (x, y, yaw), check it and write flip.csv + flip.json;
with ``--sim`` perceive, plan, fly and judge it in the simulated cell."""

from __future__ import annotations

import argparse
from typing import TYPE_CHECKING

from flipopt.cli.common import (
    CELL_ERROR_OPTIONS,
    cell_errors,
    check_noise_and_seed,
    check_out_dir,
    load_planner,
    object_of,
    refuse_unused,
    robot_of,
    turn_of,
)
from flipopt.cli.output import Report, add_files, add_plan, add_verdict
from flipopt.planning import flip_request, plan_flip
from flipopt.run import run_flip
from flipopt.sim.executor import ExecutionConfig
from flipopt.sim.tracking import TrackingModel

if TYPE_CHECKING:
    from flipopt.box import Box
    from flipopt.problem import PlanRequest


def run(args: argparse.Namespace) -> int:
    turn = turn_of(args.flip)
    box = object_of(args)
    assert box is not None  # flip has a default object
    check_out_dir(args.out, flip_file=True)
    robot = robot_of(args.robot)
    if args.sim:
        return simulated(args, box, turn, robot)

    refuse_unused(args, "--sim", {"noise": "--noise", "seed": "--seed", **CELL_ERROR_OPTIONS})
    load_s = load_planner(args.planner, request_of(args, box, turn), robot)
    plan = plan_flip((args.x, args.y, args.yaw), box=box, planner=args.planner, flip=turn, tolerance=True,
                     land_at=args.land_at, robot=robot)
    files = plan.write(args.out)
    report = Report()
    add_plan(report, plan, load_s)
    add_files(report, files)
    report.emit(as_json=args.json, verbose=args.verbose)
    return 0


def simulated(args: argparse.Namespace, box: Box, turn: str | float, robot: str) -> int:
    """``flip --sim``: the flip flown and judged in the cell (by ``robot``, a name or a description's
    path), with the cell's errors if given."""
    noise, seed = args.noise or 0.0, args.seed or 0
    check_noise_and_seed(noise, seed)
    delay, offset, tracking = cell_errors(args)
    load_s = load_planner(args.planner, request_of(args, box, turn), robot)
    flown = run_flip((args.x, args.y, args.yaw), box=box, planner=args.planner, robot=robot, flip=turn,
                     noise_sigma=noise,
                     seed=seed, out_dir=args.out, grasp_offset_m=offset, land_at=args.land_at,
                     execution_config=ExecutionConfig(release_delay_s=delay, tracking=TrackingModel.named(tracking)))
    report = Report()
    add_plan(report, flown.plan, load_s)
    if (delay, offset, tracking) != (0.0, 0.0, "ideal"):
        report.line("cell's release", "on time" if delay == 0 else
                    f"{abs(delay) * 1e3:g} ms {'late' if delay > 0 else 'early'} (the plan is not told)")
        report.line("cell's grasp", "centred" if offset == 0 else f"{offset * 1e3:g} mm off centre")
        report.line("cell's tracking", tracking)
        report.facts["cell"] = {"release_delay_s": delay, "grasp_offset_m": offset, "tracking": tracking}
    add_verdict(report, flown)
    add_files(report, flown.files)
    report.emit(as_json=args.json, verbose=args.verbose)
    return 0 if flown.success else 1


def request_of(args: argparse.Namespace, box: Box, turn: str | float) -> PlanRequest:
    """What ``flipopt flip`` plans (the box where ``--x --y --yaw`` put it), for the planner's read-ahead."""
    return flip_request((args.x, args.y, args.yaw), box=box, flip=turn, land_at=args.land_at)
