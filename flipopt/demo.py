"""The main job on a scenario: perceive, plan, simulate, score, export.

The box is placed in the simulated cell at the scenario's pose; the overhead depth camera finds it;
the default planner (``auto``) plans the flip for the pose it saw; the simulator plays the plan with
the real joint limits and the judge scores the landing. Written: ``flip.csv`` and ``flip.json`` (with
``sim`` and ``timings``), ``flip.gif`` (the side camera around the release) and ``joint_velocities.png``
(the paper's Fig. 5 within the limits).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

from flipopt.physics import paper_required_omega, sensitivity
from flipopt.run import run_flip
from flipopt.scenario import Scenario
from flipopt.sim.media import FrameRecorder, plot_joint_velocities, write_gif

if TYPE_CHECKING:
    from flipopt.physics import TiltSensitivity
    from flipopt.planners.base import FlipPlan
    from flipopt.run import FlipRun


@dataclass(frozen=True, eq=False)
class DemoReport:
    """What the demo produced for one scenario.

    Attributes:
        scenario: the scenario.
        run: the :class:`flipopt.run.FlipRun` (estimate, plan, execution, verdict, timings).
        sensitivity: :class:`flipopt.physics.TiltSensitivity` of the landing at the planned release.
        paper_spin: the paper's closed-form spin for the same rotation, released at rest from the same
            height [rad/s] (the paper's flip has no vertical launch speed).
        files: flip.csv, flip.json, and (with pictures) flip.gif and joint_velocities.png.
    """

    scenario: Scenario
    run: FlipRun
    sensitivity: TiltSensitivity
    paper_spin: float
    files: tuple[Path, ...]

    @property
    def plan(self) -> FlipPlan:
        return self.run.plan


def run_demo(scenario: Scenario, out_dir: str | Path, planner: str = "auto", pictures: bool = True,
             robot: str | Path | None = None) -> DemoReport:
    """Flip ``scenario``'s box in the simulated cell and write the files into ``out_dir`` (``robot``: a
    description's name or path, :func:`flipopt.run.run_flip`; None: flipopt's iiwa 14 + WSG-50)."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    recorder = None
    if pictures:
        recorder = FrameRecorder(fps=20.0)
    run = run_flip(scenario.box_pose, box=scenario.box, planner=planner, robot=robot, flip=scenario.flip_spec(),
                   table_height=scenario.table_height, out_dir=out, recorder=recorder)
    plan = run.plan
    sens = sensitivity(scenario.box, plan.box_state, table_height=scenario.table_height)
    land, r = plan.landing, plan.release
    bottom = r.position[2] - scenario.table_height - 0.5 * land.height  # the paper's h_i (box held upright)
    rotation = plan.request.flip.upright_turn - math.radians(plan.predicted_landing.tilt_deg)
    paper = paper_required_omega(bottom, land.width, land.height, delta_theta=rotation)
    files = list(run.files)
    if recorder is not None:  # with pictures

        files.append(write_gif(recorder.frames, out / "flip.gif", fps=20.0))
        files.append(plot_joint_velocities(plan.trajectory, out / "joint_velocities.png"))
    return DemoReport(scenario, run, sens, paper, tuple(files))
