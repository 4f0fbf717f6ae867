"""What several commands share: checks made before any long work, and the values the options name.

Every check here refuses an option by its flag (an :class:`flipopt.errors.InvalidValueError`, which
:func:`flipopt.cli.main` prints as one line) before a solver or the simulated cell is started.
"""

from __future__ import annotations

import argparse
from collections.abc import Iterable
from pathlib import Path
from typing import TYPE_CHECKING

from flipopt.box import Box, offset_mm
from flipopt.errors import InvalidValueError, RobotDescriptionError
from flipopt.objects import catalogue_box
from flipopt.perception.segmentation import SegmentationConfig
from flipopt.planning import read_ahead, shared_planner
from flipopt.robot.model import DEFAULT_ROBOT, RobotDescription
from flipopt.sim.executor import RELEASE_DELAY_RANGE_S
from flipopt.validation import random_seed

if TYPE_CHECKING:
    from flipopt.problem import PlanRequest

CELL_ERROR_OPTIONS = {"release_delay": "--release-delay", "grasp_offset": "--grasp-offset", "tracking": "--tracking"}
"""The simulated cell's errors that ``flip --sim`` and ``bench --sim`` take (dest -> flag)."""


def check_out_dir(out: str, option: str = "--out", flip_file: bool = False) -> None:
    """Refuse, before any work, an output directory that cannot be made: an existing file, or a path
    below a file. With ``flip_file``, ``out`` may also be a ``.csv``/``.json`` path (see
    :func:`flipopt.io.flipfile.flip_paths`), whose directory is checked."""
    path = Path(out)
    if flip_file and path.suffix.lower() in (".csv", ".json"):
        path = path.parent
    if path.exists() and not path.is_dir():
        raise InvalidValueError(f"{option} {out}: exists and is not a directory; give a directory (it is made if "
                                "missing) or remove the file")
    for parent in path.parents:
        if parent.exists():
            if not parent.is_dir():
                raise InvalidValueError(f"{option} {out}: {parent} is a file, not a directory, so {out} cannot be "
                                        "made; give a path below a directory")
            break


def check_noise_and_seed(noise: float, seed: int) -> None:
    """Refuse an unusable ``--noise`` or ``--seed`` before building the simulated cell."""
    SegmentationConfig.for_noise(noise, "--noise")
    random_seed(seed, "--seed")


def refuse_unused(args: argparse.Namespace, needs: str, options: dict[str, str]) -> None:
    """Refuse options (dest -> flag) given a value while ``needs`` (a flag) is off: they would do nothing."""
    given = [flag for dest, flag in options.items() if getattr(args, dest) is not None]
    if given:
        raise InvalidValueError(f"{', '.join(given)} only act{'s' if len(given) == 1 else ''} with {needs}; add "
                                f"{needs} or drop {'it' if len(given) == 1 else 'them'}")


def cell_errors(args: argparse.Namespace) -> tuple[float, float, str]:
    """(release delay [s], grasp offset [m], tracking model) from ``--release-delay``, ``--grasp-offset``
    and ``--tracking`` (their defaults when not given), refused if out of range."""
    delay = 0.0 if args.release_delay is None else args.release_delay
    offset = 0.0 if args.grasp_offset is None else args.grasp_offset
    lo, hi = RELEASE_DELAY_RANGE_S
    if not lo < delay < hi:
        raise InvalidValueError(f"--release-delay {delay:g}: the fingers' delay after the planned release must lie "
                                f"in ({lo:g}, {hi:g}) s (negative: early), e.g. --release-delay -0.005")
    if not abs(offset) < 0.1:
        raise InvalidValueError(f"--grasp-offset {offset:g}: the grip's offset along the box's long edge must be "
                                "under 0.1 m either way (the default box is 0.2 m long), e.g. --grasp-offset 0.005")
    return delay, offset, args.tracking or "ideal"


def cell_errors_text(delay: float, offset: float, tracking: str, jitter: float = 0.0,
                     com_offset: tuple[float, ...] | None = None) -> str:
    """The cell's errors in words, for the benchmark's summaries (a paragraph of summary.md)."""
    when = ("on time" if delay == 0 else f"{abs(delay) * 1e3:g} ms {'late' if delay > 0 else 'early'}")
    if jitter:
        when += f" +- up to {jitter * 1e3:g} ms (uniform per pose)"
    mass = ("" if com_offset is None else f", the box's centre of mass at {offset_mm(com_offset)} mm from its centre "
            "(the plan assumes its own)")
    return (f"Cell: release {when}, grasp {'centred' if offset == 0 else f'{offset * 1e3:g} mm off centre'}, "
            f"{tracking} tracking{mass} (docs/simulation.md).")


