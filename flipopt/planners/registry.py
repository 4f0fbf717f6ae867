"""The planners by name: the built-in ones and any registered with
:func:`flipopt.planners.base.register_planner`. It lies above the planner modules, which it imports (each
registers itself); ``import flipopt`` stays light because the package imports this module on first use."""

from __future__ import annotations

from flipopt.errors import UnknownNameError
from flipopt.planners import auto, drake_kto, ik_interp, optimization, ruckig_planner  # noqa: F401 (they register)
from flipopt.planners.base import FlipPlanner, registered_planners


def available_planners() -> list[str]:
    """Names of the registered planners."""
    return sorted(registered_planners())


def get_planner(name: str) -> type[FlipPlanner]:
    """The planner class registered as ``name``; an unknown name lists the available ones."""
    planners = registered_planners()
    if name not in planners:
        raise UnknownNameError("planner", name, sorted(planners))
    return planners[name]
