"""One thread for the BLAS under flipopt's IPOPT solves.

CasADi's wheel bundles its own OpenBLAS (``libcasadi-tp-openblas``), which IPOPT's linear solver MUMPS
calls. On its first call that OpenBLAS starts a worker thread for each further core, and the workers
spin between calls. flipopt's systems are small (a few thousand rows), so the worker only burns a core:
measured on this project's 2-core machines, a solve of ``opt``'s programme took as long with it as
without it, but used twice the CPU time, and two benchmark workers (each with its spinning thread) took
25 s for a 20-pose ``opt`` run that takes 10 s with one BLAS thread each (median plan 0.52 -> 0.43 s,
p95 1.86 -> 0.54 s; docs/notebook/performance.md, "How fast `opt` plans").

:func:`limit_solver_threads` sets that OpenBLAS to one thread before the first solve. It changes only
CasADi's private copy (NumPy's and SciPy's BLAS are left as they are), and nothing at all when
``OPENBLAS_NUM_THREADS`` is set (OpenBLAS reads it itself: the user's choice).
"""

from __future__ import annotations

import ctypes
import functools
import glob
import os

LIBRARY_PATTERN = "libcasadi-tp-openblas*"
"""CasADi's bundled OpenBLAS, in the casadi package's directory (its name in CasADi 3.6-3.8's wheels)."""


@functools.cache
def limit_solver_threads() -> str | None:
    """Set CasADi's bundled OpenBLAS to one thread (once per process; call before the first solve).

    Returns the library's path, or None where nothing was changed: ``OPENBLAS_NUM_THREADS`` is set, or
    the wheel has no such library (another build of CasADi), or it does not export
    ``openblas_set_num_threads``."""
    if "OPENBLAS_NUM_THREADS" in os.environ:
        return None
    import casadi

    for path in sorted(glob.glob(os.path.join(os.path.dirname(casadi.__file__), LIBRARY_PATTERN))):
        try:
            library = ctypes.CDLL(path)  # the copy IPOPT's plugin uses: one per process
            library.openblas_set_num_threads(1)
        except (OSError, AttributeError):
            continue
        return path
    return None
