"""How far from the base axis a top-down pick can lie: a band measured with flipopt's own IK, per robot.

A top-down pick needs the tcp pointing straight down at the pick and at the pose above it. The planners
find those configurations with :class:`flipopt.robot.ik.PoseIK` (``flipopt/planners/keyposes.py``):
seeded from the start posture with joint 1 turned to the box's azimuth, the pose above first, then down
the vertical line to the pick in :data:`DESCENT_SAMPLES` steps, each seeded from the last. The
:class:`ReachBand` of a robot at those tcp heights is the least and largest horizontal distance from the
base axis at which that same procedure succeeds, found by a scan and a bisection to
:data:`BAND_TOLERANCE_M` (both ends on the reached side), so that a pose the check passes is one the
IK reaches and a pose it refuses is one the IK refuses: no formula of link lengths (which misses link
offsets and asymmetric joint ranges: the Panda's) stands in for it.

Where it is measured: along the base's x axis (azimuth 0 about joint 1, in the base frame), with the pads
closing across the arm's vertical plane (:func:`flipopt.grasp.reference_closing_direction`: the grasp
:func:`flipopt.grasp.plan_grasp` turns towards, of the two a box offers), seeded from the home posture.
That is representative because the problem is the same at every azimuth (joint 1 turns the whole arm about
the base axis; only joint 1's own range cuts it off, behind the robot) and because another closing
direction turns the tool about its own axis, which joint 7 takes up where its range allows. Checked
(default box, tcp at 0.04 and 0.14 m): the iiwa 14 + WSG-50's band, 0.418-0.817 m, is the same to the
millimetre at azimuths 0, +-1.5, +-2.36 and 2.9 rad with closing directions turned 0, +-45 and +-90 deg,
and the IK reaches every radius between its ends (a 2 mm sweep). The Franka Panda's (example-robot-data,
seeded from the same home posture) is 0.136-0.802 m: its outer end holds within 6 mm at those azimuths and
turns (0.796 m with the closing direction turned +45 deg; one probe, azimuth -2.36 rad turned +45 deg,
loses the pose beyond 0.40 m), but its inner end does not: near the base axis the IK's walk from that
posture takes other branches, so the inner end moves between 0.13 and 0.64 m with the azimuth and the
closing direction, and 2-6 mm stretches between 0.26 and 0.30 m are missed (turned +45 deg, stretches of
1-5 cm between 0.15 and 0.44 m) (a scan step narrower than :data:`SCAN_STEP_M` would find them, at several
times the cost). The check passes such a pose and the IK refuses it with its own message, as it refuses a
pose beyond joint 1's range or a closing direction joint 7 cannot take.

Bands are kept per robot and heights in a :class:`ReachBands`: in memory for each robot model object (for
as long as it lives, :meth:`ReachBands.of`) and on disk under
:func:`flipopt.runtime.disk_cache.cache_root` (``reach-bands/``), keyed by the robot's identity (name,
the hash of its description's files, its arm joints, tcp frame and position limits, its base's tilt), the
heights relative to the base, the IK's seed and margin, and the code and solver versions, so that an
entry is never stale. Measuring costs 0.15-0.3 s for the iiwa and 0.1-1 s for the Panda (idle to loaded
machine, two cores); a band kept in memory about 50 microseconds (its key), one read from the disk about a
millisecond.
"""

from __future__ import annotations

import functools
import hashlib
import itertools
import json
import math
import weakref
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from importlib.metadata import version
from pathlib import Path
from typing import ClassVar

import numpy as np

from flipopt.errors import InvalidValueError, UnreachableError
from flipopt.robot.ik import PoseIK
from flipopt.robot.model import RobotModel
from flipopt.runtime.disk_cache import cache_root, files_fingerprint, source_fingerprint
from flipopt.runtime.files import write_atomically

DESCENT_SAMPLES = 5
"""Configurations along the vertical line from above to the pick (both included): the planners' key
poses (:func:`flipopt.planners.keyposes.key_configurations`) and the band's measurement walk it alike."""

BAND_TOLERANCE_M = 1e-3
"""How close to the true edge of the IK's reach each end of a band is measured [m] (both ends lie on
the reached side)."""

SCAN_STEP_M = 0.02
"""Step of the scan [m] that finds the radii the IK reaches before the bisection refines the band's ends
(a reached stretch narrower than this can be missed)."""

FORMAT_VERSION = 1
"""Version of a stored band's layout and of how it is measured; part of the key."""



