"""The generated problem sets in ``problems/``, written deterministically (seeded) from this file.

``python -m flipopt.problemsets [--out DIR]`` (re)writes ``random200.toml``, ``random100.toml``,
``axis_aligned.toml``, ``hard.toml``, ``place100.toml``, one ``random100_<object>.toml`` per catalogue
object the gripper can hold and one ``random200_<robot>.toml`` per other robot (default DIR: the data dir's
``problems/``); the same code gives the same bytes. ``default.toml``, ``paper_table1.toml`` and
``soup_can.toml`` are written by hand. The sets use the default box (the per-object sets their object),
the default scene (the per-robot sets their robot) and the quarter flip; poses are
world x, y [m] of the object's centre and yaw [rad] about world z (``docs/problem-sets.md``);
``place100.toml``'s poses also have a target.
"""

from __future__ import annotations

import argparse
import math
import zlib
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from flipopt.box import DEFAULT_FRICTION, BoxPose
from flipopt.errors import GraspError
from flipopt.grasp import plan_grasp
from flipopt.objects import CATALOGUE, DEFAULT_OBJECT, catalogue_box
from flipopt.resources import data_dir
from flipopt.robot.model import RobotModel
from flipopt.robot.reach import ReachBands

RADIUS_M = (0.45, 0.78)
"""Distances from the base axis of the random workspace [m], inside the 0.418-0.817 m where the IK finds
top-down picks of the default box (:class:`flipopt.robot.reach.ReachBand`)."""

AZIMUTH_RAD = 2.36
"""Largest |azimuth| of a pose about world z [rad] (+-135 deg: not behind the robot)."""

MEASURED_REACH_M = (0.418, 0.817)
"""Radii [m] between which every planner plans top-down picks of the default box, at every azimuth and
yaw probed (``docs/problem-sets.md``); ``hard.toml`` lies just inside them."""

_DEFAULT_BOX = f"""\
[box]
size = [0.20, 0.05, 0.08]
mass = 0.2
friction = {DEFAULT_FRICTION}
"""

_SHARED = """\
[scene]
table_height = 0.0

[flip]
turn = "quarter"
aim = 0.9
"""


@dataclass(frozen=True)
class GeneratedSet:
    """A problem set as written: its name, header comment (lines without ``# ``) and poses.

    Attributes:
        poses: (id, x [m], y [m], yaw [rad]), world frame.
        exact_yaw: write yaws with every digit (``repr``) instead of 6 decimals.
        targets: a flip to a place per pose: where the box must come to rest (x, y [m]), in pose order;
            None: no targets.
        object_name: a catalogue object (``[object] name``); None: the default box (``[box]``).
        robot: the robot (``[scene] robot``); None: the default robot (no line).
    """

    name: str
    header: str
    poses: tuple[tuple[str, float, float, float], ...]
    exact_yaw: bool = False
    targets: tuple[tuple[float, float], ...] | None = None
    object_name: str | None = None
    robot: str | None = None

    def toml(self) -> str:
        """The file's text."""
        comment = "\n".join(f"# {line}" for line in self.header.split("\n"))
        yaw = repr if self.exact_yaw else (lambda v: f"{v:.6f}")
        land = ([""] * len(self.poses) if self.targets is None
                else [f"land_at = [{tx:.6f}, {ty:.6f}]\n" for tx, ty in self.targets])
        poses = "\n".join(f'[[pose]]\nid = "{pid}"\nx = {x:.6f}\ny = {y:.6f}\nyaw = {yaw(float(t))}\n{land[i]}'
                          for i, (pid, x, y, t) in enumerate(self.poses))
        obj = _DEFAULT_BOX if self.object_name is None else f'[object]\nname = "{self.object_name}"\n'
        shared = _SHARED if self.robot is None else _SHARED.replace(
            "table_height = 0.0\n", f'table_height = 0.0\nrobot = "{self.robot}"\n', 1)
        return f'{comment}\n\nname = "{self.name}"\n\n{obj}\n{shared}\n{poses}'


