"""The planners by name: the built-in ones and any registered with
:func:`flipopt.planners.base.register_planner`. It lies above the planner modules, which it imports on the
first look-up (each imports its solver: CasADi, placo, Ruckig), so that ``import flipopt`` stays light."""

from __future__ import annotations

from flipopt.errors import UnknownNameError
from flipopt.planners.base import FlipPlanner, registered_planners


def _load_builtin_planners() -> None:
    """Import the built-in planners; each registers itself (its ``@register_planner``)."""
    from flipopt.planners import auto, drake_kto, ik_interp, optimization, ruckig_planner  # noqa: F401


def available_planners() -> list[str]:
    """Names of the registered planners."""
    _load_builtin_planners()
    return sorted(registered_planners())


def get_planner(name: str) -> type[FlipPlanner]:
    """The planner class registered as ``name``; an unknown name lists the available ones."""
    _load_builtin_planners()
    planners = registered_planners()
    if name not in planners:
        raise UnknownNameError("planner", name, sorted(planners))
    return planners[name]
