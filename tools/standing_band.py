"""Measure the standing band in the cell: which first-contact tilts stand, per spin and impact speed.

A box is set in the air ``LEAD_S`` before it lands on the edge of its end face, tilted ``tilt`` from
upright in the tipping plane, turning towards upright at ``spin`` and falling at ``impact`` (no spin
about the other axes; by default no horizontal speed), and left to settle; it stands if it ends upright
(the judge's 5 deg). The band at (spin, impact) is the lowest and highest tilt that stood
(:class:`flipopt.physics.standing.StandingBand` holds the result for the default box).

    python tools/standing_band.py --out docs/results/standing      # about 15 min on 2 idle cores

writes ``standing.csv`` (every landing) and ``band.csv`` (the band per spin and impact speed).

    python tools/standing_band.py --horizontal --out DIR           # about 11 min on one busy core

measures the landing with horizontal speed instead (``HORIZONTAL_*`` below: speeds towards the lean
and along the edge) and writes ``horizontal.csv`` (every landing) and ``horizontal_band.csv`` (the band
per spin and speed beside the rigid model's, :mod:`flipopt.physics.edge_impact`).
"""

from __future__ import annotations

import argparse
import csv
import itertools
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from flipopt.box import Box
from flipopt.physics import BoxState, evaluate_landing, simulate_flight
from flipopt.physics.edge_impact import moving_standing_band
from flipopt.physics.flight import GRAVITY, rotation_about_axis
from flipopt.physics.standing import BAND_IMPACTS_M_S, BAND_SPINS_RAD_S
from flipopt.sim.judge import tilt_deg
from flipopt.sim.scene import Scene

LEAD_S = 0.03
"""Time in the air before the landing [s]: long enough to start above the table, short enough that
PyBullet's semi-implicit integration moves the contact by under 0.2 mm."""

SETTLE_S = 4.0
"""Time from the start to the verdict [s] (the judge's look, 4 s after the release)."""

UPRIGHT_DEG = 5.0
"""Final tilt below which the box stands [deg] (the judge's threshold)."""

TILTS_DEG = tuple(float(t) for t in np.arange(10.0, 30.01, 0.5))
"""First-contact tilts tried [deg]."""

HORIZONTAL_SPINS_RAD_S = (3.0, 3.7, 4.5)
"""Spins of the horizontal-speed grid [rad/s] (the quarter flip lands at about 3.7)."""

HORIZONTAL_IMPACT_M_S = 1.8
"""Impact speed of the horizontal-speed grid [m/s] (the quarter flip's)."""

HORIZONTAL_LEAN_SPEEDS_M_S = tuple(round(float(u), 2) + 0.0 for u in np.arange(-0.3, 0.301, 0.05))  # no -0.0
"""Horizontal speeds of the centre in the tipping plane tried [m/s], positive towards the side the box
leans to (the contact edge's side)."""

HORIZONTAL_LATERAL_SPEEDS_M_S = (0.05, 0.1, 0.2, 0.3, 0.5, 0.8)
"""Horizontal speeds along the edge tried (no speed in the tipping plane, the middle spin) [m/s]."""

HORIZONTAL_TILTS_DEG = tuple(float(t) for t in np.arange(4.0, 34.01, 0.5))
"""First-contact tilts of the horizontal-speed grid [deg]: wider than ``TILTS_DEG``, since the lean
speed moves the band by about 19 deg per m/s."""


@dataclass(frozen=True)
class Landing:
    """One measured landing: spin [rad/s], impact speed [m/s], first-contact tilt [deg], stood; the
    centre's horizontal speed towards the lean (world +x) and along the edge (world +y) [m/s]; where the
    centre came to rest relative to where it was at first contact, along x and y [m]."""

    spin: float
    impact: float
    tilt_deg: float
    stood: bool
    lean_speed: float = 0.0
    lateral_speed: float = 0.0
    rest_offset_xy: tuple[float, float] = (0.0, 0.0)


