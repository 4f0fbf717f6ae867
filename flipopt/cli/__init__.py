"""Plan, check and simulate box flips with a 7-DoF arm and a parallel gripper (the iiwa 14 + WSG-50, the Panda).

The ``flipopt`` command (docs/cli.md): it parses and checks the arguments (everything that can be
refused is refused before any long work), calls the library and prints
(:mod:`flipopt.cli.output`: ``label: value unit`` lines, ``--verbose``, ``--json``); a
:class:`FlipoptError` becomes one line on stderr and exit status 2, Ctrl-C one line and status 130.

Layout: :mod:`~flipopt.cli.parser` (the argument tree and the groups commands share),
:mod:`~flipopt.cli.common` (checks and values several commands use), one module per command
(``demo``, ``flip``, ``play``, ``export``, ``perceive``, ``bench`` with ``robustness``, ``report``, ``feasibility``,
``robot``) and :mod:`~flipopt.cli.output`.
"""

from __future__ import annotations

import sys

from flipopt.cli.parser import build_parser, join_negative_numbers
from flipopt.cli.parser import refuse_empty_values as _refuse_empty_values
from flipopt.errors import FlipoptError, InfeasibleFlipError
from flipopt.runtime.interrupts import caused_by_interrupt, interrupts_noted

__all__ = ["INTERRUPTED_STATUS", "build_parser", "console", "main"]

INTERRUPTED_STATUS = 130
"""Exit status after Ctrl-C (128 + SIGINT, as shells report it)."""

ERROR_STATUS = 2
"""Exit status after a :class:`FlipoptError` (as argparse's for a usage error)."""


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``flipopt`` console script; returns the exit status."""
    command = "flipopt"
    try:
        with interrupts_noted():
            parser = build_parser()
            args = parser.parse_args(join_negative_numbers(sys.argv[1:] if argv is None else list(argv)))
            _refuse_empty_values(parser, args)
            command = f"flipopt {args.command}"
            args.run_command = main  # for the commands that run others (report --run)
            status: int = args.run(args)
            return status
    except KeyboardInterrupt:
        print(f"{command}: interrupted", file=sys.stderr)
        return INTERRUPTED_STATUS
    except Exception as exc:
        if caused_by_interrupt(exc):  # an interrupt that a library's C code turned into another error
            print(f"{command}: interrupted", file=sys.stderr)
            return INTERRUPTED_STATUS
        if isinstance(exc, FlipoptError):
            print(f"{command}: error: {exc}{_flag_hint(exc)}", file=sys.stderr)
            return ERROR_STATUS
        raise


def _flag_hint(error: FlipoptError) -> str:
    """The option that would change what a library error refused, in the CLI's terms ("" where none)."""
    import math

    turn = getattr(error, "largest_turn_rad", None) if isinstance(error, InfeasibleFlipError) else None
    if turn is None:
        return ""
    return f" (use --flip {math.floor(100 * turn) / 100:.2f} or less, or a named flip within reach)"


def console() -> None:
    """The console script: exits with :func:`main`'s status."""
    sys.exit(main())

