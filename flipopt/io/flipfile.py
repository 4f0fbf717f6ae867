"""The exchange files of a planned flip: ``flip.csv`` (the trajectory) and ``flip.json`` (its metadata).

The format is specified in ``docs/exchange-format.md``; other tools read it, so it changes only with the
``schema`` version. Guarantees:

* lossless: floats are written as ``repr(float)`` (shortest round-trip text), so reading a written file
  gives back bit-identical numbers;
* atomic: each file is written to a temporary file in the same directory, fsynced and moved over the
  target with ``os.replace``; a failure before or during writing leaves the old files untouched and
  no temporary file behind, and Ctrl-C is held back until the pair is written;
* typed errors: NaN or inf is refused with a :class:`~flipopt.errors.TrajectoryFormatError` naming the
  column and row; a malformed file raises one naming the file and the CSV line (1 = header) or the
  json key.
"""

from __future__ import annotations

import contextlib
import json
import math
import os
from pathlib import Path
from collections.abc import Callable, Iterator
from typing import Any

import numpy as np

from flipopt.box import Box, BoxPose
from flipopt.errors import InvalidValueError, TrajectoryFormatError
from flipopt.runtime.files import write_atomically
from flipopt.records import FlipRecord, LandingTolerance, PredictedLanding, ReleaseState, homogeneous_transform
from flipopt.trajectory import JOINT_COLUMNS, NUMERIC_COLUMNS, InvalidSampleError, Trajectory, check_phase_label

SCHEMA = "flipopt.flip/6"
"""The ``schema`` value written to ``flip.json`` (version 2 added ``predicted_landing.tolerance``, version 3
``land_at`` and ``predicted_landing.rest_xy``, version 4 ``box.shape``, version 5 ``box.com_offset``,
version 6 renamed the keys to carry their unit (:data:`RENAMED_IN_6`) and added
``predicted_landing.tolerance.at_search_limit``)."""

READABLE_SCHEMAS = ("flipopt.flip/1", "flipopt.flip/2", "flipopt.flip/3", "flipopt.flip/4", "flipopt.flip/5",
                    SCHEMA)
"""The ``schema`` values this flipopt reads (version 1 files have no tolerance, versions 1-2 no target and
no point at rest, versions 1-3 no shape: their objects are boxes; versions 1-4 no centre-of-mass offset:
their objects are uniform; versions 1-5 have the key names before :data:`RENAMED_IN_6`)."""

RENAMED_IN_6: dict[str, str | tuple[str, str]] = {
    # a key of flip/1-5 (its dotted path) -> its name in flip/6 (the last part: the section stays);
    # a pair: the name of a string value (a name), then of a number
    "robot.base": "T_world_base",
    "table_height": "table_height_m",
    "box.size": "size_m",
    "box.mass": "mass_kg",
    "box.com_offset": "com_offset_m",
    "box_pose.x": "x_m",
    "box_pose.y": "y_m",
    "box_pose.yaw": "yaw_rad",
    "land_at": "land_at_m",
    "release_time": "release_time_s",
    "box_in_link7": "T_link7_box",
    "release.position": "position_m",
    "release.velocity": "velocity_m_s",
    "release.angular_velocity": "angular_velocity_rad_s",
    "predicted_landing.time": "time_s",
    "predicted_landing.xy": "xy_m",
    "predicted_landing.rest_xy": "rest_xy_m",
    "sim.landing_xy": "landing_xy_m",
    "sim.final_xy": "final_xy_m",
    "sim.land_at": "land_at_m",
    "sim.release_measured.position": "position_m",
    "sim.release_measured.velocity": "velocity_m_s",
    "sim.release_measured.angular_velocity": "angular_velocity_rad_s",
    "sim.spin_error": "spin_error_fraction",
    "sim.perception.x": "x_m",
    "sim.perception.y": "y_m",
    "sim.perception.yaw": "yaw_rad",
    "sim.perception.truth.x": "x_m",
    "sim.perception.truth.y": "y_m",
    "sim.perception.truth.yaw": "yaw_rad",
    "diagnostics.flip.turn": ("turn", "turn_rad"),
    "diagnostics.flip.aim": "aim_fraction",
}
"""flip.json's keys that schema 6 renamed so that each says its unit, by their dotted path in schema 1-5.
The one table both ways: :func:`record_to_json` builds the document with the old names and renames them
by it, :func:`record_from_json` renames a schema-6 document back and reads both the same way; the
records in memory (:class:`~flipopt.records.FlipRecord`, its ``sim``, ``timings`` and ``diagnostics``
dicts) keep the old names. Keys not in it are the same in both (``schema``, ``box.friction``, ``_deg``,
``_s`` ...)."""

