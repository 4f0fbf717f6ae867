"""Scenarios and problem sets: the box, where it lies, the scene and the flip asked for, read from TOML.

A file holds one ``[box]`` (or ``[object]``: a catalogue name, a box or a cylinder), ``[scene]`` and
``[flip]`` and one or more ``[[pose]]`` tables (the format: ``docs/problem-sets.md``).
``problems/default.toml`` is the built-in default scenario (``load_scenario()`` with no argument);
every file in the data dir's ``problems/`` is a built-in set named by its stem
(``load_problem_set("random200")``). A malformed file raises
:class:`~flipopt.errors.ScenarioFileError` naming the file, the line and the field, e.g.
``problems/x.toml:57: field 'pose[3].x' (id 'r003') must be a float, got 'abc'; ...``.
"""

from __future__ import annotations

import difflib
import re
import tomllib
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, TypeVar

from flipopt.box import Box, BoxPose
from flipopt.errors import InvalidValueError, RobotDescriptionError, ScenarioFileError, UnknownNameError
from flipopt.objects import catalogue_box
from flipopt.physics import FlipSpec
from flipopt.placement import as_target
from flipopt.resources import data_dir
from flipopt.robot.model import DEFAULT_ROBOT, RobotDescription


_Built = TypeVar("_Built")
"""What :meth:`_Reader._build` builds."""


@dataclass(frozen=True)
class Scenario:
    """One flip to do.

    Attributes:
        name: the scenario's name.
        box: the box.
        box_pose: where it rests on the table (world x, y [m], yaw [rad]).
        turn, aim: the flip asked for (see :class:`flipopt.physics.FlipSpec`; aim None: the flip's default).
        table_height: the table plane's height [m], world frame.
        robot: the robot that flips it: a description's name in ``robots/`` or the path of its
            ``robot.toml`` (docs/robots.md).
    """

    name: str
    box: Box
    box_pose: BoxPose
    turn: str | float = "quarter"
    aim: float | None = None
    table_height: float = 0.0
    robot: str = DEFAULT_ROBOT

    def flip_spec(self) -> FlipSpec:
        """The flip asked for, as a :class:`flipopt.physics.FlipSpec`."""
        return FlipSpec(turn=self.turn, aim=self.aim)


@dataclass(frozen=True)
class ProblemSet:
    """A scenario file with many poses: the shared box, scene and flip, and the poses by id.

    Attributes:
        name: the set's name (the file's ``name``, else its stem).
        base: the shared scenario, at the first pose.
        poses: (id, pose) in file order; ids are unique.
        paper_success: the paper's outcome by pose id, for the poses that give ``paper_success``.
        land_at: a flip to a place: the target (world x, y [m]) by pose id, for the poses that give
            ``land_at``.
    """

    name: str
    base: Scenario
    poses: tuple[tuple[str, BoxPose], ...]
    paper_success: dict[str, bool] = field(default_factory=dict)
    land_at: dict[str, tuple[float, float]] = field(default_factory=dict)

    def with_turn(self, turn: str | float) -> ProblemSet:
        """The same poses with another flip (a name or a turn to upright [rad], checked by FlipSpec) at
        that flip's default aim (the set's aim was chosen for its own flip)."""
        from dataclasses import replace

        spec = _flip_spec(turn, None)
        return replace(self, base=replace(self.base, turn=spec.turn, aim=None))

    def with_box(self, box: Box) -> ProblemSet:
        """The same poses with another box (e.g. a catalogue object, :mod:`flipopt.objects`)."""
        from dataclasses import replace

        return replace(self, base=replace(self.base, box=box))

    def scenario(self, pose_id: str) -> Scenario:
        """The scenario of one pose."""
        for pid, pose in self.poses:
            if pid == pose_id:
                return Scenario(self.base.name, self.base.box, pose, self.base.turn, self.base.aim,
                                self.base.table_height, self.base.robot)
        ids = ", ".join(pid for pid, _ in self.poses)
        raise ScenarioFileError(f"problem set {self.name!r}: pose id {pose_id!r} not found; available: {ids}")


def default_scenario_path() -> Path:
    """``problems/default.toml``."""
    return data_dir("problems") / "default.toml"


def problem_set_names() -> list[str]:
    """The built-in problem sets: the stems of the ``.toml`` files in the data dir's ``problems/``."""
    return sorted(p.stem for p in data_dir("problems").glob("*.toml"))


