"""Ctrl-C that solvers cannot swallow.

CasADi's IPOPT interface turns a ``KeyboardInterrupt`` raised inside a solve into a failed solve
(status ``NonIpopt_Exception_Thrown``), so a planner would go on with its next start or fallback. Under
:func:`interrupts_noted` (the CLI runs every command in it) a SIGINT is also noted, and the solve sites
call :func:`raise_if_interrupted` after a failed solve to turn it back into the interrupt it was; the
warning CasADi prints when it catches the interrupt is kept off stderr, so the CLI's own line is the
only one. CasADi's bindings also lose a KeyboardInterrupt raised while they convert an argument (SWIG
takes the failed conversion for a wrong type and tries the next overload), as happens while a
programme is built from many small expressions; the solve sites therefore also call
:func:`raise_if_interrupted` before each solve. And where the interrupt lands inside a Python callback
of CasADi's (a conversion while ``OptiSol.value`` runs), CasADi's C code returns with it set and Python
raises ``SystemError`` from it: :func:`caused_by_interrupt` tells such an error from a real one.
"""

from __future__ import annotations

import contextlib
import signal
import sys
import threading
from collections.abc import Iterator
from types import FrameType
from typing import Any, TextIO

_requested = threading.Event()


class _WithoutSolverInterruptWarnings:
    """A text stream passing everything to ``stream`` but CasADi's warning that it caught the interrupt
    (the CLI reports an interrupt in one line of its own)."""

    def __init__(self, stream: TextIO):
        self.stream = stream
        self._line = ""  # CasADi writes a warning in pieces: lines are judged whole

    def write(self, text: str) -> int:
        *lines, self._line = (self._line + text).split("\n")
        for line in lines:
            if SOLVER_INTERRUPT_WARNING not in line:
                self.stream.write(line + "\n")
        return len(text)

    def flush(self) -> None:
        if self._line and SOLVER_INTERRUPT_WARNING not in self._line:
            self.stream.write(self._line)
        self._line = ""
        self.stream.flush()

    def __getattr__(self, name: str) -> Any:
        return getattr(self.stream, name)


SOLVER_INTERRUPT_WARNING = 'WARNING("KeyboardInterruptException")'
"""What CasADi writes to Python's stderr when a KeyboardInterrupt lands inside a solve."""


def _on_sigint(signum: int, frame: FrameType | None) -> None:
    _requested.set()
    if not isinstance(sys.stderr, _WithoutSolverInterruptWarnings):
        sys.stderr = _WithoutSolverInterruptWarnings(sys.stderr)
    raise KeyboardInterrupt


@contextlib.contextmanager
def interrupts_noted() -> Iterator[None]:
    """Within the block (on the main thread), SIGINT raises KeyboardInterrupt as usual and is noted;
    after one, CasADi's warning that it caught it is kept off stderr."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    _requested.clear()
    previous, stderr = signal.signal(signal.SIGINT, _on_sigint), sys.stderr
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)
        _requested.clear()  # noted for this block only: a later failed solve is a failure
        if isinstance(sys.stderr, _WithoutSolverInterruptWarnings):
            sys.stderr.flush()
        sys.stderr = stderr


def caused_by_interrupt(exc: BaseException) -> bool:
    """Whether ``exc`` is, or was raised from or while handling, a KeyboardInterrupt (e.g. CasADi's
    ``SystemError: ... returned a result with an exception set`` after an interrupt in a callback)."""
    seen: set[int] = set()
    current: BaseException | None = exc
    while current is not None and id(current) not in seen:
        if isinstance(current, KeyboardInterrupt):
            return True
        seen.add(id(current))
        current = current.__cause__ or current.__context__
    return False


def raise_if_interrupted() -> None:
    """Raise KeyboardInterrupt when a SIGINT was noted (a solver caught it and reported a failure)."""
    if _requested.is_set():
        raise KeyboardInterrupt
