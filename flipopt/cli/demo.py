"""``flipopt demo``: the main job (perceive, plan, check, simulate, judge, export) on a scenario."""

from __future__ import annotations

import argparse
import math
from collections.abc import Iterable
from typing import TYPE_CHECKING

from flipopt.cli.common import check_out_dir, load_planner, robot_of
from flipopt.cli.output import Report, add_files, add_plan, add_verdict
from flipopt.demo import run_demo
from flipopt.planning import flip_request
from flipopt.scenario import load_scenario

if TYPE_CHECKING:
    from flipopt.demo import DemoReport
    from flipopt.scenario import Scenario


def run(args: argparse.Namespace) -> int:
    check_out_dir(args.out)
    robot = robot_of(args.robot)
    scenario = load_scenario(args.scenario, args.pose)
    load_s = load_planner(args.planner, flip_request(scenario.box_pose, box=scenario.box, flip=scenario.flip_spec(),
                                                     table_height=scenario.table_height), robot)
    demo = run_demo(scenario, args.out, planner=args.planner, pictures=not args.no_pictures, robot=robot)
    report = Report()
    add_scenario(report, scenario)
    add_perceived(report, demo)
    add_plan(report, demo.plan, load_s)
    add_flight(report, demo)
    add_verdict(report, demo.run)
    add_files(report, demo.files)
    report.emit(as_json=args.json, verbose=args.verbose)
    return 0 if demo.run.success else 1


def add_scenario(report: Report, scenario: Scenario) -> None:
    """The scenario: its name, the box, where it lies and the flip asked for."""
    box, pose = scenario.box, scenario.box_pose
    report.line("scenario", scenario.name)
    report.line("box", f"{' x '.join(f'{s:g}' for s in box.size)} m, {box.mass:g} kg")
    report.line("box pose", f"x {pose.x:g} m, y {pose.y:g} m, yaw {pose.yaw:g} rad")
    report.line("flip", str(scenario.turn))
    report.facts["scenario"] = {"name": scenario.name, "box_size_m": list(box.size), "box_mass_kg": box.mass,
                                "box_pose": {"x_m": pose.x, "y_m": pose.y, "yaw_rad": pose.yaw},
                                "flip": scenario.turn}


def add_perceived(report: Report, demo: DemoReport) -> None:
    """What the overhead camera saw (nothing without perception)."""
    e = demo.run.estimate
    if e is None:
        return
    if e.standing:
        report.line("perceived", f"standing, axis at ({e.x:.4f}, {e.y:.4f}) m, top {e.top_height:.4f} m")
    else:
        report.line("perceived", f"centre ({e.x:.4f}, {e.y:.4f}) m, yaw {math.degrees(e.yaw):.2f} deg, top "
                    f"{e.top_height:.4f} m")
    report.line("perceived footprint", f"{e.length * 1e3:.1f} x {e.width * 1e3:.1f} mm, {e.n_points} points "
                f"({e.estimator})")
    report.facts["perceived"] = {"x_m": e.x, "y_m": e.y, "yaw_rad": None if e.standing else e.yaw,
                                 "top_height_m": e.top_height, "length_m": e.length, "width_m": e.width,
                                 "n_points": e.n_points, "estimator": e.estimator, "standing": e.standing}


def add_flight(report: Report, demo: DemoReport) -> None:
    """The limits used, the box at release, the paper's closed-form spin beside it, the landing's sensitivity."""
    plan, s = demo.plan, demo.sensitivity
    res, r = plan.diagnostics.residuals, plan.release
    report.line("limits used", f"{res['max_velocity_ratio']:.3f} of velocity, {res['max_acceleration_ratio']:.3f} "
                "of acceleration at most")
    report.line("release position", f"{triple(r.position, 3)} m (box centre)")
    report.line("release velocity", f"{triple(r.velocity, 3)} m/s")
    report.line("paper's spin", f"{demo.paper_spin:.3f} rad/s (its closed form, from rest at that height)")
    report.line("sensitivity", f"{math.degrees(s.per_spin):.3g} deg per rad/s of spin, "
                f"{math.degrees(s.per_release_time) * 1e-3:.3g} deg per ms of late release")
    report.facts["release"] = {"position_m": r.position, "velocity_m_s": r.velocity, "spin_rad_s": plan.spin,
                               "paper_spin_rad_s": demo.paper_spin,
                               "max_velocity_ratio": res["max_velocity_ratio"],
                               "max_acceleration_ratio": res["max_acceleration_ratio"]}
    report.facts["sensitivity"] = {"deg_per_rad_s_of_spin": math.degrees(s.per_spin),
                                   "deg_per_ms_late": math.degrees(s.per_release_time) * 1e-3}


def triple(values: Iterable[float], digits: int) -> str:
    """Three numbers as ``(a, b, c)`` (-0.0 written 0.0)."""
    return "(" + ", ".join(f"{round(float(v), digits) + 0.0:.{digits}f}" for v in values) + ")"
