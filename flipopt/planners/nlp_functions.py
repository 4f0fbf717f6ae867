"""A nonlinear programme as CasADi functions of numbers: built once from an Opti programme, kept on disk,
solved by IPOPT without the symbolic graph.

Building ``opt``'s programme (:class:`flipopt.planners.optimization.FlipProgramme`: Opti's graph, then its
expansion to SX and the derivatives IPOPT asks for) takes about 1.7 s of a process's first plan; reading
the functions back from disk takes about 0.5 s (CasADi releases the GIL while it deserialises, so the
two largest files load side by side). What an :class:`NlpFunctions` holds:

- ``nlp``: (x, p) -> (f, g): the expanded objective and the constraint rows that are not bounds on single
  variables (``casadi.detect_simple_bounds`` finds those, and they become IPOPT's variable bounds);
- ``jac_g`` and ``grad_f``: their derivatives, as IPOPT's interface asks for them;
- ``hess_lag``: the upper triangle of the Hessian of the Lagrangian, without the curvature of the rows
  ``flat_rows`` (:func:`hessian_without`; none left out: the exact Hessian);
- ``bounds``: p -> (lbx, ubx, lbg, ubg);
- ``readout``: (x, p) -> the named values a caller reads after a solve;
- where each named variable and parameter sits in x and p (index arrays shaped as the variable), and the
  default initial guess.

The store (:func:`load`, :func:`save`) keeps one folder per key under
:func:`flipopt.runtime.disk_cache.cache_root`'s ``opt-programmes/``: CasADi's own serialisation of each function
(about 55 MB for ``opt``'s quarter flip) and a JSON layout, at most :data:`MAX_STORED` folders (the least
recently used removed). The caller makes the key (it must hash everything the functions depend on); a
folder that cannot be read is built again. :func:`read_ahead` starts reading an entry on a background
thread, so that a process can read it while it still imports what will solve it; :func:`load` then
waits for that read instead of making its own.

Reading on threads relies on CasADi's symbolics being thread-safe (atomic reference counts: its wheels
are built with ``CASADI_WITH_THREADSAFE_SYMBOLICS``); with a CasADi built without it, entries are read
on the calling thread only (:func:`threadsafe_symbolics`).
"""

from __future__ import annotations

import functools
import json
import logging
import os
import shutil
import tempfile
from concurrent.futures import Future, ThreadPoolExecutor
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from flipopt.runtime.disk_cache import cache_root

if TYPE_CHECKING:
    import casadi as ca

log = logging.getLogger(__name__)

FUNCTIONS = ("nlp", "jac_g", "grad_f", "hess_lag", "bounds", "readout")
"""The functions an :class:`NlpFunctions` holds (one file each in the store), largest first."""

_LOAD_ORDER = ("jac_g", "hess_lag", "nlp", "grad_f", "bounds", "readout")
"""Order the files are read in, on two threads: the two largest (about 27 and 24 MB) first."""

FORMAT_VERSION = 1
"""Version of a stored folder's layout (the caller's key should include it)."""

MAX_STORED = 16
"""Entries the store keeps at most (about 55 MB each for ``opt``); saving one more removes the least
recently read or written."""

_ahead: dict[str, Future[NlpFunctions]] = {}
"""Reads started by :func:`read_ahead` that :func:`load` has not taken yet, by key."""

_asked: set[str] = set()
"""Keys this process has read or started reading (a second read ahead of one is not started)."""