def load_scenario(name_or_path: str | Path | None = None, pose_id: str | None = None) -> Scenario:
    """Read a scenario file or built-in set (default: ``problems/default.toml``); ``pose_id`` picks one
    of its ``[[pose]]`` entries (default: the first). The whole file is checked."""
    problems = load_problem_set(default_scenario_path() if name_or_path is None else name_or_path)
    return problems.scenario(problems.poses[0][0] if pose_id is None else pose_id)


def load_problem_set(name_or_path: str | Path) -> ProblemSet:
    """Read a scenario file with all its ``[[pose]]`` entries (ids must be unique).

    ``name_or_path`` is a file, or, when no such file exists, the name of a built-in set
    (:func:`problem_set_names`).

    Raises:
        ScenarioFileError: no such file or set, invalid TOML, or a missing, unknown or bad field; the
            message names the file, the line and the field, and says what to change.
    """
    path = Path(name_or_path)
    if not path.is_file() and str(name_or_path) in problem_set_names():
        path = data_dir("problems") / f"{name_or_path}.toml"
    elif not path.exists():
        raise ScenarioFileError(f"cannot read scenario {str(name_or_path)!r}: no such file, nor a built-in set of that "
                                f"name; built-in sets: {', '.join(problem_set_names())}")
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise ScenarioFileError(f"cannot read scenario {path}: {exc}") from exc
    except UnicodeDecodeError as exc:
        byte_line = path.read_bytes()[:exc.start].count(b"\n") + 1
        raise ScenarioFileError(f"{path}:{byte_line}: not UTF-8 text ({exc.reason} at byte {exc.start}); save the file "
                                "as UTF-8") from exc
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        found = re.search(r"at line (\d+)", str(exc))
        raise ScenarioFileError(f"{path}{':' + found.group(1) if found else ''}: not valid TOML: {exc}") from exc
    return _Reader(path, data, _Lines(text)).problem_set()


_REQUIRED = object()
"""Default of a key that must be given."""


@dataclass(frozen=True)
class _Key:
    """One key of a table: the TOML types it may have, its default, and an example line to write."""

    kinds: tuple[type, ...]
    default: object
    example: str


_KEYS: dict[str, dict[str, _Key]] = {
    "box": {
        "size": _Key((list,), _REQUIRED, "size = [0.20, 0.05, 0.08]  # m, edges along box x, y, z"),
        "mass": _Key((float,), _REQUIRED, "mass = 0.2  # kg"),
        "friction": _Key((float,), _REQUIRED, "friction = 0.8  # Coulomb coefficient, in (0, 2]"),
        "restitution": _Key((float,), 0.0, "restitution = 0.0  # in [0, 1]"),
        "com_offset": _Key((list,), (0.0, 0.0, 0.0), "com_offset = [0.02, 0.0, 0.0]  # m, box frame"),
    },
    "object": {
        "name": _Key((str,), None, 'name = "ycb-sugar-box"  # a catalogue object (docs/objects.md), alone'),
        "shape": _Key((str,), None, 'shape = "cylinder"  # or "box"'),
        "size": _Key((list,), None, "size = [0.20, 0.05, 0.08]  # m, a box's edges along box x, y, z"),
        "diameter": _Key((float,), None, "diameter = 0.066  # m, a cylinder's"),
        "length": _Key((float,), None, "length = 0.101  # m, a cylinder's"),
        "mass": _Key((float,), None, "mass = 0.349  # kg"),
        "friction": _Key((float,), 0.8, "friction = 0.8  # Coulomb coefficient, in (0, 2]"),
        "restitution": _Key((float,), 0.0, "restitution = 0.0  # in [0, 1]"),
        "com_offset": _Key((list,), (0.0, 0.0, 0.0), "com_offset = [0.02, 0.0, 0.0]  # m, box frame"),
    },
    "scene": {
        "table_height": _Key((float,), 0.0, "table_height = 0.0  # m, world z of the table plane"),
        "robot": _Key((str,), DEFAULT_ROBOT,
                      'robot = "panda"  # a description in robots/, or a robot.toml path (docs/robots.md)'),
    },
    "flip": {
        "turn": _Key((str, float), "quarter", 'turn = "quarter"  # or "half", "three-quarter", a rotation [rad]'),
        "aim": _Key((float,), None,
                    "aim = 0.9  # fraction of the landing window's top, in (0, 1]; default: the flip's"),
    },
    "pose": {
        "id": _Key((str,), None, 'id = "p000"'),
        "x": _Key((float,), _REQUIRED, "x = 0.55  # m, world frame"),
        "y": _Key((float,), _REQUIRED, "y = 0.0  # m, world frame"),
        "yaw": _Key((float,), 0.0, "yaw = 0.0  # rad, about world z"),
        "paper_success": _Key((bool,), None, "paper_success = true"),
        "land_at": _Key((list,), None, "land_at = [0.5, 0.2]  # m, world x, y where the box must come to rest"),
    },
}
"""Every key each table may hold."""

