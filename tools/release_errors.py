"""What the cell's errors do to the release: the arm's lag and the box's release state per plan.

Each plan is flown in the cell as planned (the ``ideal`` tracking model, the release on time) and under
each error (the ``lag`` tracking model, an early or a late release); the table compares the arm's lag
behind the plan at the planned release and the box's state when it leaves the fingers with the
planned release and with the ideal run's. Regenerate the table of ``docs/simulation.md`` with
``python tools/release_errors.py``; ``--sweep`` gives the release-timing sweep of one plan instead (the
first contact's tilt in the cell and in the flight model when the fingers open early or late).
"""

from __future__ import annotations

import argparse
import math
from dataclasses import dataclass

import numpy as np

from flipopt.box import Box, BoxPose
from flipopt.held_box import box_state_at
from flipopt.physics import evaluate_landing, simulate_flight
from flipopt.planning import plan_flip
from flipopt.robot.model import RobotModel
from flipopt.sim.executor import ExecutionConfig, execute
from flipopt.sim.judge import judge
from flipopt.sim.scene import Scene
from flipopt.sim.tracking import TrackingModel

POSES = (BoxPose(0.55, 0.1, 0.3), BoxPose(0.6, -0.15, -0.5), BoxPose(0.5, 0.2, 1.0))
"""Three poses of the default box (world x, y [m], yaw [rad])."""

ERRORS = ("ideal", "lag", "early 5 ms", "late 5 ms")
"""The conditions flown: as planned, then one error each."""


@dataclass(frozen=True)
class ReleaseError:
    """One plan under one condition.

    Attributes:
        planner, pose, condition: what was flown (``condition`` one of :data:`ERRORS`).
        lag_max_rad: the largest joint lag behind the plan until the planned release [rad].
        lag_at_release_rad: the largest joint lag at the planned release [rad].
        separation_ms: when the box left the fingers after the planned release [ms].
        spin_error: measured spin / planned spin - 1 at separation [-].
        spin_vs_ideal, velocity_vs_ideal_m_s: the spin ratio - 1 [-] and the centre velocity's
            difference [m/s] against the ideal run's release of the same plan.
        first_contact_deg, planned_contact_deg: the first table contact's tilt, simulated and planned [deg].
        upright: the judge's verdict.
    """

    planner: str
    pose: BoxPose
    condition: str
    lag_max_rad: float
    lag_at_release_rad: float
    separation_ms: float
    spin_error: float
    spin_vs_ideal: float
    velocity_vs_ideal_m_s: float
    first_contact_deg: float
    planned_contact_deg: float
    upright: bool


def _config(condition: str) -> ExecutionConfig:
    return {"ideal": ExecutionConfig(), "lag": ExecutionConfig(tracking=TrackingModel.named("lag")),
            "early 5 ms": ExecutionConfig(release_delay_s=-0.005),
            "late 5 ms": ExecutionConfig(release_delay_s=0.005)}[condition]


def measure(planners: tuple[str, ...] = ("ik", "ruckig", "opt"),
            poses: tuple[BoxPose, ...] = POSES) -> list[ReleaseError]:
    """Every plan of ``planners`` for ``poses`` (planned for the true pose) under every condition of
    :data:`ERRORS`, in one cell."""
    out = []
    with Scene(Box()) as scene:
        for planner in planners:
            for pose in poses:
                plan = plan_flip(pose, planner=planner)
                ideal_spin, ideal_velocity = math.nan, np.full(3, math.nan)
                for condition in ERRORS:
                    ex = execute(scene, plan.trajectory, pose, _config(condition))
                    verdict = judge(Box(), ex, math.degrees(plan.landing.window_top))
                    k = int(np.argmin(np.abs(ex.t - plan.release_time)))
                    rs = ex.release_state
                    spin = float(np.linalg.norm(rs.omega_world)) if rs is not None else math.nan
                    velocity = rs.velocity if rs is not None else np.full(3, math.nan)
                    if condition == "ideal":
                        ideal_spin, ideal_velocity = spin, velocity
                    out.append(ReleaseError(
                        planner, pose, condition, ex.max_tracking_error_rad,
                        float(np.abs(ex.q_actual[k] - ex.q_planned[k]).max()),
                        1e3 * (ex.separation_time - plan.release_time), spin / plan.spin - 1.0,
                        spin / ideal_spin - 1.0, float(np.linalg.norm(velocity - ideal_velocity)),
                        verdict.first_contact_tilt_deg, plan.predicted_landing.tilt_deg, bool(verdict.upright)))
    return out