@dataclass(frozen=True, eq=False)
class NlpFunctions:
    """A programme ``min f(x, p) s.t. lbg(p) <= g(x, p) <= ubg(p), lbx(p) <= x <= ubx(p)`` as functions.

    Attributes:
        functions: name -> CasADi function (:data:`FUNCTIONS`).
        variables, parameters: name -> integer index array into x or p, shaped as the variable.
        readout_names: the names of ``readout``'s outputs, in order.
        x0: the default initial guess (the values Opti held when the programme was built).
        flat_rows: rows of ``g`` whose curvature ``hess_lag`` leaves out (indices into g).
    """

    functions: dict[str, Any]
    variables: dict[str, np.ndarray]
    parameters: dict[str, np.ndarray]
    readout_names: tuple[str, ...]
    x0: np.ndarray
    flat_rows: tuple[int, ...] = ()
    _solvers: dict[tuple, Any] = field(default_factory=dict, repr=False)

    @classmethod
    def of_opti(cls, opti: ca.Opti, variables: dict[str, Any], parameters: dict[str, Any], readout: dict[str, Any],
                flat_rows: list[range] | None = None) -> NlpFunctions:
        """The functions of ``opti``'s programme: ``variables`` and ``parameters`` name its decision
        variables and parameters (Opti symbols), ``readout`` the expressions to read after a solve;
        ``flat_rows``: rows of ``opti.g`` (ranges) whose curvature the Hessian leaves out."""
        import casadi as ca

        X, P = ca.SX.sym("x", opti.nx), ca.SX.sym("p", opti.np)
        f, g, lbg, ubg = ca.Function("full", [opti.x, opti.p], [opti.f, opti.g, opti.lbg, opti.ubg]).expand()(X, P)
        kept, lbx, ubx, _, _ = ca.detect_simple_bounds(X, P, g, lbg, ubg)
        kept = [int(i) for i in kept]
        g_kept = g[kept]
        nlp = ca.Function("nlp", [X, P], [f, g_kept], ["x", "p"], ["f", "g"])
        bounds = ca.Function("bounds", [P], [lbx, ubx, lbg[kept], ubg[kept]], ["p"], ["lbx", "ubx", "lbg", "ubg"])
        jac_g = ca.Function("nlp_jac_g", [X, P], [g_kept, ca.jacobian(g_kept, X)], ["x", "p"], ["g", "jac_g_x"])
        grad_f = ca.Function("nlp_grad_f", [X, P], [f, ca.gradient(f, X)], ["x", "p"], ["f", "grad_f_x"])
        names = tuple(readout)
        readout_fn = ca.Function("readout", [opti.x, opti.p], [readout[n] for n in names]).expand()
        flat = set().union(*flat_rows) if flat_rows else set()
        flat_kept = tuple(j for j, i in enumerate(kept) if i in flat)
        x_index = ca.Function("x_index", [opti.x], [variables[n] for n in variables])(np.arange(opti.nx))
        p_index = ca.Function("p_index", [opti.p], [parameters[n] for n in parameters])(np.arange(opti.np))
        x_index = x_index if isinstance(x_index, (list, tuple)) else [x_index]
        p_index = p_index if isinstance(p_index, (list, tuple)) else [p_index]
        x0 = np.asarray(opti.value(opti.x, opti.initial()), dtype=float).ravel()
        hess_lag = hessian_without(X, P, f, g_kept, flat_kept)
        functions = {"nlp": nlp, "jac_g": jac_g, "grad_f": grad_f, "hess_lag": hess_lag, "bounds": bounds,
                     "readout": readout_fn}
        return cls(functions, {n: _indices(v) for n, v in zip(variables, x_index, strict=True)},
                   {n: _indices(v) for n, v in zip(parameters, p_index, strict=True)}, names, x0, flat_kept)

    def with_exact_hessian(self) -> NlpFunctions:
        """The same programme with the exact Hessian of the Lagrangian (built from ``nlp``, about 1 s)."""
        import casadi as ca

        if not self.flat_rows:
            return self
        nlp = self.functions["nlp"]
        X, P = ca.SX.sym("x", nlp.size1_in(0)), ca.SX.sym("p", nlp.size1_in(1))
        f, g = nlp(X, P)
        return replace(self, functions={**self.functions, "hess_lag": hessian_without(X, P, f, g, ())}, flat_rows=(),
                       _solvers={})

    def solver(self, ipopt_options: dict[str, Any]) -> ca.Function:
        """IPOPT on these functions (``nlpsol``; built once per set of options, about 10 ms: it is not asked
        for the multipliers, so it builds no gradient of the Lagrangian)."""
        import casadi as ca

        key = tuple(sorted((k, str(v)) for k, v in ipopt_options.items()))
        if key not in self._solvers:
            F = self.functions
            self._solvers[key] = ca.nlpsol("flip", "ipopt", F["nlp"], {
                "print_time": False, "jac_g": F["jac_g"], "grad_f": F["grad_f"], "hess_lag": F["hess_lag"],
                "calc_lam_p": False, "no_nlp_grad": True, "ipopt": dict(ipopt_options)})
        return self._solvers[key]

    def solve(self, x0: np.ndarray, p: np.ndarray, ipopt_options: dict[str, Any]
              ) -> tuple[np.ndarray, dict[str, Any]]:
        """Run IPOPT from ``x0`` with the parameters ``p``: (x at its last iterate, its stats)."""
        lbx, ubx, lbg, ubg = self.functions["bounds"](p)
        solver = self.solver(ipopt_options)
        result = solver(x0=x0, p=p, lbx=lbx, ubx=ubx, lbg=lbg, ubg=ubg)
        return np.asarray(result["x"], dtype=float).ravel(), dict(solver.stats())

    def read(self, x: np.ndarray, p: np.ndarray) -> dict[str, np.ndarray]:
        """The readout's values at ``x``, ``p`` (name -> array shaped as its expression)."""
        values = self.functions["readout"](x, p)
        values = values if isinstance(values, (list, tuple)) else [values]
        return {n: _array(v) for n, v in zip(self.readout_names, values, strict=True)}

    # --- the store ---------------------------------------------------------------------------------
    def save(self, directory: Path) -> None:
        """Write the functions and the layout into ``directory`` (created, or replaced; atomically: a folder
        beside it renamed into place, so a reader never sees half of one)."""
        directory.parent.mkdir(parents=True, exist_ok=True)
        tmp = Path(tempfile.mkdtemp(dir=directory.parent, prefix=f".{directory.name}."))
        try:
            for name in FUNCTIONS:
                self.functions[name].save(str(tmp / f"{name}.casadi"))
            layout = {"format": FORMAT_VERSION, "readout": list(self.readout_names), "x0": self.x0.tolist(),
                      "flat_rows": list(self.flat_rows),
                      "variables": {n: _encode(v) for n, v in self.variables.items()},
                      "parameters": {n: _encode(v) for n, v in self.parameters.items()}}
            (tmp / "layout.json").write_text(json.dumps(layout), encoding="utf-8")
            if directory.exists():  # an entry that could not be read: moved aside, then removed
                aside = directory.with_name(f".{directory.name}.old-{os.getpid()}")
                try:
                    os.replace(directory, aside)
                except OSError:
                    pass
                shutil.rmtree(aside, ignore_errors=True)
            try:
                os.replace(tmp, directory)
            except OSError:  # another process stored it first
                if not directory.is_dir():
                    raise
        finally:
            shutil.rmtree(tmp, ignore_errors=True)

    @classmethod
    def load(cls, directory: Path, threads: int = 2) -> NlpFunctions:
        """The functions :meth:`save` wrote into ``directory``, read on ``threads`` threads (one where
        CasADi's symbolics are not thread-safe). Raises OSError, ValueError, KeyError or RuntimeError
        (CasADi) when it is missing or unreadable."""
        import casadi as ca

        layout = json.loads((directory / "layout.json").read_text(encoding="utf-8"))
        if layout["format"] != FORMAT_VERSION:
            raise ValueError(f"{directory}: layout format {layout['format']}, not {FORMAT_VERSION}")
        with ThreadPoolExecutor(max_workers=threads if threadsafe_symbolics() else 1) as pool:
            loaded = dict(zip(_LOAD_ORDER, pool.map(lambda n: ca.Function.load(str(directory / f"{n}.casadi")),
                                                    _LOAD_ORDER), strict=True))
        return cls({n: loaded[n] for n in FUNCTIONS},
                   {n: _decode(v) for n, v in layout["variables"].items()},
                   {n: _decode(v) for n, v in layout["parameters"].items()},
                   tuple(layout["readout"]), np.asarray(layout["x0"], dtype=float), tuple(layout["flat_rows"]))


