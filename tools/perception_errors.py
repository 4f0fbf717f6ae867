"""The perception's error over seeded random poses: every estimator of the object's shape on the same images.

Regenerate the tables of ``docs/perception.md`` with ``python tools/perception_errors.py`` (the default
box), ``python tools/perception_errors.py --object ycb-tomato-soup-can`` (a lying can) and the same with
``--standing`` (the can standing on an end: position only, it has no yaw).
"""

from __future__ import annotations

import argparse
import math
from dataclasses import dataclass

import numpy as np

from flipopt.box import Box, BoxPose
from flipopt.objects import catalogue_box
from flipopt.perception.estimators import estimators_for, get_estimator
from flipopt.perception.pipeline import estimate_error, segment_image
from flipopt.sim.scene import Scene, SimConfig

AXIS_ALIGNED_YAWS = (0.0, 0.5 * math.pi, -0.5 * math.pi, math.pi)
"""The yaws along the world axes [rad], where the paper's method fails (Sec. VI.A)."""


@dataclass(frozen=True)
class Trial:
    """One pose, one estimator: the pose [m, rad], whether its yaw is axis-aligned, the errors
    (position [m], yaw [deg]) and the estimated footprint [m]."""

    pose: BoxPose
    aligned: bool
    estimator: str
    position_m: float
    yaw_deg: float
    length: float
    width: float


def random_poses(n: int, seed: int = 0, *, aligned_share: float = 0.5,
                 radius: tuple[float, float] = (0.42, 0.80),
                 azimuth_deg: float = 135.0) -> list[tuple[BoxPose, bool]]:
    """``n`` seeded poses: radius [m] from the base and azimuth within +-``azimuth_deg`` uniform; every
    pose with index ``i`` where ``floor((i+1) * share) > floor(i * share)`` takes an axis-aligned yaw,
    the others a uniform one. Returns (pose, aligned) pairs."""
    rng = np.random.default_rng(seed)
    out = []
    for i in range(n):
        r = rng.uniform(*radius)
        azimuth = math.radians(rng.uniform(-azimuth_deg, azimuth_deg))
        aligned = math.floor((i + 1) * aligned_share) > math.floor(i * aligned_share)
        yaw = float(rng.choice(AXIS_ALIGNED_YAWS)) if aligned else rng.uniform(-math.pi, math.pi)
        out.append((BoxPose(r * math.cos(azimuth), r * math.sin(azimuth), yaw), aligned))
    return out


def measure(n: int = 100, *, seed: int = 0, noise_sigma: float = 0.001, box: Box = Box(),
            estimators: tuple[str, ...] | None = None, sim_config: SimConfig | None = None,
            standing: bool = False) -> list[Trial]:
    """Render each of :func:`random_poses` once (the arm at its perception posture) and run every estimator
    (default: every one of the box's shape; standing: the standing cylinder's) on the same segment, with depth noise
    ``noise_sigma`` [m] seeded per pose; ``standing``: the object on its end face (its yaw error is NaN)."""
    names = tuple(estimators or (("standing-cylinder",) if standing else
                                 tuple(n for n in estimators_for(box.shape) if n != "standing-cylinder")))
    trials = []
    with Scene(box, config=sim_config or SimConfig()) as scene:
        scene.reset_arm(scene.robot.description.perception_q)
        for i, (pose, aligned) in enumerate(random_poses(n, seed)):
            scene.place_box(pose, standing=standing)
            segment = segment_image(scene.render(), noise_sigma=noise_sigma, seed=seed * 100003 + i)
            for name in names:
                estimate = get_estimator(name)(segment)
                error = estimate_error(estimate, box, pose)
                trials.append(Trial(pose, aligned, name, error["position_m"], error["yaw_deg"], estimate.length,
                                    estimate.width))
    return trials


def summarise(trials: list[Trial]) -> dict[tuple[str, str], dict[str, float]]:
    """Per (estimator, "random" | "axis-aligned" | "all"): the count, the median and 95th percentile
    of the position error [mm] and of the yaw error [deg], the mean footprint [mm]."""
    out = {}
    for name in sorted({t.estimator for t in trials}):
        for group in ("random", "axis-aligned", "all"):
            sel = [t for t in trials
                   if t.estimator == name and (group == "all" or t.aligned == (group == "axis-aligned"))]
            if not sel:
                continue
            pos = np.array([t.position_m for t in sel]) * 1e3
            yaw = np.array([t.yaw_deg for t in sel])
            if np.isnan(yaw).all():  # a standing cylinder: no yaw
                yaw = np.full(1, math.nan)
            out[(name, group)] = {
                "n": len(sel), "position_p50_mm": float(np.median(pos)),
                "position_p95_mm": float(np.percentile(pos, 95)),
                "position_max_mm": float(pos.max()), "yaw_p50_deg": float(np.median(yaw)),
                "yaw_p95_deg": float(np.percentile(yaw, 95)), "yaw_max_deg": float(yaw.max()),
                "length_mm": float(np.mean([t.length for t in sel]) * 1e3),
                "width_mm": float(np.mean([t.width for t in sel]) * 1e3)}
    return out


def markdown_table(summary: dict[tuple[str, str], dict[str, float]]) -> str:
    """The summary as a Markdown table."""
    lines = ["| estimator | yaws | n | position p50 / p95 / max [mm] | yaw p50 / p95 / max [deg] | footprint [mm] |",
             "|---|---|---|---|---|---|"]
    for (name, group), s in summary.items():
        yaw = ("none (standing)" if math.isnan(s["yaw_p50_deg"]) else
               f"{s['yaw_p50_deg']:.2f} / {s['yaw_p95_deg']:.2f} / {s['yaw_max_deg']:.2f}")
        lines.append(f"| {name} | {group} | {s['n']} | {s['position_p50_mm']:.2f} / {s['position_p95_mm']:.2f} / "
                     f"{s['position_max_mm']:.2f} | {yaw} | {s['length_mm']:.1f} x {s['width_mm']:.1f} |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> None:
    """Command line: print the error table (``--poses``, ``--seed``, ``--noise`` [m], ``--object`` by name)."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--poses", type=int, default=100)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--noise", type=float, default=0.001, help="depth noise sigma along the ray [m]")
    parser.add_argument("--object", default="default-box", help="a catalogue object (docs/objects.md)")
    parser.add_argument("--standing", action="store_true", help="the object stands on an end (a cylinder)")
    args = parser.parse_args(argv)
    box = catalogue_box(args.object)
    if args.standing and not box.is_cylinder:
        parser.error(f"--standing is for cylinders; {args.object} is a box")
    trials = measure(args.poses, seed=args.seed, noise_sigma=args.noise, box=box, standing=args.standing)
    print(f"{args.poses} poses of the {args.object} ({box.describe()}{', standing' if args.standing else ''}), seed "
          f"{args.seed}, depth noise {args.noise * 1e3:g} mm\n")
    print(markdown_table(summarise(trials)))


if __name__ == "__main__":
    main()