def _polar(r: np.ndarray, a: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    return r * np.cos(a), r * np.sin(a)


def random200() -> GeneratedSet:
    """200 seeded random poses over the workspace (radius, azimuth, yaw uniform): the benchmark's set."""
    rng = np.random.default_rng(0)
    r = rng.uniform(*RADIUS_M, 200)
    a = rng.uniform(-AZIMUTH_RAD, AZIMUTH_RAD, 200)
    yaw = rng.uniform(-math.pi, math.pi, 200)
    x, y = _polar(r, a)
    poses = tuple((f"r{i:03d}", x[i], y[i], yaw[i]) for i in range(200))
    header = """\
A seeded random set of 200 box poses (numpy default_rng(0)): radius from the base axis uniform in
[0.45, 0.78] m, azimuth uniform in [-2.36, 2.36] rad (+-135 deg, not behind the robot), yaw uniform in
[-pi, pi). Top-down picks of the default box are reachable from about 0.42 to 0.80 m (docs/planners.md).
Regenerate: see docs/problem-sets.md."""
    return GeneratedSet("random200", header, poses)


def random100() -> GeneratedSet:
    """The first 100 poses of :func:`random200` (the simulated benchmark's set)."""
    header = """\
The first 100 poses of random200.toml (the simulated benchmark's set): seeded random box poses (numpy
default_rng(0)), radius from the base axis uniform in [0.45, 0.78] m, azimuth uniform in [-2.36, 2.36]
rad (+-135 deg, not behind the robot), yaw uniform in [-pi, pi). Top-down picks of the default box are
reachable from about 0.42 to 0.80 m (docs/planners.md). Regenerate: see docs/problem-sets.md."""
    return GeneratedSet("random100", header, random200().poses[:100])


ROBOT_RADIUS_M: dict[str, tuple[float, float]] = {"panda": (0.35, 0.76)}
"""The radii [m] of each other robot's random set: 0.04 m inside the range where the planners' key poses
reach every top-down pick of the default box probed (``python tools/reach_sweep.py --robot panda``: none of
24 random azimuths and yaws fails from 0.31 to 0.80 m, 6 of 24 at 0.30 m)."""


def robot_random200(robot: str) -> GeneratedSet:
    """200 seeded random poses of the default box over robot ``robot``'s workspace (seed: the CRC-32 of its
    name): radius uniform in :data:`ROBOT_RADIUS_M`, azimuth and yaw as :func:`random200`."""
    seed = zlib.crc32(robot.encode())
    rng = np.random.default_rng(seed)
    inner, outer = ROBOT_RADIUS_M[robot]
    r = rng.uniform(inner, outer, 200)
    a = rng.uniform(-AZIMUTH_RAD, AZIMUTH_RAD, 200)
    yaw = rng.uniform(-math.pi, math.pi, 200)
    x, y = _polar(r, a)
    poses = tuple((f"r{i:03d}", x[i], y[i], yaw[i]) for i in range(200))
    header = f"""\
200 seeded random poses of the default box for the robot {robot} (robots/{robot}; numpy default_rng({seed}),
the CRC-32 of its name): radius from the base axis uniform in [{inner:.2f}, {outer:.2f}] m (0.04 m inside the
range where its key poses reach every pick probed: tools/reach_sweep.py), azimuth uniform in [-2.36, 2.36]
rad, yaw uniform in [-pi, pi). Regenerate: see docs/problem-sets.md."""
    return GeneratedSet(f"random200_{robot}", header, poses, robot=robot)


def axis_aligned() -> GeneratedSet:
    """40 poses whose box edges lie along world x and y: yaw 0, pi/2, pi, -pi/2, exactly (6 poses each)
    and within 1e-3 rad (4 each); positions seeded random over the random sets' workspace."""
    rng = np.random.default_rng(1)
    r = rng.uniform(*RADIUS_M, 40)
    a = rng.uniform(-AZIMUTH_RAD, AZIMUTH_RAD, 40)
    x, y = _polar(r, a)
    bases = (0.0, math.pi / 2, math.pi, -math.pi / 2)
    offsets = (0.0,) * 6 + (1e-3, 1e-3, -1e-3, -1e-3)
    poses = tuple((f"a{i:03d}", x[i], y[i], math.remainder(bases[i % 4] + offsets[i // 4], 2 * math.pi))
                  for i in range(40))
    header = """\
40 box poses aligned with the world axes, where the paper's corner-based perception failed (its corners
are the points of extreme x and y, ambiguous along an edge parallel to an axis). Yaw exactly 0, pi/2,
pi or -pi/2 (a000-a023, 6 of each, written with every digit) or +-1e-3 rad off them (a024-a039, 4
of each); positions seeded (numpy default_rng(1)) like random200.toml: radius uniform in [0.45, 0.78] m,
azimuth uniform in [-2.36, 2.36] rad. Regenerate: see docs/problem-sets.md."""
    return GeneratedSet("axis_aligned", header, poses, exact_yaw=True)


def hard() -> GeneratedSet:
    """40 poses at the edge of the workspace: 10 just inside the inner reach limit, 10 just inside the
    outer one, 10 at azimuth near +-2.36 rad, and 10 in the corners (both at once); yaw uniform."""
    rng = np.random.default_rng(2)
    inner, outer = (0.425, 0.45), (0.78, 0.81)
    side = rng.uniform(2.30, AZIMUTH_RAD, 20) * np.where(np.arange(20) % 2, -1.0, 1.0)
    groups = (
        ("inner", rng.uniform(*inner, 10), rng.uniform(-AZIMUTH_RAD, AZIMUTH_RAD, 10)),
        ("outer", rng.uniform(*outer, 10), rng.uniform(-AZIMUTH_RAD, AZIMUTH_RAD, 10)),
        ("side", rng.uniform(*RADIUS_M, 10), side[:10]),
        ("corner", np.concatenate([rng.uniform(*inner, 5), rng.uniform(*outer, 5)]), side[10:]),
    )
    yaw = rng.uniform(-math.pi, math.pi, 40)
    poses: list[tuple[str, float, float, float]] = []
    for name, r, a in groups:
        x, y = _polar(r, a)
        poses += [(f"{name}{i:02d}", x[i], y[i], yaw[len(poses)]) for i in range(10)]
    header = """\
40 box poses at the edge of the workspace (numpy default_rng(2)): inner00-09 at radius uniform in
[0.425, 0.45] m, outer00-09 in [0.78, 0.81] m (both at azimuth uniform in [-2.36, 2.36] rad),
side00-09 at azimuth +-[2.30, 2.36] rad (radius in [0.45, 0.78] m), corner00-04 inner and corner05-09
outer radius at azimuth +-[2.30, 2.36] rad; yaw uniform in [-pi, pi). Measured: every planner (ik,
ruckig, opt) picks the default box top-down from 0.418 to 0.817 m at every azimuth and yaw probed, and
plans all 40 (docs/problem-sets.md). Regenerate: see docs/problem-sets.md."""
    return GeneratedSet("hard", header, tuple(poses))


PLACE_DISTANCE_M = (0.1, 0.3)
"""Distances of ``place100``'s targets from the pick position [m] (issue 14's range)."""

PLACE_RADIUS_M = (0.33, 0.82)
"""Distances of ``place100``'s targets from the base axis [m]: inside the measured 0.31-0.83 m at which
the quarter flip's box can be brought to rest (:meth:`flipopt.release.targets.ReleaseTargets.rest_radius_band`,
docs/planners.md), by 1-2 cm."""


def _place_target(rng: np.random.Generator, x: float, y: float, yaw: float) -> tuple[tuple[float, float], int]:
    """A target PLACE_DISTANCE_M from (x, y) in a uniform random direction, drawn again until it lies in
    PLACE_RADIUS_M, within AZIMUTH_RAD of world x and outside the box's start footprint; the target and the
    number of draws refused."""
    refused = 0
    while True:
        d, b = rng.uniform(*PLACE_DISTANCE_M), rng.uniform(-math.pi, math.pi)
        tx, ty = x + d * math.cos(b), y + d * math.sin(b)
        along = math.cos(yaw) * (tx - x) + math.sin(yaw) * (ty - y)
        across = -math.sin(yaw) * (tx - x) + math.cos(yaw) * (ty - y)
        inside_start = abs(along) < 0.1 and abs(across) < 0.025
        r = math.hypot(tx, ty)
        if PLACE_RADIUS_M[0] <= r <= PLACE_RADIUS_M[1] and abs(math.atan2(ty, tx)) <= AZIMUTH_RAD and not inside_start:
            return (tx, ty), refused
        refused += 1


def place100() -> GeneratedSet:
    """The first 100 poses of :func:`random200`, each with a target 0.1-0.3 m away in a random direction
    that the arm can reach (:func:`_place_target`): the flip-to-a-place benchmark's set."""
    rng = np.random.default_rng(3)
    poses = random200().poses[:100]
    targets, refused = [], 0
    for _, x, y, yaw in poses:
        target, n = _place_target(rng, x, y, yaw)
        targets.append(target)
        refused += n
    header = f"""\
The first 100 poses of random200.toml, each with a target (land_at, world x, y [m]) where the box must
come to rest standing: distance from the pick position uniform in [0.1, 0.3] m, direction uniform (numpy
default_rng(3)), drawn again until the target lies 0.33-0.82 m from the base axis (the quarter flip
brings the box to rest 0.31-0.83 m from it, docs/planners.md), within 2.36 rad of world x and outside
the box's start footprint. {refused} of {refused + len(poses)} draws were drawn again: that share of
targets 0.1-0.3 m from these picks in random directions lies beyond the arm's reach (flipopt refuses
them, naming the reachable band). Regenerate: see docs/problem-sets.md."""
    return GeneratedSet("place100", header, poses, targets=tuple(targets))


PICK_MARGIN_M = 0.04
"""How far inside an object's top-down pick range its random set's radii lie [m]."""

STORED_RADII_M: dict[str, tuple[float, float]] = {
    "ycb-sugar-box": (0.44891288803362506, 0.7773798076781686),
    "ycb-pudding-box": (0.44891288803362506, 0.7773798076781686),
    "ycb-gelatin-box": (0.4482107298932746, 0.77794620850029),
    "ycb-potted-meat-can": (0.4486024963213025, 0.7776527380251349),
    "ycb-tomato-soup-can": (0.4482107298932746, 0.77794620850029),
}
"""The radii [m] the shipped ``random100_<object>`` sets were drawn in, kept so that the generator writes
those files byte for byte: :data:`PICK_MARGIN_M` inside the bound flipopt then derived from the iiwa's link
lengths and joint 4's limit (0.408-0.818 m, the law of cosines), which the band measured with the IK
replaced. Every pose of them lies inside the measured band (``tests/robot/test_reach.py``); a new object's
set is drawn inside the measured band."""


def pick_radius_band(name: str, robot: RobotModel | None = None) -> tuple[float, float]:
    """The radii [m] from the base axis of catalogue object ``name``'s random set: for a shipped set those it
    was drawn in (:data:`STORED_RADII_M`), else the object's top-down pick range (the
    :class:`flipopt.robot.reach.ReachBand` measured with the IK at the heights of its pick and of the pose
    above it, :func:`flipopt.grasp.plan_grasp`) less :data:`PICK_MARGIN_M` at each end.

    Args:
        robot: the robot whose reach bounds it (default: flipopt's iiwa 14 + WSG-50 at the origin); the
            shipped sets are the default robot's.

    Raises:
        GraspError: the gripper cannot hold the object.
    """
    default = robot is None
    robot = RobotModel() if robot is None else robot
    grasp = plan_grasp(catalogue_box(name), BoxPose(0.6, 0.0, 0.0), robot)
    if default and name in STORED_RADII_M:
        return STORED_RADII_M[name]
    band = ReachBands.of(robot).band(robot, (grasp.T_world_tcp_pick[2, 3], grasp.T_world_tcp_above[2, 3]))
    return band.inner_m + PICK_MARGIN_M, band.outer_m - PICK_MARGIN_M


def object_set_name(name: str) -> str:
    """The file stem of catalogue object ``name``'s random set: ``random100_sugar_box`` for ``ycb-sugar-box``."""
    return "random100_" + name.removeprefix("ycb-").replace("-", "_")


def object_random100(name: str) -> GeneratedSet:
    """100 seeded random poses of catalogue object ``name`` (seed: the CRC-32 of its name, so each object
    has poses of its own that nothing was tuned on): radius uniform in :func:`pick_radius_band`, azimuth
    and yaw as :func:`random200`."""
    seed = zlib.crc32(name.encode())
    rng = np.random.default_rng(seed)
    band = pick_radius_band(name)
    r = rng.uniform(*band, 100)
    a = rng.uniform(-AZIMUTH_RAD, AZIMUTH_RAD, 100)
    yaw = rng.uniform(-math.pi, math.pi, 100)
    x, y = _polar(r, a)
    poses = tuple((f"o{i:03d}", x[i], y[i], yaw[i]) for i in range(100))
    header = f"""\
100 seeded random poses of the catalogue object {name} (docs/objects.md), lying as the catalogue says
(numpy default_rng({seed}), the CRC-32 of its name): radius from the base axis uniform in [{band[0]:.3f},
{band[1]:.3f}] m (0.04 m inside the range where the arm can point the tcp down at this object's pick and
approach heights), azimuth uniform in [-2.36, 2.36] rad, yaw uniform in [-pi, pi). Regenerate: see
docs/problem-sets.md."""
    return GeneratedSet(object_set_name(name), header, poses, object_name=name)


def held_objects() -> tuple[str, ...]:
    """The catalogue objects other than the default box that the gripper can hold (those
    :func:`flipopt.grasp.plan_grasp` does not refuse), in catalogue order."""
    held = []
    for name in CATALOGUE:
        try:
            pick_radius_band(name)
        except GraspError:
            continue
        if name != DEFAULT_OBJECT:
            held.append(name)
    return tuple(held)


def _object_generator(name: str) -> Callable[[], GeneratedSet]:
    def generate() -> GeneratedSet:
        return object_random100(name)

    generate.__name__ = generate.__qualname__ = object_set_name(name)
    return generate


def _robot_generator(robot: str) -> Callable[[], GeneratedSet]:
    def generate() -> GeneratedSet:
        return robot_random200(robot)

    generate.__name__ = generate.__qualname__ = f"random200_{robot}"
    return generate


OBJECT_SETS = ("ycb-cracker-box", "ycb-sugar-box", "ycb-pudding-box", "ycb-gelatin-box", "ycb-potted-meat-can",
               "ycb-tomato-soup-can")
"""The catalogue objects with a random set of their own: :func:`held_objects` (a test holds the two equal)."""

GENERATED: tuple[Callable[[], GeneratedSet], ...] = (
    random200, random100, axis_aligned, hard, place100, *(_object_generator(name) for name in OBJECT_SETS),
    *(_robot_generator(robot) for robot in ROBOT_RADIUS_M))
"""The generators of every generated set, in the order they are written."""


def write_all(out: str | Path | None = None) -> list[Path]:
    """(Re)write every generated set into ``out`` (default: the data dir's ``problems/``); the paths."""
    out = Path(out) if out is not None else data_dir("problems")
    out.mkdir(parents=True, exist_ok=True)
    paths = []
    for generate in GENERATED:
        problem_set = generate()
        path = out / f"{problem_set.name}.toml"
        path.write_text(problem_set.toml())
        paths.append(path)
    return paths


def main(argv: list[str] | None = None) -> int:
    """``python -m flipopt.problemsets [--out DIR]``."""
    parser = argparse.ArgumentParser(prog="python -m flipopt.problemsets", description=__doc__.split("\n")[0])
    parser.add_argument("--out", default=None, help="folder to write to (default: the data dir's problems/)")
    for path in write_all(parser.parse_args(argv).out):
        print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