_TOP_LEVEL = ("name", "box", "object", "scene", "flip", "pose")
_KIND_NAMES = {float: "a float", str: "a string", list: "an array of numbers", bool: "a boolean (true or false)"}


class _Lines:
    """Where tables and keys sit in the TOML text (tomllib gives no positions), as 1-based line numbers.

    A line-based scan: headers are lines ``[name]`` or ``[[name]]``, a key is a line ``key = ...`` between
    its table's header and the next header. Returns None for what it cannot find (e.g. inline tables).
    """

    _HEADER = re.compile(r"\s*(\[\[?)\s*([A-Za-z0-9_\-.\"' ]+?)\s*\]\]?\s*(#.*)?")

    def __init__(self, text: str) -> None:
        self.lines = text.split("\n")
        self.headers: list[tuple[int, str, bool]] = []  # (line, dotted name, is an array-of-tables header)
        for number, line in enumerate(self.lines, 1):
            match = self._HEADER.fullmatch(line)
            if match:
                name = re.sub(r"\s*\.\s*", ".", match.group(2)).replace('"', "").replace("'", "")
                self.headers.append((number, name, match.group(1) == "[["))

    def table(self, name: str, index: int | None = None) -> int | None:
        """The header line of ``[name]``, or of the ``index``-th ``[[name]]`` (0-based)."""
        found = [n for n, h, array in self.headers if h == name and (index is None or array)]
        if index is None:
            return found[0] if found else None
        return found[index] if index < len(found) else None

    def key(self, table: str | None, index: int | None, key: str) -> int | None:
        """The line of ``key = ...`` in a table (``None``: the top level, before the first header)."""
        start = 0 if table is None else self.table(table, index)
        if start is None:
            return None
        ends = [n for n, _, _ in self.headers if n > start]
        end = ends[0] if ends else len(self.lines) + 1
        pattern = re.compile(rf"\s*(?:{re.escape(key)}|\"{re.escape(key)}\"|'{re.escape(key)}')\s*=")
        for number in range(start + 1, end):
            if pattern.match(self.lines[number - 1]):
                return number
        return None


