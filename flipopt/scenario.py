"""Scenarios: the box, where it lies, the scene and the flip asked for, read from TOML in ``problems/``.

``problems/default.toml`` is the built-in default scenario (``load_scenario()`` with no path).
"""

from __future__ import annotations

import tomllib
from dataclasses import dataclass
from pathlib import Path

from flipopt.box import Box, BoxPose
from flipopt.errors import InvalidValueError, ScenarioFileError
from flipopt.resources import data_dir


@dataclass(frozen=True)
class Scenario:
    """One flip to do.

    Attributes:
        name: the scenario's name.
        box: the box.
        box_pose: where it rests on the table (world x, y [m], yaw [rad]).
        turn, aim: the flip asked for (see :class:`flipopt.physics.FlipSpec`).
        table_height: the table plane's height [m], world frame.
    """

    name: str
    box: Box
    box_pose: BoxPose
    turn: str | float = "quarter"
    aim: float = 0.9
    table_height: float = 0.0

    def flip_spec(self):
        """The flip asked for, as a :class:`flipopt.physics.FlipSpec`."""
        from flipopt.physics import FlipSpec

        return FlipSpec(turn=self.turn, aim=self.aim)


def default_scenario_path() -> Path:
    """``problems/default.toml``."""
    return data_dir("problems") / "default.toml"


def load_scenario(path: str | Path | None = None, pose_id: str | None = None) -> Scenario:
    """Read a scenario file (default: the built-in one); ``pose_id`` picks one of its ``[[pose]]``
    entries (default: the first)."""
    path = Path(path) if path is not None else default_scenario_path()
    try:
        data = tomllib.loads(path.read_text())
    except OSError as exc:
        raise ScenarioFileError(f"cannot read scenario {path}: {exc}") from exc
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioFileError(f"{path}: {exc}") from exc
    field = _Fields(path, data)
    box = field.build("box", Box, size=field.get("box.size", list), mass=field.get("box.mass", float),
                      friction=field.get("box.friction", float),
                      restitution=field.get("box.restitution", float, 0.0))
    poses = field.get("pose", list)
    if not poses:
        raise ScenarioFileError(f"{path}: at least one [[pose]] with id, x, y, yaw is needed")
    ids = [str(p.get("id", i)) for i, p in enumerate(poses)]
    if pose_id is None:
        index = 0
    elif pose_id in ids:
        index = ids.index(pose_id)
    else:
        raise ScenarioFileError(f"{path}: pose id {pose_id!r} not found; available: {', '.join(ids)}")
    pose = field.build(f"pose[{index}]", BoxPose, x=field.get(f"pose.{index}.x", float),
                       y=field.get(f"pose.{index}.y", float), yaw=field.get(f"pose.{index}.yaw", float, 0.0))
    turn = field.get("flip.turn", (str, float), "quarter")
    scenario = field.build(
        "scenario", Scenario, name=str(data.get("name", path.stem)), box=box, box_pose=pose, turn=turn,
        aim=field.get("flip.aim", float, 0.9), table_height=field.get("scene.table_height", float, 0.0),
    )
    field.build("flip", lambda: scenario.flip_spec())
    return scenario


@dataclass(frozen=True)
class ProblemSet:
    """A scenario file with many poses: the shared box, scene and flip, and the poses by id."""

    name: str
    base: Scenario
    poses: tuple[tuple[str, BoxPose], ...]

    def scenario(self, pose_id: str) -> Scenario:
        """The scenario of one pose."""
        for pid, pose in self.poses:
            if pid == pose_id:
                return Scenario(self.base.name, self.base.box, pose, self.base.turn, self.base.aim,
                                self.base.table_height)
        raise ScenarioFileError(f"problem set {self.name!r}: no pose {pose_id!r}")


def load_problem_set(path: str | Path) -> ProblemSet:
    """Read a scenario file with all its ``[[pose]]`` entries (ids must be unique)."""
    path = Path(path)
    base = load_scenario(path)
    data = tomllib.loads(path.read_text())
    field = _Fields(path, data)
    poses = []
    for i, _ in enumerate(field.get("pose", list)):
        pid = str(field.get(f"pose.{i}.id", str, str(i)))
        pose = field.build(f"pose[{i}]", BoxPose, x=field.get(f"pose.{i}.x", float),
                           y=field.get(f"pose.{i}.y", float), yaw=field.get(f"pose.{i}.yaw", float, 0.0))
        poses.append((pid, pose))
    ids = [p for p, _ in poses]
    duplicates = sorted({p for p in ids if ids.count(p) > 1})
    if duplicates:
        raise ScenarioFileError(f"{path}: pose ids must be unique; repeated: {', '.join(duplicates)}")
    return ProblemSet(base.name, base, tuple(poses))


class _Fields:
    """Typed access to nested TOML fields, with errors that name the file and the field."""

    def __init__(self, path: Path, data: dict):
        self.path, self.data = path, data

    def get(self, dotted: str, kind, default=...):
        node = self.data
        for part in dotted.split("."):
            if isinstance(node, list) and part.isdigit() and int(part) < len(node):
                node = node[int(part)]
            elif isinstance(node, dict) and part in node:
                node = node[part]
            elif default is not ...:
                return default
            else:
                raise ScenarioFileError(f"{self.path}: field {dotted!r} is missing")
        kinds = kind if isinstance(kind, tuple) else (kind,)
        if float in kinds and isinstance(node, int) and not isinstance(node, bool):
            node = float(node)
        if not isinstance(node, kinds):
            names = " or ".join(k.__name__ for k in kinds)
            raise ScenarioFileError(f"{self.path}: field {dotted!r} must be {names}, got {node!r}")
        return node

    def build(self, where: str, factory, **kwargs):
        try:
            return factory(**kwargs)
        except InvalidValueError as exc:
            raise ScenarioFileError(f"{self.path}: [{where}] {exc}") from exc