CSV_NAME = "flip.csv"
JSON_NAME = "flip.json"
CSV_HEADER: tuple[str, ...] = (*NUMERIC_COLUMNS, "phase")
"""``t,q1..q7,qd1..qd7,qdd1..qdd7,gripper,phase``: s, rad, rad/s, rad/s^2, m, label."""


# ----- paths and atomic writing ---------------------------------------------------------------------


def flip_paths(path: str | os.PathLike) -> tuple[Path, Path]:
    """(csv path, json path) for a directory (``flip.csv``, ``flip.json`` in it), a ``.csv`` path
    (the ``.json`` of the same stem beside it) or a ``.json`` path (the ``.csv`` beside it)."""
    p = Path(path)
    if p.suffix.lower() == ".csv":
        return p, p.with_suffix(".json")
    if p.suffix.lower() == ".json":
        return p.with_suffix(".csv"), p
    return p / CSV_NAME, p / JSON_NAME


def _format_row(values: np.ndarray, label: str, row: int) -> str:
    """One CSV line; TrajectoryFormatError naming the column and row for NaN, inf or a bad label."""
    for column, value in zip(NUMERIC_COLUMNS, values, strict=True):
        if not math.isfinite(value):
            raise TrajectoryFormatError(
                f"cannot write {column} at row {row} = {float(value)!r}: every value must be finite"
            )
    check_phase_label(label, row)
    return ",".join(repr(float(v)) for v in values) + "," + label + "\n"


# ----- CSV ------------------------------------------------------------------------------------------


def _csv_lines(trajectory: Trajectory) -> Iterator[str]:
    table = trajectory.as_table()
    if table.shape[1] != len(NUMERIC_COLUMNS) or len(trajectory.phase) != len(table):
        raise TrajectoryFormatError(
            f"cannot write a trajectory with {table.shape[1]} numeric columns and {len(trajectory.phase)} "
            f"phase labels for {len(table)} samples; the format needs {len(NUMERIC_COLUMNS)} and one a sample"
        )
    yield ",".join(CSV_HEADER) + "\n"
    for row, (values, label) in enumerate(zip(table, trajectory.phase, strict=True)):
        yield _format_row(values, label, row)


def write_trajectory_csv(path: str | os.PathLike, trajectory: Trajectory) -> Path:
    """Write ``trajectory`` to the CSV file ``path`` atomically; returns the path."""
    target = Path(path)
    write_atomically([(target, _csv_lines(trajectory))])
    return target