class _Reader:
    """Typed, checked access to a parsed scenario file; every error names the file, the line and the field."""

    def __init__(self, path: Path, data: dict[str, Any], lines: _Lines) -> None:
        self.path, self.data, self.lines = path, data, lines

    def problem_set(self) -> ProblemSet:
        """The whole file, checked in file order: top level, [box], [scene], [flip], each [[pose]]."""
        self._check_top_level()
        box = self._object()
        scene = self._table("scene", required=False)
        table_height = self._value("scene", None, scene, "table_height")
        robot = self._robot(self._value("scene", None, scene, "robot"))
        flip = self._table("flip", required=False)
        turn, aim = (self._value("flip", None, flip, k) for k in ("turn", "aim"))
        self._build("flip", None, _flip_spec, turn=turn, aim=aim)
        poses, paper_success, targets = self._poses()
        name = self.data.get("name", self.path.stem)
        base = Scenario(name, box, poses[0][1], turn, aim, table_height, robot)
        return ProblemSet(name, base, tuple(poses), paper_success, targets)

    def _robot(self, robot: str) -> str:
        """The ``[scene] robot``, checked: a description's name, or a path (relative to this file) to one."""
        path = self.path.parent / robot
        if robot != DEFAULT_ROBOT and (path.is_file() or path.is_dir()):
            robot = str(path)
        try:
            RobotDescription.load(robot)
        except RobotDescriptionError as exc:
            raise self._error(self._line("scene", None, "robot"), f"[scene] robot: {exc}") from exc
        return robot

    def _object(self) -> Box:
        """The object: a ``[box]`` (size, mass, friction), or an ``[object]``: a catalogue ``name`` alone, a
        ``shape = "box"`` with ``size``, or a ``shape = "cylinder"`` with ``diameter`` and ``length``."""
        if "box" in self.data and "object" in self.data:
            raise self._error(self.lines.table("object"), "give the object once: [box] or [object], not both")
        if "object" not in self.data:
            table = self._table("box", required=True)
            return self._build("box", None, Box, **{k: self._value("box", None, table, k) for k in _KEYS["box"]})
        table = self._table("object", required=False)
        values = {k: self._value("object", None, table, k) for k in _KEYS["object"]}
        if values["name"] is not None:
            extra = [k for k in table if k not in ("name", "com_offset")]
            if extra:
                raise self._error(self._line("object", None, extra[0]),
                                  f"[object]: a catalogue object (name = {values['name']!r}) has its own figures; drop "
                                  f"{', '.join(extra)}, or drop name and give shape, its size and mass")

            try:
                named = catalogue_box(values["name"])
            except UnknownNameError as exc:
                raise self._error(self._line("object", None, "name"), f"[object]: {exc}") from exc
            if "com_offset" not in table:
                return named
            import dataclasses

            return self._build("object", None, lambda **changes: dataclasses.replace(named, **changes),
                               com_offset=values["com_offset"])
        shape = values["shape"]
        wanted = {"box": ("size", "mass"), "cylinder": ("diameter", "length", "mass")}
        if shape not in wanted:
            raise self._error(self._line("object", None, "shape" if shape is not None else None),
                              f"[object]: shape must be \"box\" or \"cylinder\" (or give a catalogue name), got "
                              f"{shape!r}")
        for key in wanted[shape]:
            if values[key] is None:
                raise self._error(self._line("object", None), f"[object]: a {shape} needs {key}; add a line like: "
                                                              f"{_KEYS['object'][key].example}")
        unused = [k for k in ("size", "diameter", "length") if k in table and k not in wanted[shape]]
        if unused:
            raise self._error(self._line("object", None, unused[0]),
                              f"[object]: a {shape} has no {unused[0]}; give {', '.join(wanted[shape])}")
        common = {k: values[k] for k in ("mass", "friction", "restitution", "com_offset")}
        if shape == "cylinder":
            return self._build("object", None, Box.cylinder, diameter=values["diameter"], length=values["length"],
                               **common)
        return self._build("object", None, Box, size=values["size"], **common)

    def _error(self, line: int | None, message: str) -> ScenarioFileError:
        return ScenarioFileError(f"{self.path}{'' if line is None else f':{line}'}: {message}")

    def _line(self, table: str | None, index: int | None, key: str | None = None) -> int | None:
        """The key's line, else its table's header line."""
        line = self.lines.key(table, index, key) if key is not None else None
        if line is None and table is not None:
            line = self.lines.table(table, index)
        return line

    def _label(self, table: str, index: int | None, key: str) -> str:
        """``field 'box.mass'``, or ``field 'pose[3].x' (id 'r003')``."""
        if index is None:
            return f"field '{table}.{key}'"
        return f"field '{table}[{index}].{key}'{self._pose_id(index)}"

    def _header(self, table: str, index: int | None) -> str:
        """``[box]``, or ``[[pose]] 3 (id 'r003')``."""
        return f"[{table}]" if index is None else f"[[{table}]] {index}{self._pose_id(index)}"

    def _pose_id(self, index: int) -> str:
        pid = self.data["pose"][index].get("id")
        return f" (id {pid!r})" if isinstance(pid, str) else ""

    def _check_top_level(self) -> None:
        for key in self.data:
            if key not in _TOP_LEVEL:
                line = self.lines.key(None, None, key) or self.lines.table(key)
                raise self._error(line, f"unknown top-level key {key!r}; allowed: name, [box] or [object], [scene], "
                                        "[flip], [[pose]] (see docs/problem-sets.md)")
        name = self.data.get("name", "")
        if not isinstance(name, str):
            raise self._error(self.lines.key(None, None, "name"),
                              f"field 'name' must be a string, got {name!r}; write it like: name = \"my-set\"")

    def _table(self, name: str, required: bool) -> dict[str, Any]:
        """The top-level table ``[name]`` (``{}`` if absent and optional), its keys checked."""
        if name not in self.data:
            if required:
                raise self._error(None, f"table [{name}] is missing; add it with "
                                        + ", ".join(k for k, v in _KEYS[name].items() if v.default is _REQUIRED)
                                        + (" (or an [object]: a catalogue name, a box or a cylinder)"
                                           if name == "box" else ""))
            return {}
        table = self.data[name]
        if not isinstance(table, dict):
            raise self._error(self.lines.key(None, None, name) or self.lines.table(name),
                              f"field '{name}' must be a table: write [{name}] followed by its keys")
        self._check_keys(name, None, table)
        return table

    def _check_keys(self, table: str, index: int | None, values: dict[str, Any]) -> None:
        for key in values:
            if key not in _KEYS[table]:
                close = difflib.get_close_matches(key, _KEYS[table], n=1)
                header = f"[[{table}]]" if index is not None else f"[{table}]"
                raise self._error(self._line(table, index, key),
                                  f"{self._label(table, index, key)} is not a key of {header}; "
                                  + (f"did you mean {close[0]!r}? " if close else "")
                                  + f"allowed: {', '.join(_KEYS[table])}")

    def _value(self, table: str, index: int | None, values: dict[str, Any], key: str) -> Any:
        """One value, type-checked (an integer is taken as a float), or its default: of one of the key's
        ``kinds``, which differ by key (so typed ``Any``)."""
        spec = _KEYS[table][key]
        if key not in values:
            if spec.default is _REQUIRED:
                raise self._error(self._line(table, index), f"{self._label(table, index, key)} is missing; add to "
                                                            f"{self._header(table, index)} a line like: {spec.example}")
            return spec.default
        value = values[key]
        if float in spec.kinds and isinstance(value, int) and not isinstance(value, bool):
            value = float(value)
        ok = isinstance(value, spec.kinds)
        if ok and isinstance(value, list):
            ok = all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in value)
        if not ok:
            kinds = " or ".join(_KIND_NAMES[k] for k in spec.kinds)
            raise self._error(self._line(table, index, key), f"{self._label(table, index, key)} must be {kinds}, "
                                                             f"got {value!r}; write it like: {spec.example}")
        return value

    def _build(self, table: str, index: int | None, factory: Callable[..., _Built], **kwargs: Any) -> _Built:
        """``factory(**kwargs)``; its InvalidValueError is reported at the table's header line."""
        try:
            return factory(**kwargs)
        except InvalidValueError as exc:
            raise self._error(self._line(table, index), f"{self._header(table, index)}: {exc}") from exc

    def _poses(self) -> tuple[list[tuple[str, BoxPose]], dict[str, bool], dict[str, tuple[float, float]]]:
        tables = self.data.get("pose", [])
        if not isinstance(tables, list) or not all(isinstance(t, dict) for t in tables):
            raise self._error(self.lines.key(None, None, "pose") or self.lines.table("pose"),
                              "field 'pose' must be an array of tables: write each pose as [[pose]], not [pose]")
        if not tables:
            raise self._error(None, "no poses; add at least one [[pose]] table with id, x, y (and yaw)")
        first: dict[str, int] = {}  # pose id -> index of the pose that used it first
        poses, paper_success, targets = [], {}, {}
        for i, values in enumerate(tables):
            self._check_keys("pose", i, values)
            pid = self._value("pose", i, values, "id")
            pid = str(i) if pid is None else pid
            if pid in first:
                raise self._error(self._line("pose", i, "id"),
                                  f"pose ids must be unique; repeated: {pid} (field 'pose[{i}].id', first used by "
                                  f"pose[{first[pid]}] at line {self._line('pose', first[pid], 'id')}); rename one")
            first[pid] = i
            x, y, yaw = (self._value("pose", i, values, k) for k in ("x", "y", "yaw"))
            poses.append((pid, self._build("pose", i, BoxPose, x=x, y=y, yaw=yaw)))
            success = self._value("pose", i, values, "paper_success")
            if success is not None:
                paper_success[pid] = success
            target = self._value("pose", i, values, "land_at")
            if target is not None:
                targets[pid] = self._build("pose", i, _target, land_at=target)
        return poses, paper_success, targets


def _target(land_at: list[float]) -> tuple[float, float]:
    target = as_target(land_at)
    assert target is not None  # a list was given
    return target


def _flip_spec(turn: str | float, aim: float | None) -> FlipSpec:
    return FlipSpec(turn=turn, aim=aim)
