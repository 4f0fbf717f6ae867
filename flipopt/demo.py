"""The main job on a scenario: plan the flip, check it, export it.

Today: perceive is replaced by the scenario's known box pose and simulation is still to come (the
PyBullet harness issue); the demo plans with the default planner (``auto``), checks the release with
the full flight simulation (in the plan's contract), measures the landing's sensitivity to release
errors, compares the spin with the paper's closed form, and writes ``flip.csv`` and ``flip.json``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

from flipopt.scenario import Scenario


@dataclass(frozen=True, eq=False)
class DemoReport:
    """What the demo produced for one scenario (SI units, world frame).

    Attributes:
        scenario: the scenario.
        plan: the :class:`flipopt.planners.base.FlipPlan`.
        sensitivity: :class:`flipopt.physics.TiltSensitivity` of the landing at the planned release.
        paper_spin: the paper's closed-form spin for the same rotation, released at rest from the same
            height [rad/s] (the paper's flip has no vertical launch speed).
        files: the written ``flip.csv`` and ``flip.json``.
    """

    scenario: Scenario
    plan: object
    sensitivity: object
    paper_spin: float
    files: tuple[Path, Path]


def run_demo(scenario: Scenario, out_dir: str | Path, planner: str = "auto") -> DemoReport:
    """Plan ``scenario``'s flip, measure it and write its files into ``out_dir``."""
    from flipopt.physics import paper_required_omega, sensitivity
    from flipopt.planning import plan_flip

    plan = plan_flip(scenario.box_pose, box=scenario.box, planner=planner, flip=scenario.flip_spec(),
                     table_height=scenario.table_height)
    r = plan.release
    sens = sensitivity(scenario.box, plan.box_state, table_height=scenario.table_height)
    land = plan.landing
    bottom = r.position[2] - scenario.table_height - 0.5 * land.height  # the paper's h_i (box held upright)
    rotation = plan.request.flip.upright_turn - math.radians(plan.predicted_landing.tilt_deg)
    paper = paper_required_omega(bottom, land.width, land.height, delta_theta=rotation)
    files = plan.to_csv(Path(out_dir))
    return DemoReport(scenario, plan, sens, paper, tuple(files))