def _parse_float(text: str, path: Path, line: int, column: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise TrajectoryFormatError(f"{path}: line {line}, column {column}: {text!r} is not a number") from None
    if not math.isfinite(value):
        raise TrajectoryFormatError(f"{path}: line {line}, column {column}: {text!r} is not finite")
    return value


def _parse_rows(path: Path, lines: list[str]) -> tuple[np.ndarray, tuple[str, ...]]:
    rows, phases = [], []
    for line_no, line in enumerate(lines, start=2):
        fields_ = line.split(",")
        if len(fields_) != len(CSV_HEADER):
            raise TrajectoryFormatError(
                f"{path}: line {line_no} has {len(fields_)} fields, the header has {len(CSV_HEADER)}"
            )
        rows.append([_parse_float(v, path, line_no, c) for c, v in zip(NUMERIC_COLUMNS, fields_[:-1], strict=True)])
        phases.append(fields_[-1])
    return np.array(rows, dtype=float).reshape(-1, len(NUMERIC_COLUMNS)), tuple(phases)


def _csv_lines_of(path: Path) -> list[str]:
    try:
        with open(path, encoding="utf-8", newline="") as f:
            text = f.read()
    except OSError as exc:
        raise TrajectoryFormatError(f"cannot read trajectory file {path}: {exc}") from exc
    except UnicodeDecodeError as exc:
        raise TrajectoryFormatError(f"{path}: not UTF-8 text: {exc}") from exc
    lines = text.split("\n")
    if lines and lines[-1] == "":
        lines.pop()  # the final newline
    return [line[:-1] if line.endswith("\r") else line for line in lines]


def _read_csv_table(path: Path) -> tuple[np.ndarray, tuple[str, ...]]:
    lines = _csv_lines_of(path)
    if not lines or lines[0] != ",".join(CSV_HEADER):
        found = lines[0] if lines else "(empty file)"
        raise TrajectoryFormatError(f"{path}: line 1 must be the header {','.join(CSV_HEADER)!r}, got {found!r:.200}")
    table, phases = _parse_rows(path, lines[1:])
    if len(table) < 2:
        raise TrajectoryFormatError(f"{path}: needs at least 2 samples after the header, got {len(table)}")
    return table, phases


def _trajectory_of(path: Path, table: np.ndarray, phases: tuple[str, ...], release_time: float | None) -> Trajectory:
    """The Trajectory of a parsed CSV; a sample's validation error names the file, line and column."""
    try:
        return Trajectory.from_table(table, phases, release_time)
    except InvalidSampleError as exc:
        raise TrajectoryFormatError(f"{path}: line {exc.row + 2}, column {exc.column}: {exc}") from exc
    except InvalidValueError as exc:
        raise TrajectoryFormatError(f"{path}: {exc}") from exc


def read_trajectory_csv(path: str | os.PathLike, release_time: float | None = None) -> Trajectory:
    """Read a trajectory CSV (see :data:`CSV_HEADER`). The CSV has no release time: pass it, or get
    None (``read_flip`` takes it from the json)."""
    path = Path(path)
    table, phases = _read_csv_table(path)
    return _trajectory_of(path, table, phases, release_time)


# ----- JSON: the names of schema 6 ------------------------------------------------------------------


def _join(prefix: str, key: str) -> str:
    return f"{prefix}.{key}" if prefix else key


def _name_in_6(old_path: str, value: Any) -> str:
    """The schema-6 name of the key at ``old_path`` (schema 1-5) that holds ``value``."""
    name = RENAMED_IN_6.get(old_path, old_path.rpartition(".")[2])
    if isinstance(name, tuple):
        return name[0] if isinstance(value, str) else name[1]
    return name


def path_in_6(old_path: str) -> str:
    """The dotted path in a schema-6 file of the key at ``old_path`` in schema 1-5 (``box.mass`` ->
    ``box.mass_kg``, ``box`` -> ``box``); a pair's name for a string."""
    parts = old_path.split(".")
    return ".".join(_name_in_6(".".join(parts[: i + 1]), "") for i in range(len(parts)))


def _old_names() -> dict[str, str]:
    """Schema 6's dotted path -> the key's name in schema 1-5, for each key :data:`RENAMED_IN_6` renames."""
    names: dict[str, str] = {}
    for old_path, new in RENAMED_IN_6.items():
        parent, _, old_name = old_path.rpartition(".")
        new_parent = path_in_6(parent) if parent else ""
        for name in (new,) if isinstance(new, str) else new:
            names[_join(new_parent, name)] = old_name
    return names


_OLD_NAME_OF = _old_names()


def _to_6(value: Any, old_path: str = "") -> Any:
    """``value`` (a document, or the part of one at ``old_path``, with the keys of schema 1-5) with the
    names of schema 6; keys :data:`RENAMED_IN_6` does not name are kept as they are."""
    if not isinstance(value, dict):
        return value
    return {_name_in_6(_join(old_path, k), v): _to_6(v, _join(old_path, k)) for k, v in value.items()}


def _from_6(value: Any, old_path: str = "", new_path: str = "") -> Any:
    """The inverse of :func:`_to_6`: a schema-6 document with the names of schema 1-5. A key of schema
    1-5 that schema 6 renamed is not a key of schema 6: left out (readers ignore keys they do not know),
    so that its absence under the new name is named."""
    if not isinstance(value, dict):
        return value
    renamed: dict[str, Any] = {}
    for key, item in value.items():
        new = _join(new_path, str(key))
        old_key: str = _OLD_NAME_OF.get(new, str(key))
        old = _join(old_path, old_key)
        if new not in _OLD_NAME_OF and old in RENAMED_IN_6:
            continue
        renamed[old_key] = _from_6(item, old, new)
    return renamed


# ----- JSON -----------------------------------------------------------------------------------------


def _matrix(T: np.ndarray) -> list[list[float]]:
    return [[float(v) for v in row] for row in T]


def record_to_json(record: FlipRecord, release_time: float) -> dict[str, Any]:
    """The ``flip.json`` document (schema 6) of ``record`` with the trajectory's ``release_time`` [s]."""
    tolerance = record.predicted_landing.tolerance
    doc: dict[str, Any] = {  # the names of schema 5, renamed below
        "schema": SCHEMA,
        "planner": record.planner,
        "robot": {"name": record.robot_name, "base": _matrix(record.T_world_base),
                  **({} if record.robot_description_sha256 is None
                     else {"description_sha256": record.robot_description_sha256}),
                  **({} if record.robot_joints is None else {"joints": list(record.robot_joints)})},
        "table_height": record.table_height,
        "box": {
            "shape": record.box.shape, "size": list(record.box.size), "mass": float(record.box.mass),
            "friction": float(record.box.friction), "restitution": float(record.box.restitution),
            "com_offset": [float(c) for c in record.box.com_offset],
        },
        "box_pose": {"x": record.box_pose.x, "y": record.box_pose.y, "yaw": record.box_pose.yaw},
        "land_at": None if record.land_at is None else list(record.land_at),
        "release_time": float(release_time),
        "box_in_link7": _matrix(record.T_link7_box),
        "release": {
            "position": record.release.position.tolist(),
            "velocity": record.release.velocity.tolist(),
            "angular_velocity": record.release.angular_velocity.tolist(),
        },
        "predicted_landing": {
            "time": record.predicted_landing.time,
            "tilt_deg": record.predicted_landing.tilt_deg,
            "window_deg": list(record.predicted_landing.window_deg),
            "xy": record.predicted_landing.xy.tolist(),
            "rest_xy": None if record.predicted_landing.rest_xy is None else record.predicted_landing.rest_xy.tolist(),
            "tolerance": (None if tolerance is None
                          else {**tolerance.to_dict(), "at_search_limit": list(tolerance.at_search_limit())}),
        },
        "sim": record.sim,
        "timings": record.timings,
    }
    if record.diagnostics is not None:
        doc["diagnostics"] = record.diagnostics
    return _to_6(doc)


class _JsonReader:
    """Typed access to a parsed ``flip.json``; every failure names the file and the dotted key."""

    def __init__(self, path: Path, name_in_file: Callable[[str], str] = str):
        self.path = path
        self.name_in_file = name_in_file  # a key's dotted path in schema 5 -> the file's

    def error(self, key: str, problem: str) -> TrajectoryFormatError:
        return TrajectoryFormatError(f"{self.path}: key '{self.name_in_file(key)}' {problem}")

    def get(self, obj: dict, key: str, prefix: str = "") -> Any:
        if key not in obj:
            raise self.error(prefix + key, "is missing")
        return obj[key]

    def mapping(self, obj: dict, key: str, prefix: str = "") -> dict:
        value = self.get(obj, key, prefix)
        if not isinstance(value, dict):
            raise self.error(prefix + key, f"must be an object, got {type(value).__name__}")
        return value

    def optional_mapping(self, obj: dict, key: str, prefix: str = "") -> dict | None:
        value = obj.get(key)
        if value is not None and not isinstance(value, dict):
            raise self.error(prefix + key, f"must be an object or null, got {type(value).__name__}")
        return value

    def string(self, obj: dict, key: str, prefix: str = "") -> str:
        value = self.get(obj, key, prefix)
        if not isinstance(value, str):
            raise self.error(prefix + key, f"must be a string, got {type(value).__name__}")
        return value

    def number(self, obj: dict, key: str, prefix: str = "", default: float | None = None) -> float:
        if default is not None and key not in obj:
            return default
        value = self.get(obj, key, prefix)
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise self.error(prefix + key, f"must be a number, got {type(value).__name__} {value!r}")
        return float(value)

    def numbers(self, obj: dict, key: str, n: int, prefix: str = "") -> list[float]:
        value = self.get(obj, key, prefix)
        if not isinstance(value, list) or len(value) != n or not all(_is_number(v) for v in value):
            raise self.error(prefix + key, f"must be a list of {n} numbers, got {value!r:.200}")
        return [float(v) for v in value]

    def matrix4(self, obj: dict, key: str, prefix: str = "") -> list[list[float]]:
        value = self.get(obj, key, prefix)
        if not (isinstance(value, list) and len(value) == 4
                and all(isinstance(r, list) and len(r) == 4 and all(_is_number(v) for v in r) for r in value)):
            raise self.error(prefix + key, f"must be a 4x4 list of lists of numbers, got {value!r:.200}")
        return [[float(v) for v in r] for r in value]

    @contextlib.contextmanager
    def building(self, key: str) -> Iterator[None]:
        """Turn a value's validation error into a TrajectoryFormatError naming ``key``."""
        try:
            yield
        except InvalidValueError as exc:
            raise self.error(key, f"is invalid: {exc}") from exc


def _is_number(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def _load_json(path: Path) -> dict:
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise TrajectoryFormatError(f"cannot read metadata file {path}: {exc}") from exc
    except UnicodeDecodeError as exc:
        raise TrajectoryFormatError(f"{path}: not UTF-8 text: {exc}") from exc
    try:
        doc = json.loads(text, parse_constant=_refuse_constant)
    except json.JSONDecodeError as exc:
        raise TrajectoryFormatError(f"{path}: line {exc.lineno}: invalid JSON: {exc.msg}") from exc
    except ValueError as exc:
        raise TrajectoryFormatError(f"{path}: {exc}") from exc
    if not isinstance(doc, dict):
        raise TrajectoryFormatError(f"{path}: the document must be a JSON object, got {type(doc).__name__}")
    return doc


def _refuse_constant(name: str) -> float:
    raise ValueError(f"{name} is not a finite number; flip.json holds finite numbers only")


def _check_schema(reader: _JsonReader, doc: dict) -> str:
    schema = reader.string(doc, "schema")
    if schema not in READABLE_SCHEMAS:
        raise reader.error("schema", f"is {schema!r}; this flipopt reads {' or '.join(map(repr, READABLE_SCHEMAS))}")
    return schema


def _box_of(reader: _JsonReader, doc: dict) -> Box:
    box = reader.mapping(doc, "box")
    size = reader.numbers(box, "size", 3, "box.")
    mass = reader.number(box, "mass", "box.")
    friction = reader.number(box, "friction", "box.")
    restitution = reader.number(box, "restitution", "box.", default=0.0)
    shape = reader.string(box, "shape", "box.") if "shape" in box else "box"  # schema 4 on
    offset = reader.numbers(box, "com_offset", 3, "box.") if "com_offset" in box else (0.0, 0.0, 0.0)
    with reader.building("box"):
        return Box(size=(size[0], size[1], size[2]), mass=mass, friction=friction, restitution=restitution,
                   shape=shape, com_offset=(offset[0], offset[1], offset[2]))


def _box_pose_of(reader: _JsonReader, doc: dict) -> BoxPose:
    pose = reader.mapping(doc, "box_pose")
    values = {k: reader.number(pose, k, "box_pose.") for k in ("x", "y", "yaw")}
    with reader.building("box_pose"):
        return BoxPose(**values)


def _release_of(reader: _JsonReader, doc: dict) -> ReleaseState:
    release = reader.mapping(doc, "release")
    values: dict[str, Any] = {k: reader.numbers(release, k, 3, "release.")
                              for k in ("position", "velocity", "angular_velocity")}
    with reader.building("release"):
        return ReleaseState(**values)


def _landing_of(reader: _JsonReader, doc: dict) -> PredictedLanding:
    landing = reader.mapping(doc, "predicted_landing")
    p = "predicted_landing."
    values: dict[str, Any] = dict(  # __post_init__ checks and converts each
        time=reader.number(landing, "time", p), tilt_deg=reader.number(landing, "tilt_deg", p),
        window_deg=tuple(reader.numbers(landing, "window_deg", 2, p)), xy=reader.numbers(landing, "xy", 2, p),
        tolerance=_tolerance_of(reader, landing),
        rest_xy=None if landing.get("rest_xy") is None else reader.numbers(landing, "rest_xy", 2, p),
    )
    with reader.building("predicted_landing"):
        return PredictedLanding(**values)


def _tolerance_of(reader: _JsonReader, landing: dict) -> LandingTolerance | None:
    tolerance = reader.optional_mapping(landing, "tolerance", "predicted_landing.")
    if tolerance is None:
        return None
    p = "predicted_landing.tolerance."
    names = ("spin_low_pct", "spin_high_pct", "early_ms", "late_ms", "offset_mm", "velocity_m_s")
    values: dict[str, Any] = {k: reader.number(tolerance, k, p) for k in names}
    values["band_deg"] = tuple(reader.numbers(tolerance, "band_deg", 2, p))
    capped = tolerance.get("at_search_limit", [])  # schema 6 on; derived from the figures, so only checked
    if not (isinstance(capped, list) and all(isinstance(n, str) and n in names for n in capped)):
        raise reader.error(p + "at_search_limit", f"must be a list of names out of {', '.join(names)}, "
                           f"got {capped!r:.200}")
    with reader.building("predicted_landing.tolerance"):
        return LandingTolerance(**values)


def _land_at_of(reader: _JsonReader, doc: dict) -> tuple[float, float] | None:
    if doc.get("land_at") is None:
        return None
    x, y = reader.numbers(doc, "land_at", 2)
    return x, y


def record_from_json(doc: dict, path: str | os.PathLike = "flip.json") -> tuple[FlipRecord, float]:
    """(FlipRecord, release_time [s]) from a parsed ``flip.json`` of any schema in :data:`READABLE_SCHEMAS`;
    errors name ``path`` and the key as the file names it."""
    reader = _JsonReader(Path(path))
    if _check_schema(reader, doc) == SCHEMA:
        doc, reader = _from_6(doc), _JsonReader(Path(path), path_in_6)
    robot = reader.mapping(doc, "robot")
    base = reader.matrix4(robot, "base", "robot.")
    box_in_link7 = reader.matrix4(doc, "box_in_link7")
    with reader.building("robot.base"):
        T_world_base = homogeneous_transform(base, "robot.base")
    with reader.building("box_in_link7"):
        T_link7_box = homogeneous_transform(box_in_link7, "box_in_link7")
    record = FlipRecord(
        planner=reader.string(doc, "planner"),
        robot_name=reader.string(robot, "name", "robot."),
        T_world_base=T_world_base,
        table_height=reader.number(doc, "table_height"),
        box=_box_of(reader, doc),
        box_pose=_box_pose_of(reader, doc),
        T_link7_box=T_link7_box,
        release=_release_of(reader, doc),
        predicted_landing=_landing_of(reader, doc),
        sim=reader.optional_mapping(doc, "sim"),
        timings=reader.optional_mapping(doc, "timings"),
        diagnostics=reader.optional_mapping(doc, "diagnostics"),
        land_at=_land_at_of(reader, doc),
        robot_description_sha256=(reader.string(robot, "description_sha256", "robot.")
                                  if "description_sha256" in robot else None),
        robot_joints=_joints_of(reader, robot),
    )
    return record, reader.number(doc, "release_time")


def _joints_of(reader: _JsonReader, robot: dict) -> tuple[str, ...] | None:
    """``robot.joints``: the arm's joint names, the CSV's joint columns in order (None: not recorded)."""
    if "joints" not in robot:
        return None
    joints = robot["joints"]
    if not (isinstance(joints, list) and len(joints) == len(JOINT_COLUMNS["q"])
            and all(isinstance(j, str) and j for j in joints)):
        raise reader.error("robot.joints", f"must be a list of {len(JOINT_COLUMNS['q'])} joint names (the CSV's "
                           f"q1..q{len(JOINT_COLUMNS['q'])} in order), got {joints!r:.200}")
    return tuple(joints)


# ----- the pair -------------------------------------------------------------------------------------


def _pretty_json(value: Any, level: int = 0) -> str:
    """JSON indented by two spaces, with lists of scalars (vectors, matrix rows) on one line."""
    pad, inner = "  " * level, "  " * (level + 1)
    if isinstance(value, dict) and value:
        items = [f"{inner}{json.dumps(str(k))}: {_pretty_json(v, level + 1)}" for k, v in value.items()]
        return "{\n" + ",\n".join(items) + "\n" + pad + "}"
    if isinstance(value, list) and any(isinstance(v, (dict, list)) for v in value):
        return "[\n" + ",\n".join(inner + _pretty_json(v, level + 1) for v in value) + "\n" + pad + "]"
    return json.dumps(value, allow_nan=False, separators=(", ", ": "))


def _json_chunks(doc: dict) -> Iterator[str]:
    yield _pretty_json(doc) + "\n"


def write_flip(
    path: str | os.PathLike, trajectory: Trajectory, record: FlipRecord
) -> tuple[Path, Path]:
    """Write ``flip.csv`` and ``flip.json`` (see :func:`flip_paths` for ``path``); returns their paths.

    The trajectory must have a release time; it is written as the json's ``release_time``. Both files
    are written to temporary files first and only then moved over the targets.
    """
    if trajectory.release_time is None:
        raise InvalidValueError("write_flip needs a trajectory with a release_time [s], got None")
    csv_path, json_path = flip_paths(path)
    csv_path.parent.mkdir(parents=True, exist_ok=True)
    doc = record_to_json(record, trajectory.release_time)
    write_atomically([(csv_path, _csv_lines(trajectory)), (json_path, _json_chunks(doc))])
    return csv_path, json_path


def read_flip(path: str | os.PathLike) -> tuple[Trajectory, FlipRecord]:
    """Read the pair written by :func:`write_flip` (``path``: directory, ``.csv`` or ``.json``).

    Raises:
        TrajectoryFormatError: ``path`` or the file beside it missing (the message names the one the
            caller gave first), unreadable or malformed (naming file, line and key or column).
    """
    csv_path, json_path = flip_paths(path)
    given = Path(path)
    if not given.exists():
        raise TrajectoryFormatError(f"{given}: no such file or directory; give flip.csv, flip.json or the "
                                    "directory holding both")
    for partner in (csv_path, json_path):
        if not partner.is_file():
            raise TrajectoryFormatError(f"{partner}: no such file; flipopt writes flip.csv and flip.json together "
                                        "(flipopt flip --out DIR): keep both in one directory")
    doc = _load_json(json_path)
    record, release_time = record_from_json(doc, json_path)
    table, phases = _read_csv_table(csv_path)
    t_first, t_last = float(table[0, 0]), float(table[-1, 0])
    if not (t_first <= release_time <= t_last):
        raise TrajectoryFormatError(
            f"{json_path}: key '{path_in_6('release_time') if doc.get('schema') == SCHEMA else 'release_time'}' = "
            f"{release_time!r} s lies outside the trajectory's "
            f"[{t_first!r}, {t_last!r}] s in {csv_path}"
        )
    return _trajectory_of(csv_path, table, phases, release_time), record