def turn_of(text: str) -> str | float:
    """A ``--flip`` value: a named flip, or a rotation to upright [rad]."""
    try:
        return float(text)
    except ValueError:
        return text


def planner_names(text: str) -> list[str]:
    """The names in a comma-separated ``--planners`` value (empty entries dropped)."""
    return [n.strip() for n in text.split(",") if n.strip()]


def object_of(args: argparse.Namespace, base: Box | None = None) -> Box | None:
    """The object the object options (:func:`flipopt.cli.parser.add_object_arguments`) name (None: none
    named, no default); ``base``: the object --com-offset alone moves (a problem set's)."""
    custom = args.box is not None or args.cylinder is not None
    if not custom:
        if args.mass is not None or args.friction is not None:
            raise InvalidValueError("--mass and --friction describe a custom object: give them with --box L,W,H or "
                                    "--cylinder D,L (a catalogue --object has its own)")
        name = args.object or args.default_object
        if name is None:
            return None if base is None or args.com_offset is None else with_com_offset(base, args.com_offset)
        return with_com_offset(catalogue_box(name), args.com_offset)
    if args.mass is None:
        raise InvalidValueError(f"--{'box' if args.box is not None else 'cylinder'} needs --mass KG, the object's mass")
    friction = 0.8 if args.friction is None else args.friction
    if args.box is not None:
        return with_com_offset(Box(size=args.box, mass=args.mass, friction=friction), args.com_offset)
    diameter, length = args.cylinder
    return with_com_offset(Box.cylinder(diameter, length, args.mass, friction), args.com_offset)


def with_com_offset(box: Box, offset: tuple[float, ...] | None) -> Box:
    """``box`` with its centre of mass ``offset`` from its centre, box frame [m] (None: as it is)."""
    import dataclasses

    if offset is None:
        return box
    x, y, z = offset
    return dataclasses.replace(box, com_offset=(x, y, z))


def robot_of(text: str, option: str = "--robot") -> str:
    """The robot ``text`` names (``--robot NAME|PATH``), checked before any work, as
    :func:`flipopt.planning.shared_robot` takes it: the name, or the description's absolute path (so that
    worker processes find it from anywhere).

    Raises:
        RobotDescriptionError: naming the option: a name not in ``robots/`` (with the robots that are), a
            path with no ``robot.toml``, or a description that does not read (the file and the key).
    """
    try:
        RobotDescription.load(text)
    except RobotDescriptionError as exc:
        raise RobotDescriptionError(f"{option}: {exc}") from exc
    path = Path(text)
    return str(path.resolve()) if path.exists() else text


def load_planner(name: str, request: PlanRequest | None = None, robot: str | None = None) -> float:
    """Build this process's planner ``name`` for ``robot`` (a name or path; None: the default robot;
    :func:`flipopt.planning.shared_planner`: its imports and models) before anything is timed, reading
    what it will read from disk for ``request`` beside it (:func:`flipopt.planning.read_ahead`); returns
    the time it took [s]."""
    import time

    started = time.perf_counter()

    if request is not None:
        read_ahead(name, request)
    shared_planner(name, DEFAULT_ROBOT if robot is None else robot)  # the key plan_flip's planner_of uses
    return time.perf_counter() - started


def command_line(args: argparse.Namespace, always: Iterable[str] = ()) -> str:
    """The command that parses to ``args`` (a run's record; ``args.command_parser``: its command's parser,
    set by :func:`flipopt.cli.parser.build_parser`): ``flipopt COMMAND`` and each option that is
    required, in ``always``, or not at its default, in the parser's order (``--flag value``, or
    ``--flag=-value`` for a value that starts with a minus; lengths joined by commas; the values of an
    ``nargs`` option space-separated)."""
    words = ["flipopt", args.command]
    for action in args.command_parser._actions:
        if not action.option_strings or isinstance(action, argparse._HelpAction):
            continue
        value, flag = getattr(args, action.dest), action.option_strings[-1]
        if value == action.default and not action.required and flag not in always:
            continue
        if action.nargs == 0:
            words += [flag] if value else []
        elif action.nargs is not None:
            words += [flag, *map(str, value)]
        else:
            text = ",".join(map(str, value)) if isinstance(value, tuple) else str(value)
            words += [f"{flag}={text}"] if text.startswith("-") else [flag, text]
    return " ".join(words)
