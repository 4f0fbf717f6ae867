"""Deferred imports: a library that imports another it does not need on flipopt's path gets a stand-in
that imports the real module on first use.

TOPP-RA 0.6.10 imports ``matplotlib.pyplot`` at module level (``toppra/algorithm/algorithm.py``, and
``toppra/parametrizer.py``) for its plotting helpers, which flipopt never calls; importing it costs
0.3-0.45 s of a fresh process's first plan (docs/planners.md, "The first plan in a process"). After
:func:`defer_import`, an ``import matplotlib.pyplot`` binds a :class:`DeferredModule` instead; the first
attribute read on it imports the real module and forwards to it from then on, so a plot made through it
later (flipopt's benchmark plots, a user's) works as before. Modules already imported are left alone.
"""

from __future__ import annotations

import importlib
import sys
import types
from typing import Any


class DeferredModule(types.ModuleType):
    """Stands in for module ``name`` in ``sys.modules`` until an attribute of it is read; then it imports
    the real module (leaving ``sys.modules`` to it) and forwards every attribute read to it."""

    def __init__(self, name: str, children: dict[str, DeferredModule] | None = None):
        super().__init__(name, f"deferred import of {name} (flipopt.runtime.deferred)")
        self.__dict__["_flipopt_real"] = None
        self.__dict__.update(children or {})  # ``import a.b as c`` reads a.b: keep that a stand-in too

    def _real(self) -> types.ModuleType:
        real = self.__dict__["_flipopt_real"]
        if real is None:
            for name in [n for n, m in sys.modules.items() if isinstance(m, DeferredModule)
                         and (n == self.__name__ or self.__name__.startswith(n + "."))]:
                del sys.modules[name]  # the real module and its parents import as usual
            real = importlib.import_module(self.__name__)
            self.__dict__["_flipopt_real"] = real
        return real

    def __getattr__(self, attr: str) -> Any:  # only for names not set on the stand-in itself (``__path__``...)
        return getattr(self._real(), attr)


def defer_import(name: str) -> None:
    """From now on, ``import name`` (a dotted name, e.g. ``"matplotlib.pyplot"``) and the imports of its
    parent packages bind :class:`DeferredModule` stand-ins, unless the module is imported already."""
    parts = name.split(".")
    child: DeferredModule | None = None
    for depth in range(len(parts), 0, -1):
        prefix = ".".join(parts[:depth])
        if prefix in sys.modules:
            return
        module = DeferredModule(prefix, {} if child is None else {parts[depth]: child})
        sys.modules[prefix] = module
        child = module