@dataclass(frozen=True)
class ReachBand:
    """The horizontal distances from the base axis at which the IK points the tcp down at every height.

    Attributes:
        inner_m, outer_m: least and largest distance [m] (nan, nan: no distance works).
        tcp_heights_m: the tcp heights it was measured at, world z [m], highest first.
    """

    inner_m: float
    outer_m: float
    tcp_heights_m: tuple[float, ...]

    @property
    def empty(self) -> bool:
        """Whether no distance works."""
        return not self.inner_m <= self.outer_m

    def contains(self, distance_m: float) -> bool:
        """Whether a pick ``distance_m`` [m] from the base axis lies in the band."""
        return not self.empty and self.inner_m <= distance_m <= self.outer_m

    def describe(self) -> str:
        """``0.418-0.817 m`` (each end rounded into the band, to the millimetre), or ``no distance``."""
        if self.empty:
            return "no distance"
        inner, outer = math.ceil(self.inner_m * 1000 - 1e-6) / 1000, math.floor(self.outer_m * 1000 + 1e-6) / 1000
        return f"{inner:.3f}-{outer:.3f} m"

    def how_measured(self) -> str:
        """Where the band comes from, for messages: the IK, the heights and the azimuth."""
        heights = " and ".join(f"{z:.3f}" for z in self.tcp_heights_m)
        return (f"measured with the IK along the base's x axis, the tcp pointing down at heights {heights} m; "
                "elsewhere joint 1's range or the grasp's turn can narrow it")


class ReachBands:
    """Measured reach bands by key (:func:`band_key`), in memory and, unless ``store`` is False, on disk.

    Hold one to keep bands (a planner's robot has its own: :meth:`of`); :meth:`band` measures a band
    only the first time it is asked for.
    """

    _of_robot: ClassVar[weakref.WeakKeyDictionary[RobotModel, ReachBands]] = weakref.WeakKeyDictionary()

    def __init__(self, store: bool = True):
        self.store = store
        self._bands: dict[tuple[object, ...], ReachBand] = {}

    @classmethod
    def of(cls, robot: RobotModel) -> ReachBands:
        """The bands kept for ``robot`` (this model object: they live as long as it does)."""
        bands = cls._of_robot.get(robot)
        if bands is None:
            bands = cls._of_robot[robot] = cls()
        return bands

    def __len__(self) -> int:
        return len(self._bands)

    def band(self, robot: RobotModel, tcp_heights: Iterable[float], *, seed: Sequence[float] | None = None,
             limit_margin: float = 0.02) -> ReachBand:
        """The band of ``robot`` at ``tcp_heights`` (world z [m]), from memory, the disk or
        :func:`measure_band` (arguments as there)."""
        heights = _heights(tcp_heights)
        seed = tuple(float(v) for v in (robot.description.home_q if seed is None else seed))
        base, relative = _base_and_heights(robot, heights)
        memory_key = (robot.description, tuple(robot.limits.lower), tuple(robot.limits.upper), base, relative, seed,
                      float(limit_margin))  # what band_key hashes, but the files by name: cheap to build
        band = self._bands.get(memory_key)
        if band is not None:
            return band
        key = band_key(robot, heights, seed=seed, limit_margin=limit_margin)
        band = _load(key, heights) if self.store else None
        if band is None:
            band = measure_band(robot, heights, seed=seed, limit_margin=limit_margin)
            if self.store:
                _save(key, band)
        self._bands[memory_key] = band
        return band


def band_key(robot: RobotModel, tcp_heights: Iterable[float], *, seed: Sequence[float] | None = None,
             limit_margin: float = 0.02) -> str:
    """The hash naming a band (hex): the robot's identity (name, description files' hash, arm joints, tcp
    frame, position limits), its base's tilt (an upright base: the heights above it; another: its whole
    pose), the heights, the IK's seed and margin, and the code and solvers that measure it."""
    description, limits = robot.description, robot.limits
    base, heights = _base_and_heights(robot, _heights(tcp_heights))
    inputs = {
        "code": _code_fingerprint(),
        "robot": [description.name, files_fingerprint(str(description.urdf_source), str(description.toml_path)),
                  list(description.arm_joints), description.tcp_frame,
                  [float(v) for v in limits.lower], [float(v) for v in limits.upper]],
        "base": base,
        "heights": list(heights),
        "seed": [float(v) for v in (robot.description.home_q if seed is None else seed)],
        "limit_margin": float(limit_margin),
        "measure": [BAND_TOLERANCE_M, SCAN_STEP_M, DESCENT_SAMPLES],
    }
    return hashlib.sha256(json.dumps(inputs, sort_keys=True).encode()).hexdigest()


