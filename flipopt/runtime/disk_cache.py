"""Where flipopt keeps, between processes, what it computes once per machine, and the fingerprints that
name an entry so that it is never stale.

Two stores use it: the release targets (:mod:`flipopt.release.store`) and ``opt``'s programme functions
(:mod:`flipopt.planners.nlp_functions`). Where: ``$FLIPOPT_CACHE_DIR`` if set (``off`` or empty: no store),
else ``$XDG_CACHE_HOME/flipopt``, else ``~/.cache/flipopt``; each store in its own folder under it.
"""

from __future__ import annotations

import functools
import hashlib
import os
from importlib.metadata import version
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from flipopt.box import Box

CACHE_ENV = "FLIPOPT_CACHE_DIR"
"""Environment variable naming the cache directory (``off`` or empty turns every store off)."""

_PACKAGE_ROOT = Path(__file__).resolve().parent.parent  # flipopt/


def cache_root() -> Path | None:
    """The directory the stores live under, or None when storing is off."""
    value = os.environ.get(CACHE_ENV)
    if value is not None:
        return None if value.strip().lower() in ("", "off") else Path(value).expanduser()
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "flipopt"


@functools.lru_cache(maxsize=8)
def source_fingerprint(label: str, parts: tuple[str, ...]) -> str:
    """Hash of ``label``, the CasADi and NumPy versions and the source of ``parts`` of flipopt (package
    folders, whose ``*.py`` files count, or single files, relative to the package; hex)."""
    digest = hashlib.sha256(f"{label} casadi {version('casadi')} numpy {np.__version__}".encode())
    for part in parts:
        path = _PACKAGE_ROOT / part
        for file in sorted(path.glob("*.py")) if path.is_dir() else [path]:
            digest.update(f"{part}/{file.name}".encode())
            digest.update(file.read_bytes())
    return digest.hexdigest()


@functools.lru_cache(maxsize=8)
def files_fingerprint(*paths: str) -> str:
    """Hash of the contents of ``paths`` (e.g. a robot description's URDF and limits; hex)."""
    digest = hashlib.sha256()
    for path in paths:
        digest.update(Path(path).read_bytes())
    return digest.hexdigest()


def box_inputs(box: Box) -> list:
    """What of a :class:`flipopt.box.Box` enters a store's key: size [m], mass [kg], friction, restitution,
    shape and centre-of-mass offset [m]."""
    return [list(map(float, box.size)), float(box.mass), float(box.friction), float(box.restitution), box.shape,
            list(map(float, box.com_offset))]
