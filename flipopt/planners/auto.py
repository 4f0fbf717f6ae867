"""``auto``, the default: a fallback over planners, ``ik`` first, then ``ruckig``, then ``opt``: the order
of their measured simulated success (docs/simulation.md).

:class:`FallbackPlanner` plans no trajectory itself: it asks each planner of its order in turn. A plan
that passes the contract and survives the cell's errors (:data:`flipopt.tolerance.CELL_ERRORS`: the
release 5 ms early or late, the grasp 5 mm off centre, each alone, by the flight model) wins at once;
one that passes but does not is kept while the next planner tries, and if none survives them all, the
plan with the widest tolerances wins (the largest :func:`flipopt.tolerance.tolerance_ratio`). The
plan's diagnostics record which planner made it and why each other one was passed over. A flip
infeasible within the limits, or a pose out of reach, is refused at once (the others share the same
limits and key poses, so they cannot do better).
"""

from __future__ import annotations

from dataclasses import replace
from typing import TYPE_CHECKING

from flipopt.errors import (
    FailureKind,
    InfeasibleFlipError,
    InvalidValueError,
    PlanningError,
    TargetOutOfReachError,
    UnknownNameError,
    UnreachableError,
)

# the planners an order may name, each registered by its import (auto lies below flipopt.planners.registry)
from flipopt.planners import drake_kto, ik_interp, optimization, ruckig_planner  # noqa: F401
from flipopt.planners.base import FlipPlan, FlipPlanner, register_planner, registered_planners
from flipopt.problem import PlanRequest
from flipopt.robot.model import RobotModel
from flipopt.tolerance import predict_tolerance, survives, tolerance_ratio

if TYPE_CHECKING:
    from flipopt.release.targets import ReleaseTargets

FALLBACK_ORDER = ("ik", "ruckig", "opt")
"""The order ``auto`` tries. Simulated success with perception in the loop on the 200 random poses
(``flipopt bench --problems random200 --planners ik,ruckig,opt --sim``, docs/results/README.md): ``ik`` 196/200,
``ruckig`` 196/200, ``opt`` 198/200, within each other's 95 % intervals; ``ik`` plans in a tenth of
``opt``'s time (37 ms against 0.39 s, median) and its motions are 1.4x shorter than ``ruckig``'s, so it
goes first. All three plan every pose within the limits."""


@register_planner
class FallbackPlanner(FlipPlanner):
    """The first plan of the planners of ``order`` (default :data:`FALLBACK_ORDER`) that passes the contract.

    Raises (from :meth:`plan`):
        InfeasibleFlipError, UnreachableError: from the first planner, at once.
        PlanningError: kind :attr:`FailureKind.ALL_PLANNERS_FAILED` when every planner failed; ``causes``
            holds their errors in order, and ``status``, ``binding``, ``joint`` and ``quantity`` are the last one's.
    """

    name = "auto"

    def __init__(self, robot: RobotModel | None = None, releases: ReleaseTargets | None = None, *,
                 order: tuple[str, ...] = FALLBACK_ORDER):
        super().__init__(robot, releases)
        if not order:
            raise InvalidValueError("FallbackPlanner.order must name at least one planner")
        self.order = tuple(order)
        self._planners: dict[str, FlipPlanner] = {}
        self._planner(self.order[0])  # the first planner tried is built with this one (its models, its imports)

    @classmethod
    def check_available(cls) -> None:
        for name in FALLBACK_ORDER:
            _planner_class(name).check_available()

    def _planner(self, name: str) -> FlipPlanner:
        if name not in self._planners:
            self._planners[name] = _planner_class(name)(self.robot, self.releases)  # one release solve for all
        return self._planners[name]

    def plan(self, request: PlanRequest) -> FlipPlan:
        failures: list[tuple[str, PlanningError]] = []
        fragile: list[tuple[str, FlipPlan]] = []  # passed the contract, not the cell's errors
        for name in self.order:
            try:
                plan = self._planner(name).plan(request)
            except (InfeasibleFlipError, UnreachableError, TargetOutOfReachError):  # the request's, not a planner's
                raise
            except PlanningError as exc:
                failures.append((name, exc))
                continue
            if survives(self.robot, plan):
                return self._annotated(plan, name, failures, fragile, "")
            fragile.append((name, plan))
        if fragile:
            ratios = [tolerance_ratio(predict_tolerance(self.robot, plan)) for _, plan in fragile]
            k = max(range(len(fragile)), key=ratios.__getitem__)
            name, plan = fragile.pop(k)
            return self._annotated(plan, name, failures, fragile,
                                   f"; no plan survives the cell's errors, this one has the widest tolerances "
                                   f"({ratios[k]:.2f} of them)")
        last = failures[-1][1]
        raise PlanningError(
            "every planner failed: " + " | ".join(f"{n} failed: {e}" for n, e in failures),
            kind=FailureKind.ALL_PLANNERS_FAILED, status=last.status, binding=last.binding, joint=last.joint,
            quantity=last.quantity, value=last.value, limit=last.limit, causes=tuple(e for _, e in failures))

    @staticmethod
    def _annotated(plan: FlipPlan, name: str, failures: list[tuple[str, PlanningError]],
                   fragile: list[tuple[str, FlipPlan]], why: str) -> FlipPlan:
        notes = (f"auto: {name} produced this plan{why}",
                 *(f"{n} failed: {e}" for n, e in failures),
                 *(f"{n} passed the contract but not the cell's errors" for n, _ in fragile),
                 *plan.diagnostics.notes)
        return replace(plan, diagnostics=replace(plan.diagnostics, notes=notes))


def _planner_class(name: str) -> type[FlipPlanner]:
    """The registered planner ``name`` (the built-in ones are imported above); an unknown name lists them."""
    planners = registered_planners()
    if name not in planners:
        raise UnknownNameError("planner", name, sorted(planners))
    return planners[name]


__all__ = ["FALLBACK_ORDER", "FallbackPlanner"]
