"""A robot description's URDF as every library flipopt hands it to can load it.

A description names its URDF by a path relative to its ``robot.toml`` or by a ROS package URI
(``package://example-robot-data/robots/panda_description/urdf/panda.urdf``). Packages are found among the
installed Python distributions (``example-robot-data`` installs its ROS share folder as
``cmeel.prefix/share/<package>``), then in ``ROS_PACKAGE_PATH`` and ``AMENT_PREFIX_PATH``, so that a user
sets nothing. Pinocchio reads meshes by package, placo and PyBullet do not: a URDF that names its meshes by
``package://`` is written once, with every package URI made an absolute path, into the cache
(``<cache>/urdf/``; a temporary folder when the stores are off), and that copy is what flipopt loads.
"""

from __future__ import annotations

import functools
import hashlib
import importlib.metadata as metadata
import os
import re
import tempfile
from pathlib import Path

from flipopt.errors import RobotDescriptionError
from flipopt.runtime.disk_cache import cache_root
from flipopt.runtime.files import write_atomically

PACKAGE_URI = re.compile(r"package://([^/\"'\s]+)/([^\"'\s<>]*)")
"""A ROS package URI: ``package://<package>/<path inside it>``."""

RELATIVE_FILE = re.compile(r'filename="(?!/|[a-z]+://)([^"]+)"')
"""A mesh named by a path relative to its URDF (which the copy, written elsewhere, makes absolute)."""


def locate(reference: str, relative_to: Path) -> Path:
    """The URDF file ``reference`` names: a ``package://`` URI, or a path (relative to ``relative_to``)."""
    match = PACKAGE_URI.fullmatch(reference)
    path = package_root(match.group(1)) / match.group(2) if match else relative_to / reference
    if not path.is_file():
        raise RobotDescriptionError(f"urdf = {reference!r} names no file ({path})")
    return path


def loadable(urdf: Path) -> Path:
    """``urdf``, or its copy with every ``package://`` URI (and every mesh path relative to ``urdf``) made an
    absolute path, written once, in the cache."""
    text = urdf.read_text()
    if "package://" not in text:
        return urdf
    resolved = PACKAGE_URI.sub(lambda m: str(package_root(m.group(1)) / m.group(2)), text)
    resolved = RELATIVE_FILE.sub(lambda m: f'filename="{(urdf.parent / m.group(1)).resolve()}"', resolved)
    digest = hashlib.sha256(resolved.encode()).hexdigest()[:16]
    target = _folder() / f"{urdf.stem}-{digest}.urdf"
    if not target.is_file() or target.read_text() != resolved:
        write_atomically([(target, [resolved])])
    return target


@functools.lru_cache(maxsize=32)
def package_root(package: str) -> Path:
    """The folder of the ROS package ``package``: an installed distribution's ``share/<package>`` (the
    distribution called ``package`` looked at first), else in ``ROS_PACKAGE_PATH`` or ``AMENT_PREFIX_PATH``."""
    others = sorted({d.metadata["Name"] for d in metadata.distributions()} - {package})
    for name in (package, *others):
        root = _shared_by(name, package)
        if root is not None:
            return root
    for variable, below in (("ROS_PACKAGE_PATH", ""), ("AMENT_PREFIX_PATH", "share")):
        for entry in filter(None, os.environ.get(variable, "").split(os.pathsep)):
            candidate = Path(entry) / below / package
            if candidate.is_dir():
                return candidate
    raise RobotDescriptionError(
        f"ROS package {package!r} is installed nowhere flipopt looks: no Python distribution ships "
        f"share/{package}, and ROS_PACKAGE_PATH and AMENT_PREFIX_PATH hold no {package}/ folder; "
        f"install it (pip install {package}, if it is on PyPI) or add its parent folder to ROS_PACKAGE_PATH")


def _shared_by(distribution: str, package: str) -> Path | None:
    """The ``share/<package>`` folder the installed ``distribution`` ships, if it ships one."""
    try:
        files = metadata.files(distribution) or []
    except metadata.PackageNotFoundError:
        return None
    for file in files:
        parts = file.parts
        if "share" in parts[:-2]:
            i = parts.index("share")
            if parts[i + 1] == package:
                return Path(str(file.locate())).parents[len(parts) - i - 3]
    return None


@functools.lru_cache(maxsize=1)
def _folder() -> Path:
    """Where resolved URDFs are written: ``<cache>/urdf``, or a temporary folder when storing is off or
    the cache cannot be written."""
    root = cache_root()
    if root is not None:
        try:
            (root / "urdf").mkdir(parents=True, exist_ok=True)
            return root / "urdf"
        except OSError:
            pass
    return Path(tempfile.mkdtemp(prefix="flipopt-urdf-"))