def measure_band(robot: RobotModel, tcp_heights: Iterable[float], *, seed: Sequence[float] | None = None,
                 limit_margin: float = 0.02, ik: PoseIK | None = None, azimuth_rad: float = 0.0,
                 closing_turn_rad: float = 0.0) -> ReachBand:
    """Measure the band of ``robot`` at ``tcp_heights`` (world z [m]) along the base's x axis (see the
    module's docstring): a scan in :data:`SCAN_STEP_M` steps out to the chain's length finds the longest
    stretch of radii the IK reaches, a bisection refines each end to :data:`BAND_TOLERANCE_M`.

    Args:
        seed: the start posture the planners seed from [rad] (default: the home posture); joint 1 is
            turned to the pick's azimuth, as the planners do.
        limit_margin: the IK's margin inside the position limits [rad] (the planners': the default).
        ik: the IK to measure with (default: a new :class:`PoseIK` of ``robot`` with ``limit_margin``).
        azimuth_rad: measure along the horizontal direction this far about the base axis from the base's x
            axis instead [rad] (to compare azimuths; the band kept is measured at 0).
        closing_turn_rad: turn the closing direction this far about the vertical from the one across the
            arm's plane [rad] (to compare grasps of a turned box; the band kept is measured at 0).
    """
    heights = _heights(tcp_heights)
    ik = ik or PoseIK(robot, limit_margin=limit_margin)
    start = np.array(robot.description.home_q if seed is None else seed, dtype=float)
    T = robot.T_world_base
    direction = T[:3, 0] - T[2, 0] * np.array([0.0, 0.0, 1.0])  # the base's x axis, horizontal
    direction = _turned(direction / np.linalg.norm(direction), azimuth_rad)
    closing = _turned(np.array([-direction[1], direction[0], 0.0]), closing_turn_rad)  # across the arm's plane
    approach = np.array([0.0, 0.0, -1.0])
    R_world_tcp = np.column_stack([np.cross(closing, approach), closing, approach])
    T_base_world = np.linalg.inv(T)

    def reached(radius: float) -> bool:
        targets = []
        for z in heights:
            T_world_tcp = np.eye(4)
            T_world_tcp[:3, :3] = R_world_tcp
            T_world_tcp[:3, 3] = [T[0, 3] + radius * direction[0], T[1, 3] + radius * direction[1], z]
            targets.append(T_world_tcp)
        q = start.copy()
        x_base, y_base = (T_base_world @ [*targets[0][:2, 3], 0.0, 1.0])[:2]
        q[0] = math.atan2(y_base, x_base)
        try:
            q = ik.solve(targets[0], q).q
            for upper, lower in itertools.pairwise(targets):
                for s in np.linspace(0.0, 1.0, DESCENT_SAMPLES):
                    target = upper.copy()
                    target[:3, 3] = (1 - s) * upper[:3, 3] + s * lower[:3, 3]
                    q = ik.solve(target, q).q
        except UnreachableError:
            return False
        return True

    radii = np.arange(0.0, _chain_length(robot) + SCAN_STEP_M, SCAN_STEP_M)
    hits = [reached(float(r)) for r in radii]
    runs, first = [], None
    for i, hit in enumerate([*hits, False]):
        if hit and first is None:
            first = i
        elif not hit and first is not None:
            runs.append((first, i - 1))
            first = None
    if not runs:
        return ReachBand(math.nan, math.nan, heights)
    lo, hi = max(runs, key=lambda run: run[1] - run[0])
    inner = float(radii[lo]) if lo == 0 else _edge(reached, float(radii[lo]), float(radii[lo - 1]))
    outer = _edge(reached, float(radii[hi]), float(radii[hi]) + SCAN_STEP_M)
    return ReachBand(inner, outer, heights)


def check_top_down_reach(robot: RobotModel, x: float, y: float, tcp_heights: Iterable[float],
                         what: str = "box", bands: ReachBands | None = None) -> None:
    """Raise :class:`UnreachableError` (status ``out_of_reach``, binding ``reach``) when a tcp pointing down
    at (``x``, ``y``) [m], world frame, lies outside the robot's measured :class:`ReachBand` at
    ``tcp_heights`` [m] (the pick and the pose above it), from ``bands`` (default: the robot's own,
    :meth:`ReachBands.of`)."""
    band = (bands or ReachBands.of(robot)).band(robot, tcp_heights)
    distance = math.hypot(x - robot.T_world_base[0, 3], y - robot.T_world_base[1, 3])
    if band.contains(distance):
        return
    place = f"{what} at x={x:.6g} m, y={y:.6g} m lies {_metres(distance)} m from the base axis"
    if band.empty:
        raise UnreachableError(
            f"{place}, but no top-down pick reaches tcp heights {' and '.join(f'{z:.3f}' for z in band.tcp_heights_m)}"
            " m at any distance from the base axis (measured with the IK along the base's x axis); lower the "
            "table or the approach", status="out_of_reach", binding="reach", value=distance, limit=None)
    beyond = not distance < band.outer_m
    where = "beyond the arm's reach" if beyond else "closer than the arm can reach pointing down"
    raise UnreachableError(
        f"{place}, {where}: top-down picks reach {band.describe()} from the base axis ({band.how_measured()}); "
        "move the box within that band",
        status="out_of_reach", binding="reach", value=distance, limit=band.outer_m if beyond else band.inner_m)


