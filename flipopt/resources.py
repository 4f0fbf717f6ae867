"""Where flipopt's data lives: the robot descriptions (``robots/``) and problem sets (``problems/``).

A wheel carries them inside the package (``flipopt/_data``); an editable install or a source checkout
reads them from the repository's top level.
"""

from __future__ import annotations

from pathlib import Path

from flipopt.errors import RobotDescriptionError

_PACKAGE_DIR = Path(__file__).resolve().parent


def data_dir(name: str) -> Path:
    """The folder ``name`` ("robots" or "problems"): inside the installed package, else the repository."""
    for candidate in (_PACKAGE_DIR / "_data" / name, _PACKAGE_DIR.parent / name):
        if candidate.is_dir():
            return candidate
    raise RobotDescriptionError(
        f"flipopt's {name!r} folder was found neither in {_PACKAGE_DIR / '_data'} nor in {_PACKAGE_DIR.parent}; "
        "reinstall flipopt (pip install -e .) from a complete checkout"
    )


def robot_dir(robot: str = "iiwa14_wsg50") -> Path:
    """The folder of one robot description, e.g. ``robots/iiwa14_wsg50``."""
    root = data_dir("robots")
    path = root / robot
    if not path.is_dir():
        available = sorted(p.name for p in root.iterdir() if p.is_dir())
        raise RobotDescriptionError(f"robot {robot!r} not found in {root}; available: {', '.join(available)}")
    return path
