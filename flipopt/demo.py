"""The main job on a scenario: what flipopt can do with it end to end.

Today (issue 2) that is the flip physics: the release that lands the scenario's box at the aimed tilt
from the scenario's nominal release, checked by the full free-flight simulation, its tolerances and
sensitivities, beside what the paper's closed form would ask for. It grows into plan, simulate, score
and export as the planners and the simulator land.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from flipopt.scenario import Scenario


@dataclass(frozen=True, eq=False)
class DemoReport:
    """What the demo found for one scenario (SI units, world frame)."""

    scenario: Scenario
    release: object  # flipopt.physics.ReleaseSolution
    simulated_landing: object  # flipopt.physics.Landing, from the full flight simulation
    simulated_contact_time: float
    sensitivity: object  # flipopt.physics.TiltSensitivity
    paper_spin: float  # the paper's closed form for the same rotation and height [rad/s]

    @property
    def lands_upright(self) -> bool:
        """Whether the full flight simulation's first contact lies in the landing window."""
        return bool(self.simulated_landing.inside)

    def to_dict(self) -> dict:
        """A JSON-ready summary."""
        r, land, sens = self.release, self.simulated_landing, self.sensitivity
        return {
            "scenario": self.scenario.name,
            "box": {"size": list(self.scenario.box.size), "mass": self.scenario.box.mass,
                    "friction": self.scenario.box.friction},
            "box_pose": {"x": self.scenario.box_pose.x, "y": self.scenario.box_pose.y,
                         "yaw": self.scenario.box_pose.yaw},
            "flip": {"turn": self.scenario.turn, "aim": self.scenario.aim},
            "release": {
                "position": r.position.tolist(), "velocity": r.velocity.tolist(),
                "angular_velocity": r.omega_world.tolist(), "spin": r.spin,
                "spin_tolerance": [r.spin_tolerance_low, r.spin_tolerance_high],
            },
            "predicted_landing": {
                "time": r.flight_time, "tilt_deg": math.degrees(r.predicted_tilt),
                "window_deg": [0.0, math.degrees(r.window_top)], "impact_speed": r.impact_speed,
            },
            "simulated_landing": {
                "time": self.simulated_contact_time, "tilt_deg": math.degrees(land.tilt),
                "inside_window": self.lands_upright,
            },
            "sensitivity": {
                "tilt_per_spin_rad_per_rad_s": sens.per_spin,
                "tilt_per_release_delay_rad_per_s": sens.per_release_time,
                "tilt_per_velocity_rad_per_m_s": np.asarray(sens.per_velocity).tolist(),
            },
            "paper_closed_form_spin": self.paper_spin,
        }


def run_demo(scenario: Scenario) -> DemoReport:
    """Solve, check and measure the scenario's release (see the module docstring)."""
    from flipopt.physics import (
        evaluate_landing,
        nominal_release_orientation,
        paper_required_omega,
        sensitivity,
        simulate_flight,
        solve_release,
    )

    box, spec = scenario.box, scenario.flip_spec()
    R_world_box = nominal_release_orientation(box, spec)
    release = solve_release(
        box, spec, scenario.table_height + scenario.release_height, R_world_box,
        vertical_velocity=scenario.release_vertical_velocity,
        release_xy=(scenario.box_pose.x, scenario.box_pose.y), table_height=scenario.table_height,
    )
    flight = simulate_flight(box, release.release_state, table_height=scenario.table_height)
    landing = evaluate_landing(box, flight.contact_state)
    sens = sensitivity(box, release.release_state, table_height=scenario.table_height)
    height, width = release.landing.height, release.landing.width
    bottom = scenario.release_height - 0.5 * height  # the paper's h_i: its box bottom H/2 below the centre
    paper_spin = paper_required_omega(bottom, width, height, delta_theta=release.rotation)
    return DemoReport(scenario, release, landing, flight.contact_time, sens, paper_spin)


def write_report(report: DemoReport, directory: str | Path) -> Path:
    """Write ``release.json`` into ``directory`` atomically; returns its path."""
    from flipopt.io.flipfile import write_atomically

    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    path = directory / "release.json"
    write_atomically([(path, [json.dumps(report.to_dict(), indent=2), "\n"])])
    return path
