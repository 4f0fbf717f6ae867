"""``auto``, the default: ``ik`` first, then ``ruckig``, then ``opt``: the order of their measured
simulated success (docs/simulation.md).

The first planner whose plan passes the contract wins; the plan's diagnostics record which one and
why each earlier one failed. A flip infeasible within the limits is refused at once (the others
share the same limits, so they cannot do better).
"""

from __future__ import annotations

from dataclasses import replace

from flipopt.errors import FailureKind, InfeasibleFlipError, PlanningError, UnreachableError
from flipopt.grasp import Grasp
from flipopt.planners.base import FlipPlan, Planner, PlanRequest, TrajectoryResult, get_planner, register_planner

FALLBACK_ORDER = ("ik", "ruckig", "opt")
"""The order ``auto`` tries, by simulated success with perception in the loop on the 200 random poses
(``flipopt bench --problems random200 --planners ik,ruckig,opt --sim``, docs/results.md): ``ik``
200/200, ``ruckig`` 193/200, ``opt`` 182/200; ``ik`` is also the fastest to plan after ``ruckig``.
All three plan every pose within the limits."""


@register_planner
class AutoPlanner(Planner):
    """Tries the planners of :data:`FALLBACK_ORDER` in turn."""

    name = "auto"

    def __init__(self, robot=None, order: tuple[str, ...] = FALLBACK_ORDER):
        super().__init__(robot)
        self.order = order
        self._planners: dict[str, Planner] = {}

    def _planner(self, name: str) -> Planner:
        if name not in self._planners:
            self._planners[name] = get_planner(name)(self.robot)
        return self._planners[name]

    def plan_trajectory(self, request: PlanRequest, grasp: Grasp) -> TrajectoryResult:
        raise PlanningError("auto plans through plan(), trying each planner's full contract in turn",
                            kind=FailureKind.CONTRACT_VIOLATION)

    def plan(self, request: PlanRequest) -> FlipPlan:
        failures: list[str] = []
        last: PlanningError | None = None
        for name in self.order:
            try:
                plan = self._planner(name).plan(request)
            except (InfeasibleFlipError, UnreachableError):
                raise
            except PlanningError as exc:
                failures.append(f"{name} failed: {exc}")
                last = exc
                continue
            notes = (f"auto: {name} produced this plan", *failures, *plan.diagnostics.notes)
            return replace(plan, diagnostics=replace(plan.diagnostics, notes=notes))
        raise PlanningError("every planner failed: " + " | ".join(failures),
                            kind=FailureKind.ALL_PLANNERS_FAILED, status=last.status if last else "",
                            binding=last.binding if last else "")