def hessian_without(X: Any, P: Any, f: Any, g: Any, flat_rows: tuple[int, ...] | list[int]) -> ca.Function:
    """IPOPT's ``hess_lag`` for ``min f(X, P) s.t. g(X, P)`` (SX): the upper triangle of the Hessian of the
    Lagrangian ``lam_f f + lam_g . g`` without the curvature of the rows ``flat_rows`` of ``g``: their
    multipliers enter IPOPT's other derivatives, not this one."""
    import casadi as ca

    flat = set(flat_rows)
    curved = [i for i in range(g.numel()) if i not in flat]
    lam_f, lam_g = ca.SX.sym("lam_f"), ca.SX.sym("lam_g", g.numel())
    lagrangian = lam_f * f + ca.dot(lam_g[curved], g[curved])
    hessian = ca.triu(ca.hessian(lagrangian, X)[0])
    return ca.Function("nlp_hess_l", [X, P, lam_f, lam_g], [hessian], ["x", "p", "lam_f", "lam_g"],
                       ["triu_hess_gamma_x_x"])


def stored(key: str) -> Path | None:
    """The folder of ``key``'s entry in the store, or None when storing is off."""
    root = cache_root()
    return None if root is None else root / "opt-programmes" / key


@functools.cache
def threadsafe_symbolics() -> bool:
    """Whether this CasADi was built with thread-safe symbolics (its compiler flags say so)."""
    import casadi as ca

    return "CASADI_WITH_THREADSAFE_SYMBOLICS" in ca.CasadiMeta.compiler_flags()


