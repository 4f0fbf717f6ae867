"""``flipopt feasibility``: the largest in-air rotation of an object within the robot's limits, which
named flips land, and where a flip to a place can bring the box to rest."""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path
from typing import TYPE_CHECKING, Any

from flipopt.bench.report import ENVELOPE_FILE, write_run_info
from flipopt.bench.summary import machine_summary
from flipopt.box import BoxPose
from flipopt.cli.common import check_out_dir, command_line, object_of, robot_of
from flipopt.cli.output import Report
from flipopt.errors import InvalidValueError
from flipopt.grasp import plan_grasp
from flipopt.physics import TURNS_TO_UPRIGHT, FlipSpec
from flipopt.problem import VELOCITY_MARGIN
from flipopt.release.targets import ReleaseTargets
from flipopt.planning import shared_robot

if TYPE_CHECKING:
    from flipopt.problem import FlipProblem


def run(args: argparse.Namespace) -> int:
    import time

    started = time.perf_counter()
    bad = [m for m in args.margins if not (math.isfinite(m) and 0.0 < m <= 1.0)]
    if bad:
        raise InvalidValueError(f"--margins: each margin is a fraction of the velocity limits in (0, 1], got "
                                f"{', '.join(map(str, bad))}; e.g. --margins 1.0 0.9")
    if args.out is not None:
        check_out_dir(args.out)
    robot_of(args.robot)
    data, grip_width_m = envelope_data(args)
    if args.out is not None:
        out = Path(args.out)
        write_run_info(out, command=command_line(args, always=("--margins", "--out")), robot=data["robot"],
                       wall_s=time.perf_counter() - started, executor="serial", machine=machine_summary())
        (out / ENVELOPE_FILE).write_text(json.dumps(data, indent=2) + "\n")
    if args.json:
        print(json.dumps(data, indent=2))
        return 0
    text_report(data, grip_width_m).emit(verbose=args.verbose)
    return 0


def envelope_data(args: argparse.Namespace) -> tuple[dict[str, Any], float]:
    """envelope.json (the object, the envelope at each margin, the named flips' verdicts, the reach) and
    the width the gripper holds the object across [m]."""
    robot, box = shared_robot(robot_of(args.robot)), object_of(args)
    assert box is not None  # feasibility has a default object
    grasp = plan_grasp(box, BoxPose(0.55, 0.0, 0.0), robot)
    releases = ReleaseTargets(robot)
    problem = releases.problem_for(grasp, FlipSpec("quarter"))  # at the planning margins
    limits = releases.envelope(problem, margins=tuple(args.margins))
    verdicts = {turn: releases.verdict(problem.with_flip(FlipSpec(turn))) for turn in TURNS_TO_UPRIGHT}
    return {"robot": robot.name, "box_size_m": list(box.size), "object": box.describe(),
            "planning_margin": VELOCITY_MARGIN,
            "margins": [limit.as_dict() for limit in limits],
            "flips": {turn: v.as_dict() for turn, v in verdicts.items()},
            "reach": throw_reach(releases, problem)}, float(box.size[grasp.grip_axis])


def text_report(data: dict[str, Any], grip_width_m: float) -> Report:
    """The lines of :func:`envelope_data`: one per margin and per named flip, then the reach."""
    report = Report()
    report.line("robot", data["robot"])
    report.line("object", f"{data['object']}, gripped across {grip_width_m * 1e3:.0f} mm")
    for m in data["margins"]:
        label = f"envelope at {m['margin']:.2f}"
        report.line(label, f"{m['largest_rotation_rad']:.3f} rad ({math.degrees(m['largest_rotation_rad']):.0f} deg)"
                    f" at {m['spin_rad_s']:.2f} rad/s, {m['flight_s']:.3f} s of flight")
        report.line(f"{label}, impact", f"{m['impact_speed_m_s']:.2f} m/s", detail=True)
        report.line(f"{label}, binding", ", ".join(m["binding"]) or "none")
    report.line("planning margin", f"{data['planning_margin']:.2f} of the velocity limits (the named flips below)")
    for turn, v in data["flips"].items():
        needs = f"needs {v['rotation_rad']:.3f} rad (at least {v['least_rotation_rad']:.3f})"
        if "solved_rotation_rad" in v:  # a release was found: it lands
            report.line(turn, f"feasible, {needs}; {v['solved_rotation_rad']:.3f} rad at {v['spin_rad_s']:.2f} rad/s")
            report.line(f"{turn}, flight", f"{v['flight_s']:.3f} s, {v['impact_speed_m_s']:.2f} m/s impact",
                        detail=True)
        else:
            report.line(turn, f"infeasible, {needs}")
    r = data["reach"]
    (lo, hi), (a_lo, a_hi), (d_lo, d_hi) = r["rest_radius_m"], r["rest_azimuth_deg"], r["rest_from_release_m"]
    report.line("flip to a place, rest radius", f"{lo:.3f}-{hi:.3f} m from the base axis (quarter flip, --land-at)")
    report.line("flip to a place, azimuth", f"{a_lo:.0f} to {a_hi:.0f} deg at every such radius (joint 1's range)")
    report.line("flip to a place, rest offset", f"{d_lo * 100:.1f}-{d_hi * 100:.1f} cm from under the release point")
    report.line("flip to a place, grasp", "of a box at (0.55, 0) m, yaw 0", detail=True)
    return report


def throw_reach(releases: ReleaseTargets, problem: FlipProblem) -> dict[str, Any]:
    """Where a flip to a place can bring the box to rest: the band of distances from the base axis, the
    azimuths joint 1 reaches for ``problem``'s grasp, and how far the box rests from under its release
    (the quarter flip)."""
    import numpy as np

    problem = problem.with_flip(FlipSpec("quarter"))
    lo, hi = releases.rest_radius_band(problem)
    offsets, azimuths = [], []
    for radius in np.linspace(lo, hi, 5):
        target = releases.landing_at(problem, float(radius))
        if target is None:
            continue
        offsets.append(float(np.hypot(*(target.rest_xy - target.centre[:2]))))
        azimuths.append(releases.rest_azimuths(target))
    a_lo, a_hi = max(a for a, _ in azimuths), min(b for _, b in azimuths)
    return {"flip": "quarter", "rest_radius_m": [lo, hi], "rest_azimuth_deg": [math.degrees(a_lo), math.degrees(a_hi)],
            "rest_from_release_m": [min(offsets), max(offsets)]}
