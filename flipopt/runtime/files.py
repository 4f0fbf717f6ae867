"""Files written whole or not at all: every file of a set is written to a temporary file beside its
target first, then each moved over its target (``os.replace``), so that a failure or Ctrl-C never leaves
a half-written file, nor a temporary one (flip.csv and flip.json, the release store's entries)."""

from __future__ import annotations

import contextlib
import os
import signal
import tempfile
import threading
from collections.abc import Iterable, Iterator
from pathlib import Path


def _write_temp(target: Path, chunks: Iterable[str]) -> Path:
    """Write ``chunks`` to a new fsynced temporary file beside ``target``; on failure remove it and re-raise."""
    fd, name = tempfile.mkstemp(dir=target.parent, prefix=f".{target.name}.", suffix=".tmp")
    temp = Path(name)
    try:
        with os.fdopen(fd, "w", encoding="utf-8", newline="\n") as f:
            for chunk in chunks:
                f.write(chunk)
            f.flush()
            os.fsync(f.fileno())
        os.chmod(temp, 0o644)
    except BaseException:
        temp.unlink(missing_ok=True)
        raise
    return temp


def _fsync_directory(directory: Path) -> None:
    with contextlib.suppress(OSError):  # not every platform can open a directory
        fd = os.open(directory, os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)


@contextlib.contextmanager
def _interrupts_deferred() -> Iterator[None]:
    """Hold SIGINT and SIGTERM back (on the main thread of a POSIX process) until the block ends, so
    that Ctrl-C cannot land between creating a temporary file and taking note of it; elsewhere a no-op."""
    if not hasattr(signal, "pthread_sigmask") or threading.current_thread() is not threading.main_thread():
        yield
        return
    held = {signal.SIGINT, signal.SIGTERM}
    previous = signal.pthread_sigmask(signal.SIG_BLOCK, held)
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, previous)


def write_atomically(files: Iterable[tuple[Path, Iterable[str]]]) -> None:
    """Write every (path, text chunks) pair: all to temporary files first, then each moved over its
    target with ``os.replace``. If producing or writing any chunk fails, no target is touched and no
    temporary file remains; Ctrl-C is held back until the files are written (then it interrupts)."""
    with _interrupts_deferred():
        _write_all(files)


def _write_all(files: Iterable[tuple[Path, Iterable[str]]]) -> None:
    temps: list[tuple[Path, Path]] = []
    try:
        for target, chunks in files:
            temps.append((_write_temp(target, chunks), target))
        for temp, target in temps:
            os.replace(temp, target)
        for directory in {target.parent for _, target in temps}:
            _fsync_directory(directory)
    finally:
        for temp, _ in temps:
            temp.unlink(missing_ok=True)
