"""``flipopt report``: write docs/results/README.md from the standard runs (with ``--run``: make them first)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from flipopt.bench.report import suite_commands, write_page
from flipopt.cli.common import check_out_dir, refuse_unused
from flipopt.errors import InvalidValueError


def run(args: argparse.Namespace) -> int:
    results, page = Path(args.results), Path(args.page)
    if not args.make_runs:
        refuse_unused(args, "--run", {"workers": "--workers", "only": "--only", "drake": "--drake"})
    workers = 2 if args.workers is None else args.workers
    if page.is_dir():
        raise InvalidValueError(f"--page {args.page}: is a directory; give the page's file name, "
                                "e.g. docs/results/README.md")
    check_out_dir(str(page.parent), "--page")
    if args.make_runs:
        main = args.run_command  # the CLI's entry point (flipopt.cli.main): each run is a flipopt command
        check_out_dir(args.results, "--results")
        drake = args.drake == "yes" or (args.drake in (None, "auto") and has_drake())
        only = tuple(n.strip() for n in args.only.split(",") if n.strip()) if args.only else ()
        for suite_run, argv in suite_commands(results, workers, drake, only):
            print(f"== {suite_run.title}: flipopt {' '.join(argv)}", file=sys.stderr, flush=True)
            status = main(argv)
            if status != 0:
                return status
    print(f"wrote: {write_page(results, page)}")
    return 0


def has_drake() -> bool:
    """Whether the optional drake extra is installed."""
    import importlib.util

    return importlib.util.find_spec("pydrake") is not None