def edge_landing_state(box: Box, tilt: float, spin: float, impact: float, lead_s: float = LEAD_S,
                       position_xy: tuple[float, float] = (0.6, 0.3),
                       horizontal: tuple[float, float] = (0.0, 0.0)) -> BoxState:
    """The box ``lead_s`` [s] before its end face's edge (parallel to world y) touches the table at z = 0.

    Its longest axis is tilted ``tilt`` [rad] from world +z towards +x, it turns towards upright at
    ``spin`` [rad/s] about its shortest axis (world y) and falls at ``impact`` [m/s] at the contact, where
    its centre is at ``position_xy`` [m]. ``horizontal`` is the centre's horizontal speed (constant in
    flight) [m/s]: along world +x, towards the side the box leans to (the contact edge's side: positive
    takes from the spin's share, :mod:`flipopt.physics.edge_impact`), and along world +y, the edge.
    """
    y = np.array([0.0, 1.0, 0.0])
    u, s = box.longest_axis, int(np.argmin(box.size))
    R0 = np.zeros((3, 3))
    R0[:, u], R0[:, s] = (0.0, 0.0, 1.0), y
    third = 3 - u - s
    R0[:, third] = np.cross(R0[:, (third + 1) % 3], R0[:, (third + 2) % 3])
    R = rotation_about_axis(y, tilt) @ R0
    p = np.array([*position_xy, -box.lowest_offset(R) + 1e-4])
    g = np.array([0.0, 0.0, GRAVITY])
    v = np.array([float(horizontal[0]), float(horizontal[1]), -impact])
    return BoxState(p - v * lead_s - 0.5 * g * lead_s**2, rotation_about_axis(y, spin * lead_s) @ R,
                    v + g * lead_s, -spin * y)


def measure(box: Box, spins: tuple[float, ...] = BAND_SPINS_RAD_S, impacts: tuple[float, ...] = BAND_IMPACTS_M_S,
            tilts_deg: tuple[float, ...] = TILTS_DEG, progress: bool = False) -> list[Landing]:
    """Every (spin, impact, tilt) landing of ``box`` in the cell."""
    out = []
    with Scene(box) as scene:
        scene.reset_arm(scene.robot.description.perception_q)
        steps = round(SETTLE_S / scene.config.time_step_s)
        for spin, impact in itertools.product(spins, impacts):
            for tilt in tilts_deg:
                state = edge_landing_state(box, math.radians(tilt), spin, impact)
                contact = evaluate_landing(box, simulate_flight(box, state).contact_state)
                scene.set_box_state(state)
                scene.step(steps)
                stood = tilt_deg(box, scene.box_state().R_world_box) < UPRIGHT_DEG
                out.append(Landing(spin, impact, math.degrees(contact.tilt), stood))
            if progress:
                row = [x for x in out if x.spin == spin and x.impact == impact]
                print(f"spin {spin:.1f} rad/s, impact {impact:.1f} m/s: "
                      + "".join("#" if x.stood else "." for x in row), flush=True)
    return out