def _edge(reached: Callable[[float], bool], inside: float, outside: float) -> float:
    """The radius [m] within :data:`BAND_TOLERANCE_M` of the edge between ``inside`` (reached) and
    ``outside`` (not), on the reached side."""
    while abs(outside - inside) > BAND_TOLERANCE_M:
        middle = 0.5 * (inside + outside)
        if reached(middle):
            inside = middle
        else:
            outside = middle
    return inside


def _turned(v: np.ndarray, angle_rad: float) -> np.ndarray:
    """Horizontal vector ``v`` turned by ``angle_rad`` about the vertical."""
    c, s = math.cos(angle_rad), math.sin(angle_rad)
    return np.array([c * v[0] - s * v[1], s * v[0] + c * v[1], 0.0])


def _chain_length(robot: RobotModel) -> float:
    """An upper bound on the tcp's distance from joint 1's origin [m]: the lengths between the arm's joint
    origins and on to the tcp, summed (at the zero posture)."""
    q0 = np.zeros(robot.dof)
    frames = [*robot.description.arm_joints, robot.description.tcp_frame]
    poses = robot.frame_poses(q0, frames)
    points = [poses[name][:3, 3] for name in frames]
    return float(sum(np.linalg.norm(b - a) for a, b in itertools.pairwise(points)))


def _base_and_heights(robot: RobotModel,
                      heights: tuple[float, ...]) -> tuple[str | tuple[float, ...], tuple[float, ...]]:
    """What of the base pose a band depends on, and the heights it is measured at: for an upright base
    (its z axis the world's) ``"upright"`` and the heights above the base [m] (a base moved over the
    floor or turned about z poses the same problem in its own frame), else the whole pose and the
    world heights."""
    T = robot.T_world_base
    if np.allclose(T[:3, 2], (0.0, 0.0, 1.0), rtol=0.0, atol=1e-12):
        return "upright", tuple(round(z - float(T[2, 3]), 9) for z in heights)
    return tuple(float(v) for v in T.reshape(-1)), heights


@functools.lru_cache(maxsize=1)
def _code_fingerprint() -> str:
    """Hash of the code that measures a band and of the solvers' versions (placo, Pinocchio)."""
    return source_fingerprint(f"reach-bands {FORMAT_VERSION} placo {version('placo')} pin {version('pin')}",
                              ("robot/reach.py", "robot/ik.py"))


def _heights(tcp_heights: Iterable[float]) -> tuple[float, ...]:
    heights = tuple(sorted((float(z) for z in tcp_heights), reverse=True))
    if not heights or not all(math.isfinite(z) for z in heights):
        raise InvalidValueError(f"tcp heights must be one or more finite world z [m], got {heights}")
    return heights


def _cache_dir() -> Path | None:
    root = cache_root()
    return None if root is None else root / "reach-bands"


def _load(key: str, heights: tuple[float, ...]) -> ReachBand | None:
    directory = _cache_dir()
    if directory is None:
        return None
    try:
        data = json.loads((directory / f"{key}.json").read_text(encoding="utf-8"))
        return ReachBand(float(data["inner_m"]), float(data["outer_m"]), heights)
    except (OSError, ValueError, KeyError, TypeError):
        return None


def _save(key: str, band: ReachBand) -> None:
    directory = _cache_dir()
    if directory is None:
        return
    try:
        directory.mkdir(parents=True, exist_ok=True)
        text = json.dumps({"inner_m": band.inner_m, "outer_m": band.outer_m})
        write_atomically([(directory / f"{key}.json", [text])])
    except OSError:
        return


def _metres(value: float) -> str:
    """A distance [m] to the millimetre, or in three figures when it is too large for that to read."""
    return f"{value:.3f}" if value < 1e6 else f"{value:.3g}"
