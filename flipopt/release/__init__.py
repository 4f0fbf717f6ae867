"""Which release states land a flip: the one place that owns the launch condition, the release
programme and the envelope of the flips within the limits. Every planner and ``flipopt feasibility``
use it; :mod:`flipopt.physics` keeps the forward models (flight, landing) it is checked against.

Modules, imported one way:

* :mod:`~flipopt.release.condition`: the launch condition as CasADi constraints, on either landing end;
* :mod:`~flipopt.release.brake`: the motion after the release and the hand clear of the flying box, as
  constraints shared by the release programme and ``opt``;
* :mod:`~flipopt.release.programme`: the release-state programme (q, qd at release) and its targets;
* :mod:`~flipopt.release.envelope`: the largest in-air rotation per margin, refusals;
* :mod:`~flipopt.release.store`: release targets kept on disk between processes;
* :mod:`~flipopt.release.targets`: :class:`ReleaseTargets`, the releases of one robot's flip problems
  (:class:`flipopt.problem.FlipProblem`), solved in its base frame once and kept; the release for a
  request, turned towards the box; flip verdicts.
"""

from flipopt.release.condition import LANDING_ENDS, LaunchGeometry, add_launch_constraints
from flipopt.release.envelope import RotationLimit, envelope, explain_infeasible, largest_rotation, largest_turn
from flipopt.release.programme import ReleaseObjective, ReleaseProgramme, ReleaseTarget
from flipopt.release.targets import FlipVerdict, ReleaseTargets

__all__ = [
    "LANDING_ENDS", "LaunchGeometry", "add_launch_constraints", "FlipVerdict", "RotationLimit", "envelope",
    "explain_infeasible", "largest_rotation", "largest_turn", "ReleaseObjective", "ReleaseProgramme",
    "ReleaseTarget", "ReleaseTargets",
]