def table(rows: list[ReleaseError]) -> str:
    """The markdown table of ``docs/simulation.md``: per planner and condition, ranges over the poses."""
    def span(values: list[float], fmt: str) -> str:
        lo, hi = min(values), max(values)
        return format(lo, fmt) if format(lo, fmt) == format(hi, fmt) else f"{format(lo, fmt)} to {format(hi, fmt)}"

    lines = ["| planner | condition | lag at the release [rad] (largest before it) | separation after the planned "
             "release [ms] | spin vs plan | spin vs ideal run | velocity vs ideal run [m/s] | first contact [deg] "
             "(planned) | upright |", "|---|---|---|---|---|---|---|---|---|"]
    for planner in dict.fromkeys(r.planner for r in rows):
        for condition in ERRORS:
            rs = [r for r in rows if r.planner == planner and r.condition == condition]
            cells = [span([r.lag_at_release_rad for r in rs], ".4f") + f" ({span([r.lag_max_rad for r in rs], '.4f')})",
                     span([r.separation_ms for r in rs], "+.1f"), span([100 * r.spin_error for r in rs], "+.1f") + " %",
                     span([100 * r.spin_vs_ideal for r in rs], "+.1f") + " %",
                     span([r.velocity_vs_ideal_m_s for r in rs], ".3f"),
                     span([r.first_contact_deg for r in rs], ".1f")
                     + f" ({span([r.planned_contact_deg for r in rs], '.1f')})",
                     f"{sum(r.upright for r in rs)}/{len(rs)}"]
            lines.append(f"| {planner} | {condition} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


SWEEP_DELAYS_S = (-0.010, -0.007, -0.005, -0.003, 0.0, 0.005, 0.010)
"""The fingers' opening delays of the timing sweep [s] (negative: early)."""


@dataclass(frozen=True)
class TimingPoint:
    """One opening delay of the timing sweep: ``delay_s`` [s], the first contact's tilt in the cell and in
    the flight model (the box leaving with the planned hand's state at the planned release + delay)
    [deg], and the judge's verdict."""

    delay_s: float
    cell_contact_deg: float
    model_contact_deg: float
    upright: bool


def timing_sweep(planner: str = "ik", pose: BoxPose = POSES[0],
                 delays: tuple[float, ...] = SWEEP_DELAYS_S) -> list[TimingPoint]:
    """``planner``'s plan for ``pose`` (planned for the true pose) flown in the cell with the fingers
    opening each of ``delays`` [s] after the planned release."""
    robot, box = RobotModel(), Box()
    plan = plan_flip(pose, planner=planner)
    out = []
    with Scene(box) as scene:
        for delay in delays:
            ex = execute(scene, plan.trajectory, pose, ExecutionConfig(release_delay_s=delay))
            verdict = judge(box, ex, math.degrees(plan.landing.window_top))
            state = box_state_at(robot, plan.trajectory, plan.T_link7_box, plan.release_time + delay)
            contact = simulate_flight(box, state, table_height=0.0).contact_state
            model = math.degrees(evaluate_landing(box, contact).tilt)
            out.append(TimingPoint(delay, verdict.first_contact_tilt_deg, model, bool(verdict.upright)))
    return out


def sweep_table(points: list[TimingPoint]) -> str:
    """The timing sweep as a markdown table, one column per delay."""
    head = " | ".join(f"{1e3 * p.delay_s:+g} ms" for p in points)
    return "\n".join([f"| fingers open | {head} |", "|---|" + "---|" * len(points),
                      "| first contact, cell [deg] | " + " | ".join(f"{p.cell_contact_deg:.2f}" for p in points) + " |",
                      "| first contact, flight model [deg] | "
                      + " | ".join(f"{p.model_contact_deg:.2f}" for p in points) + " |",
                      "| upright | " + " | ".join("yes" if p.upright else "no" for p in points) + " |"])


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--planners", default="ik,ruckig,opt", help="comma-separated planners (default ik,ruckig,opt)")
    parser.add_argument("--sweep", action="store_true",
                        help="the release-timing sweep of the first planner's plan for the first pose instead")
    args = parser.parse_args(argv)
    planners = tuple(n.strip() for n in args.planners.split(",") if n.strip())
    if args.sweep:
        print(sweep_table(timing_sweep(planners[0])))
        return
    print(table(measure(planners)))


if __name__ == "__main__":
    main()
