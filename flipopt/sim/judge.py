"""The verdict on a simulated flip.

Upright means the box's longest axis is within 10 deg of vertical and the box is at rest (centre
speed below 5 mm/s, angular speed below 0.05 rad/s) when judged, ``settle_s`` after the release.
Also reported: the first table contact after the release (time, tilt of the longest axis from
vertical), where it landed, where its centre came to rest (``final_xy``, when judged), whether it
bounced (left the table again for more than 20 ms after first contact) and whether it tipped (came
within the landing window and then fell past it).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import TYPE_CHECKING

import numpy as np

from flipopt.sim.track import REST_SPEED_M_S, REST_SPIN_RAD_S, BoxTrack

if TYPE_CHECKING:
    from flipopt.box import Box
    from flipopt.sim.executor import Execution

UPRIGHT_TOL_DEG = 10.0
BOUNCE_AIR_S = 0.02


@dataclass(frozen=True)
class Verdict:
    """The judge's result (SI units; angles in degrees where the name says so)."""

    upright: bool
    at_rest: bool
    final_tilt_deg: float
    first_contact_time_s: float
    first_contact_tilt_deg: float
    landing_xy: tuple[float, float]
    bounced: bool
    tipped: bool
    reason: str
    final_xy: tuple[float, float] = (math.nan, math.nan)

    def to_dict(self) -> dict:
        """JSON-ready (flip.json's ``sim`` section)."""
        d = asdict(self)
        d["landing_xy"] = [None if not math.isfinite(v) else v for v in self.landing_xy]
        d["final_xy"] = [None if not math.isfinite(v) else v for v in self.final_xy]
        return {k: (None if isinstance(v, float) and not math.isfinite(v) else v) for k, v in d.items()}


def tilt_deg(box: Box, R_world_box: np.ndarray) -> float:
    """Angle of the box's longest axis from vertical [deg], in [0, 90]."""
    a = R_world_box[:, box.longest_axis]
    return math.degrees(math.acos(min(1.0, abs(float(a[2])))))


def judge(box: Box, execution: Execution, window_top_deg: float | None = None) -> Verdict:
    """The verdict on an :class:`flipopt.sim.executor.Execution` of a flip of ``box``."""
    return judge_track(box, execution.track, window_top_deg)


def judge_track(box: Box, track: BoxTrack, window_top_deg: float | None = None) -> Verdict:
    """The verdict on the box's track after the release, whichever engine recorded it (PyBullet's
    executor, or :mod:`flipopt.sim.mujoco_landing`); ``window_top_deg`` is the landing window's top
    [deg] (default 45) for the "tipped" flag."""
    if len(track.t) == 0:
        return Verdict(False, False, math.nan, math.nan, math.nan, (math.nan, math.nan), False, False,
                       "no samples after the release")
    final = track.states[-1]
    final_xy = (float(final.position[0]), float(final.position[1]))
    final_tilt = tilt_deg(box, final.R_world_box)
    at_rest = (np.linalg.norm(final.velocity) < REST_SPEED_M_S and np.linalg.norm(final.omega_world) < REST_SPIN_RAD_S)
    contact = np.flatnonzero(track.on_table & ~track.touching_robot)
    if len(contact) == 0:
        return Verdict(False, bool(at_rest), final_tilt, math.nan, math.nan, (math.nan, math.nan), False, False,
                       "the box never reached the table" if not track.touching_robot[-1]
                       else "the box stayed in the gripper", final_xy)
    first = int(contact[0])
    first_state = track.states[first]
    first_tilt = tilt_deg(box, first_state.R_world_box)
    dt = float(np.median(np.diff(track.t))) if len(track.t) > 1 else 0.0
    airborne_after = ~track.on_table[first:]
    bounced = _longest_run(airborne_after) * dt > BOUNCE_AIR_S
    tilts = np.array([tilt_deg(box, s.R_world_box) for s in track.states[first:]])
    top = window_top_deg if window_top_deg is not None else 45.0
    tipped = bool(np.any(tilts < top) and final_tilt > top)
    upright = bool(final_tilt <= UPRIGHT_TOL_DEG and at_rest)
    if upright:
        reason = "upright and at rest"
    elif not at_rest:
        reason = f"still moving after the settling time (tilt {final_tilt:.1f} deg)"
    elif tipped:
        reason = f"tipped over after landing (final tilt {final_tilt:.1f} deg)"
    else:
        reason = f"landed lying (final tilt {final_tilt:.1f} deg)"
    return Verdict(upright, bool(at_rest), final_tilt, float(track.t[first]), first_tilt,
                   (float(first_state.position[0]), float(first_state.position[1])), bool(bounced), tipped, reason,
                   final_xy)


def _longest_run(mask: np.ndarray) -> int:
    best = run = 0
    for value in mask:
        run = run + 1 if value else 0
        best = max(best, run)
    return best
