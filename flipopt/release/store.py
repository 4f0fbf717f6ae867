"""Release targets kept on disk between processes, so that only the first plan of a box, flip and grasp
frame on a machine pays the release programme's solve (seconds: two landing ends, seeded starts, two
stages), and later processes read it back in milliseconds.

An entry's key is a hash of everything the solve depends on: the flip problem
(:class:`flipopt.problem.FlipProblem`: the robot's description files, limits and base pose, the box, the
flip, the grasp frame, the spin axis, the table height, the margins), the source of the modules that
build and solve the programme, and the CasADi and NumPy versions. Anything else
changed is a different key, so an entry is never stale; an unreadable entry is solved again and
rewritten. Entries are JSON (floats written with full precision, so they read back bit for bit),
written atomically.

Where: under :func:`flipopt.runtime.disk_cache.cache_root` (``$FLIPOPT_CACHE_DIR``, ``off`` for no store), in
``release-targets/``.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import fields
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from flipopt.runtime.files import write_atomically
from flipopt.runtime.disk_cache import CACHE_ENV, cache_root, source_fingerprint
from flipopt.release.brake import Brake
from flipopt.release.programme import ReleaseTarget
from flipopt.release.window import ReleaseWindow

if TYPE_CHECKING:
    from flipopt.problem import FlipProblem

__all__ = ["CACHE_ENV", "cache_dir", "entry_key", "from_json", "load", "save", "to_json"]

FORMAT_VERSION = 4
"""Version of an entry's layout; part of the key (2: the release window; 3: the rest offset; 4: keyed by
the flip problem, solved in the base frame)."""

_SOURCE_PACKAGES = ("release", "physics", "robot", "box.py", "grasp.py", "problem.py")
"""Packages and modules of flipopt whose source decides a target (their files' contents enter the key):
the box's geometry and the gripper's (the brake's clearance from the fingers) among them."""


def cache_dir() -> Path | None:
    """The directory release targets are stored in, or None when the store is off."""
    root = cache_root()
    return None if root is None else root / "release-targets"


def _code_fingerprint() -> str:
    """Hash of the source that builds and solves the programme, and of the solver's and NumPy's versions."""
    return source_fingerprint(f"release-targets {FORMAT_VERSION}", _SOURCE_PACKAGES)


def entry_key(problem: FlipProblem, rest: str = "") -> str:
    """The hash naming a target's entry (hex): the problem's key inputs
    (:meth:`flipopt.problem.FlipProblem.key_inputs`, in the base frame where the release is solved), the
    code that solves it, and ``rest``: a release of a flip to a place (its rest radius, or an end of the
    reachable band), "" the flip's best release."""
    inputs = {"code": _code_fingerprint(), "problem": problem.key_inputs(), "rest": rest}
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
    """Store ``target`` under ``key`` (atomically: :func:`flipopt.runtime.files.write_atomically`; a store
    that cannot be written is skipped)."""
    directory = cache_dir()
    if directory is None:
        return
    try:
        directory.mkdir(parents=True, exist_ok=True)
        write_atomically([(directory / f"{key}.json", [to_json(target)])])
    except OSError:
        return
