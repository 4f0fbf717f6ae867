"""Ctrl-C that solvers cannot swallow.

CasADi's IPOPT interface turns a ``KeyboardInterrupt`` raised inside a solve into a failed solve
(status ``NonIpopt_Exception_Thrown``), so a planner would go on with its next start or fallback. Under
:func:`interrupts_noted` (the CLI runs every command in it) a SIGINT is also noted, and the solve sites
call :func:`raise_if_interrupted` after a failed solve to turn it back into the interrupt it was.
"""

from __future__ import annotations

import contextlib
import signal
import threading
from collections.abc import Iterator
from types import FrameType

_requested = threading.Event()


def _on_sigint(signum: int, frame: FrameType | None) -> None:
    _requested.set()
    raise KeyboardInterrupt


@contextlib.contextmanager
def interrupts_noted() -> Iterator[None]:
    """Within the block (on the main thread), SIGINT raises KeyboardInterrupt as usual and is noted."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    _requested.clear()
    previous = signal.signal(signal.SIGINT, _on_sigint)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)


def raise_if_interrupted() -> None:
    """Raise KeyboardInterrupt when a SIGINT was noted (a solver caught it and reported a failure)."""
    if _requested.is_set():
        raise KeyboardInterrupt
