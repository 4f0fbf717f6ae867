"""Release targets kept on disk between processes, so that only the first plan of a box, flip and grasp
frame on a machine pays the release programme's solve (seconds: two landing ends, seeded starts, two
stages), and later processes read it back in milliseconds.

An entry's key is a hash of everything the solve depends on: the robot description's files (URDF and
limits), the box, the flip, the grasp frame, the spin axis, the table height, the margins, the source
of the modules that build and solve the programme, and the CasADi and NumPy versions. Anything else
changed is a different key, so an entry is never stale; an unreadable entry is solved again and
rewritten. Entries are JSON (floats written with full precision, so they read back bit for bit),
written atomically.

Where: ``$FLIPOPT_CACHE_DIR`` if set (``off`` or empty: no store), else ``$XDG_CACHE_HOME/flipopt``,
else ``~/.cache/flipopt``; entries go under ``release-targets/``.
"""

from __future__ import annotations

import functools
import hashlib
import json
import os
import tempfile
from dataclasses import fields
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from flipopt.release.brake import Brake
from flipopt.release.programme import ReleaseTarget
from flipopt.release.window import ReleaseWindow

if TYPE_CHECKING:
    from flipopt.box import Box
    from flipopt.robot.model import RobotModel

CACHE_ENV = "FLIPOPT_CACHE_DIR"
"""Environment variable naming the cache directory (``off`` or empty turns the store off)."""

FORMAT_VERSION = 3
"""Version of an entry's layout; part of the key (2: the release window; 3: the rest offset)."""

_SOURCE_PACKAGES = ("release", "physics", "robot")
"""Packages of flipopt whose source decides a target (their files' contents enter the key)."""


def cache_dir() -> Path | None:
    """The directory release targets are stored in, or None when the store is off."""
    value = os.environ.get(CACHE_ENV)
    if value is not None:
        return None if value.strip().lower() in ("", "off") else Path(value).expanduser() / "release-targets"
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "flipopt" / "release-targets"


@functools.lru_cache(maxsize=1)
def _code_fingerprint() -> str:
    """Hash of the source that builds and solves the programme, and of the solver's and NumPy's versions."""
    from importlib.metadata import version

    root = Path(__file__).resolve().parents[1]
    digest = hashlib.sha256(f"{FORMAT_VERSION} casadi {version('casadi')} numpy {np.__version__}".encode())
    for package in _SOURCE_PACKAGES:
        for path in sorted((root / package).glob("*.py")):
            digest.update(path.name.encode())
            digest.update(path.read_bytes())
    return digest.hexdigest()


@functools.lru_cache(maxsize=8)
def _description_fingerprint(urdf_path: str, limits_path: str) -> str:
    digest = hashlib.sha256()
    for path in (urdf_path, limits_path):
        digest.update(Path(path).read_bytes())
    return digest.hexdigest()


def entry_key(robot: RobotModel, box: Box, turn: str | float, aim: float | None, T_key: tuple[float, ...],
              spin_axis: int, table_height: float, velocity_margin: float, acceleration_margin: float,
              rest: str = "") -> str:
    """The hash naming a target's entry (hex); ``rest`` names a release of a flip to a place (its rest
    radius, or an end of the reachable band), "" the flip's best release."""
    description = robot.description
    inputs = {
        "code": _code_fingerprint(),
        "robot": _description_fingerprint(str(description.urdf_path), str(description.limits_path)),
        "box": [list(map(float, box.size)), float(box.mass), float(box.friction), float(box.restitution), box.shape]
        + ([list(box.com_offset)] if box.has_com_offset else []),
        "turn": turn if isinstance(turn, str) else float(turn),
        "aim": None if aim is None else float(aim),
        "T_link7_box": [float(v) for v in np.asarray(T_key, dtype=float).ravel()],
        "spin_axis": int(spin_axis),
        "table_height": float(table_height),
        "margins": [float(velocity_margin), float(acceleration_margin)],
        "rest": rest,
    }
    return hashlib.sha256(json.dumps(inputs, sort_keys=True).encode()).hexdigest()


def _encode(value: Any) -> Any:
    if isinstance(value, np.ndarray):
        return {"array": value.tolist()}
    if isinstance(value, Brake):
        return {"brake": {f.name: _encode(getattr(value, f.name)) for f in fields(Brake)}}
    if isinstance(value, ReleaseWindow):
        return {"window": {f.name: _encode(getattr(value, f.name)) for f in fields(ReleaseWindow)}}
    return value


def _decode(value: Any) -> Any:
    if isinstance(value, dict) and "array" in value:
        return np.asarray(value["array"], dtype=float)
    if isinstance(value, dict) and "brake" in value:
        return Brake(**{name: _decode(v) for name, v in value["brake"].items()})
    if isinstance(value, dict) and "window" in value:
        return ReleaseWindow(**{name: _decode(v) for name, v in value["window"].items()})
    return value


def to_json(target: ReleaseTarget) -> str:
    """A target as JSON text (floats in full precision)."""
    return json.dumps({f.name: _encode(getattr(target, f.name)) for f in fields(ReleaseTarget)})


def from_json(text: str) -> ReleaseTarget:
    """The target written by :func:`to_json`. Raises ValueError, KeyError or TypeError when malformed."""
    data = json.loads(text)
    return ReleaseTarget(**{f.name: _decode(data[f.name]) for f in fields(ReleaseTarget)})


def load(key: str) -> ReleaseTarget | None:
    """The stored target of ``key``, or None (no store, no entry, or an unreadable one)."""
    directory = cache_dir()
    if directory is None:
        return None
    try:
        return from_json((directory / f"{key}.json").read_text(encoding="utf-8"))
    except (OSError, ValueError, KeyError, TypeError):
        return None


def save(key: str, target: ReleaseTarget) -> None:
    """Store ``target`` under ``key`` (atomically; a store that cannot be written is skipped)."""
    directory = cache_dir()
    if directory is None:
        return
    try:
        directory.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=directory, prefix=f".{key}.", suffix=".tmp")
        try:
            with os.fdopen(fd, "w", encoding="utf-8") as handle:
                handle.write(to_json(target))
            os.replace(tmp, directory / f"{key}.json")
        except BaseException:
            Path(tmp).unlink(missing_ok=True)
            raise
    except OSError:
        return