def measure_horizontal(box: Box, spins: tuple[float, ...] = HORIZONTAL_SPINS_RAD_S,
                       impact: float = HORIZONTAL_IMPACT_M_S,
                       lean_speeds: tuple[float, ...] = HORIZONTAL_LEAN_SPEEDS_M_S,
                       lateral_speeds: tuple[float, ...] = HORIZONTAL_LATERAL_SPEEDS_M_S,
                       tilts_deg: tuple[float, ...] = HORIZONTAL_TILTS_DEG, progress: bool = False) -> list[Landing]:
    """Every landing of ``box`` in the cell over spin x lean speed x tilt at one impact speed, then over
    lateral speed x tilt at the middle spin and no lean speed (:func:`edge_landing_state`)."""
    cases = [(spin, (u, 0.0)) for spin in spins for u in lean_speeds]
    cases += [(spins[len(spins) // 2], (0.0, w)) for w in lateral_speeds]
    out = []
    with Scene(box) as scene:
        scene.reset_arm(scene.robot.description.perception_q)
        steps = round(SETTLE_S / scene.config.time_step_s)
        for spin, horizontal in cases:
            row = []
            for tilt in tilts_deg:
                state = edge_landing_state(box, math.radians(tilt), spin, impact, horizontal=horizontal)
                flight = simulate_flight(box, state)
                contact = evaluate_landing(box, flight.contact_state)
                scene.set_box_state(state)
                scene.step(steps)
                final = scene.box_state()
                stood = tilt_deg(box, final.R_world_box) < UPRIGHT_DEG
                offset = final.position[:2] - flight.contact_state.position[:2]
                row.append(Landing(spin, impact, math.degrees(contact.tilt), stood, horizontal[0], horizontal[1],
                                   (float(offset[0]), float(offset[1]))))
            out += row
            if progress:
                print(f"spin {spin:.1f} rad/s, lean {horizontal[0]:+.2f} m/s, lateral {horizontal[1]:.2f} m/s: "
                      + "".join("#" if x.stood else "." for x in row), flush=True)
    return out


def band(landings: list[Landing]) -> dict[tuple[float, float], tuple[float, float]]:
    """(spin, impact) -> (lowest, highest) tilt that stood [deg]; (nan, nan) where none stood."""
    keys = sorted({(x.spin, x.impact) for x in landings})
    result = {}
    for key in keys:
        stood = [x.tilt_deg for x in landings if (x.spin, x.impact) == key and x.stood]
        result[key] = (min(stood), max(stood)) if stood else (math.nan, math.nan)
    return result


def horizontal_band(landings: list[Landing]) -> dict[tuple[float, float, float, float], tuple[float, float]]:
    """(spin, impact, lean speed, lateral speed) -> (lowest, highest) tilt that stood [deg]; (nan, nan)
    where none stood. Tilts that stood outside the widest run of standing tilts are ignored (counted by
    :func:`band_gaps`)."""
    result = {}
    for key in sorted({(x.spin, x.impact, x.lean_speed, x.lateral_speed) for x in landings}):
        row = sorted((x for x in landings if (x.spin, x.impact, x.lean_speed, x.lateral_speed) == key),
                     key=lambda x: x.tilt_deg)
        runs: list[list[Landing]] = []
        for i, x in enumerate(row):
            if x.stood:
                if i > 0 and row[i - 1].stood:
                    runs[-1].append(x)
                else:
                    runs.append([x])
        widest = max(runs, key=lambda r: r[-1].tilt_deg - r[0].tilt_deg) if runs else None
        result[key] = (widest[0].tilt_deg, widest[-1].tilt_deg) if widest else (math.nan, math.nan)
    return result


def band_gaps(landings: list[Landing]) -> dict[tuple[float, float, float, float], int]:
    """How many runs of standing tilts each (spin, impact, lean, lateral) row has beyond the first [-]."""
    result = {}
    for key in sorted({(x.spin, x.impact, x.lean_speed, x.lateral_speed) for x in landings}):
        row = sorted((x for x in landings if (x.spin, x.impact, x.lean_speed, x.lateral_speed) == key),
                     key=lambda x: x.tilt_deg)
        starts = sum(1 for i, x in enumerate(row) if x.stood and (i == 0 or not row[i - 1].stood))
        result[key] = max(0, starts - 1)
    return result


def edge_agrees(measured_deg: float, model_deg: float, tilts_deg: tuple[float, ...], lowest: bool) -> bool:
    """Whether a model's band edge [deg] lies within one tilt step of the measured one (a band's lowest edge
    if ``lowest``, else its highest). A measured edge at the end of the tilts tried only says the true one
    lies beyond: the model agrees if its edge lies beyond too (or within a step inside). Nothing standing
    (nan) agrees only with nothing predicted."""
    if math.isnan(measured_deg) or math.isnan(model_deg):
        return math.isnan(measured_deg) and math.isnan(model_deg)
    step = min(b - a for a, b in itertools.pairwise(tilts_deg))
    slack = step + 0.02  # the contact tilts come out 0.012 deg under the tilts asked (the box starts 0.1 mm high)
    if lowest and measured_deg <= tilts_deg[0] + 0.02:
        return model_deg <= measured_deg + slack
    if not lowest and measured_deg >= tilts_deg[-1] - 0.02:
        return model_deg >= measured_deg - slack
    return abs(model_deg - measured_deg) <= slack


def write_horizontal(landings: list[Landing], out: Path, tilts_deg: tuple[float, ...] = HORIZONTAL_TILTS_DEG) -> None:
    """``horizontal.csv`` (every landing) and ``horizontal_band.csv`` (per spin, impact, lean and lateral speed:
    the measured band, the runs of standing tilts beyond the widest, the model's band,
    :func:`flipopt.physics.edge_impact.moving_standing_band`, and whether each edge agrees, :func:`edge_agrees`)
    in ``out``."""
    with open(out / "horizontal.csv", "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["spin_rad_s", "impact_m_s", "lean_speed_m_s", "lateral_speed_m_s", "tilt_deg", "stood",
                    "rest_dx_m", "rest_dy_m"])
        for x in landings:
            w.writerow([x.spin, x.impact, x.lean_speed, x.lateral_speed, f"{x.tilt_deg:.3f}", str(x.stood).lower(),
                        f"{x.rest_offset_xy[0]:.4f}", f"{x.rest_offset_xy[1]:.4f}"])
    gaps = band_gaps(landings)
    with open(out / "horizontal_band.csv", "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["spin_rad_s", "impact_m_s", "lean_speed_m_s", "lateral_speed_m_s", "lowest_tilt_deg",
                    "highest_tilt_deg", "extra_runs", "model_lowest_deg", "model_highest_deg", "model_extrapolated",
                    "lowest_agrees", "highest_agrees"])
        for key, (lo, hi) in horizontal_band(landings).items():
            spin, impact, lean, lateral = key
            model = moving_standing_band(spin, impact, lean, lateral)
            m_lo, m_hi = math.degrees(model.lowest), math.degrees(model.highest)
            w.writerow([spin, impact, lean, lateral, f"{lo:.2f}", f"{hi:.2f}", gaps[key], f"{m_lo:.2f}", f"{m_hi:.2f}",
                        str(model.extrapolated).lower(), str(edge_agrees(lo, m_lo, tilts_deg, True)).lower(),
                        str(edge_agrees(hi, m_hi, tilts_deg, False)).lower()])


def read_horizontal(path: Path) -> list[Landing]:
    """The landings of a ``horizontal.csv`` written by :func:`write_horizontal`."""
    with open(path, newline="") as f:
        return [Landing(float(r["spin_rad_s"]), float(r["impact_m_s"]), float(r["tilt_deg"]), r["stood"] == "true",
                        float(r["lean_speed_m_s"]) + 0.0, float(r["lateral_speed_m_s"]) + 0.0,
                        (float(r["rest_dx_m"]), float(r["rest_dy_m"])))
                for r in csv.DictReader(f)]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python tools/standing_band.py", description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="docs/results/standing", help="output directory "
                        "(default: docs/results/standing)")
    parser.add_argument("--horizontal", action="store_true", help="measure the landing with horizontal speed "
                        "(spins 3, 3.7, 4.5 rad/s at 1.8 m/s; -0.3..0.3 m/s towards the lean, 0.05-0.8 m/s along "
                        "the edge; tilts 4-34 deg) into horizontal.csv and horizontal_band.csv")
    parser.add_argument("--from-csv", metavar="PATH", help="with --horizontal: read the landings from an earlier "
                        "horizontal.csv instead of simulating them (the band file is written anew)")
    args = parser.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    if args.horizontal:
        landings = read_horizontal(Path(args.from_csv)) if args.from_csv else measure_horizontal(Box(), progress=True)
        write_horizontal(landings, out)
        bands = list(csv.DictReader((out / "horizontal_band.csv").open()))
        agree = sum((r["lowest_agrees"] == "true") + (r["highest_agrees"] == "true") for r in bands)
        print(f"wrote {out / 'horizontal.csv'} and {out / 'horizontal_band.csv'}: {agree} of {2 * len(bands)} "
              "band edges within one tilt step of the model's")
        return 0
    box = Box()
    landings = measure(box, progress=True)
    with open(out / "standing.csv", "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["spin_rad_s", "impact_m_s", "tilt_deg", "stood"])
        for x in landings:
            w.writerow([x.spin, x.impact, f"{x.tilt_deg:.3f}", str(x.stood).lower()])
    with open(out / "band.csv", "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["spin_rad_s", "impact_m_s", "lowest_tilt_deg", "highest_tilt_deg"])
        for (spin, impact), (lo, hi) in band(landings).items():
            w.writerow([spin, impact, f"{lo:.2f}", f"{hi:.2f}"])
    print(f"wrote {out / 'standing.csv'} and {out / 'band.csv'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