@functools.cache
def _reader() -> ThreadPoolExecutor:
    """The thread :func:`read_ahead` reads on."""
    return ThreadPoolExecutor(max_workers=1, thread_name_prefix="flipopt-read-ahead")


def read_ahead(key: str) -> bool:
    """Start reading ``key``'s stored functions on a background thread (on one thread: the caller's
    thread goes on importing and building beside it); :func:`load` takes the result. Returns whether a
    read started: not when storing is off, the entry is not stored, this process has read it or started
    to already, or CasADi's symbolics are not thread-safe."""
    directory = stored(key)
    if (key in _asked or directory is None or not (directory / "layout.json").is_file()
            or not threadsafe_symbolics()):
        return False
    _asked.add(key)
    _ahead[key] = _reader().submit(NlpFunctions.load, directory, 1)
    return True


def load(key: str) -> NlpFunctions | None:
    """The stored functions of ``key``, or None (no store, no entry, or one that cannot be read); a read
    :func:`read_ahead` started is waited for."""
    _asked.add(key)
    ahead = _ahead.pop(key, None)
    directory = stored(key)
    if directory is None or not directory.is_dir():
        return None
    try:
        functions = NlpFunctions.load(directory) if ahead is None else ahead.result()
        os.utime(directory)  # recently used: the last to be removed (MAX_STORED)
        return functions
    except (OSError, ValueError, KeyError, TypeError, RuntimeError) as exc:
        log.warning("opt's stored programme %s could not be read (%s); building it again", directory, exc)
        return None


def save(key: str, functions: NlpFunctions) -> None:
    """Store ``functions`` under ``key`` (a store that cannot be written is skipped, with a warning)."""
    directory = stored(key)
    if directory is None:
        return
    try:
        functions.save(directory)
        _remove_least_recent(directory.parent, keep=MAX_STORED)
    except (OSError, RuntimeError) as exc:
        log.warning("opt's programme could not be stored in %s (%s)", directory, exc)


def _remove_least_recent(folder: Path, keep: int) -> None:
    """Remove all but the ``keep`` most recently used entries of ``folder`` (not the hidden, half-written)."""
    entries = [d for d in folder.iterdir() if d.is_dir() and not d.name.startswith(".")]
    entries.sort(key=lambda d: d.stat().st_mtime, reverse=True)
    for old in entries[keep:]:
        shutil.rmtree(old, ignore_errors=True)


def _indices(value: Any) -> np.ndarray:
    return np.rint(_array(value)).astype(int)


def _array(value: Any) -> np.ndarray:
    a = np.asarray(value, dtype=float)
    return a.reshape(value.shape) if hasattr(value, "shape") else a


def _encode(index: np.ndarray) -> dict[str, list[int]]:
    return {"shape": list(index.shape), "index": index.ravel(order="F").tolist()}


def _decode(value: dict[str, list[int]]) -> np.ndarray:
    return np.asarray(value["index"], dtype=int).reshape(value["shape"], order="F")
