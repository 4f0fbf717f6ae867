"""What names one of ``opt``'s programmes in its store, and reading one ahead of the planner.

``opt``'s programme (:class:`flipopt.planners.optimization.FlipProgramme`) is built once per robot, box,
flip and margins and kept on disk as CasADi functions (:mod:`flipopt.planners.nlp_functions`), under the
key :func:`store_key` makes of everything it is built from: the source that builds it, the flip problem
(:class:`flipopt.problem.FlipProblem`: the robot's files, limits and base pose, the box, the flip, the
margins), the grasp dwell and the Hessian it hands IPOPT (:data:`EXACT_HESSIAN`).

This module needs neither SciPy nor CasADi's symbolics (NumPy, and Pinocchio for the robot's limits and
gripper), so a fresh process can start reading its programme (:func:`read_ahead`, on a second thread:
CasADi releases the GIL while it deserialises) before it imports the planner, which takes about 0.55 s
(SciPy about 0.35 s of it); the planner then finds the programme read (docs/planners.md, "The first plan
in a process"). :func:`flipopt.plan_flip`, ``flipopt flip``, ``flipopt demo`` and the benchmark's
first-plan process do this for ``opt`` (:func:`flipopt.planning.read_ahead`).
"""

from __future__ import annotations

import hashlib
import json
from typing import TYPE_CHECKING

from flipopt.errors import FlipoptError
from flipopt.grasp import plan_grasp
from flipopt.planners import nlp_functions
from flipopt.problem import FlipProblem
from flipopt.robot.model import RobotModel
from flipopt.runtime.disk_cache import source_fingerprint

if TYPE_CHECKING:
    from flipopt.problem import PlanRequest

EXACT_HESSIAN = False
"""Whether IPOPT's Hessian of the Lagrangian includes the curvature of the :data:`FLAT_CLEARANCES`. Their
rows made 80 % of the exact Hessian's instructions (750 000 of 950 000) and most are inactive, so by
default their multipliers enter every other derivative but not the Hessian: the same optima, about 1.5x
less time per solve (docs/notebook/performance.md, "How fast `opt` plans"). True: the exact Hessian. A solve without
that curvature that fails is tried again with the exact Hessian
(:data:`flipopt.planners.optimization.PARTIAL_HESSIAN_MAX_ITERATIONS`). Part of the store's key."""

FLAT_CLEARANCES = ("palm", "late flight", "fingers")
"""The clearance constraints (:data:`flipopt.release.brake.CLEARANCES`) whose curvature IPOPT's Hessian
leaves out unless :data:`EXACT_HESSIAN`: the hand's clearance from the flying box along the brake. Not
the table's (its lowest corner is a smoothed absolute value, sharply curved where a box face turns
level) nor the fall column's: without either, a box heavy at (-20, 0, -10) mm planned at (0.6, 0.1, 0.3)
did not solve in 300 iterations (the exact Hessian: 56; with both kept: 144)."""

STORE_FORMAT = 2
"""Version of the stored programmes' key (:func:`store_key`; 2: keyed by the flip problem, base pose
included)."""

BUILD_SOURCE = ("planners/optimization.py", "planners/opt_key.py", "planners/nlp_functions.py", "release",
                "physics", "robot", "box.py", "grasp.py", "problem.py")
"""The source that builds ``opt``'s programme (its files' contents enter the store's key): the box's and the
gripper's geometry among them (the table and finger clearances)."""


def store_key(problem: FlipProblem, dwell: float, land_at: bool) -> str:
    """The hash naming a programme's entry in the store (hex): the source that builds it
    (:data:`BUILD_SOURCE`), the CasADi and NumPy versions, the flip problem's key inputs
    (:meth:`flipopt.problem.FlipProblem.key_inputs`: the robot's files, limits and base pose among them, the
    world frame the programme is posed in) less the grasp frame, which is one of the programme's
    parameters, and the programme's own options: the grasp dwell [s], whether it has a target, and the
    Hessian it hands IPOPT."""
    inputs = problem.key_inputs()
    del inputs["T_link7_box"]  # a parameter of the programme (FlipSolver.set_problem), not built in
    inputs.update({
        "code": source_fingerprint(f"opt-programmes {STORE_FORMAT} {nlp_functions.FORMAT_VERSION}", BUILD_SOURCE),
        "dwell": float(dwell), "land_at": bool(land_at), "exact_hessian": EXACT_HESSIAN, "flat": list(FLAT_CLEARANCES),
    })
    return hashlib.sha256(json.dumps(inputs, sort_keys=True).encode()).hexdigest()


def request_key(problem: FlipProblem, request: PlanRequest) -> str:
    """:func:`store_key` of the programme ``opt`` solves ``request``'s ``problem`` with."""
    return store_key(problem, request.grasp_dwell_s, request.land_at is not None)


def read_ahead(request: PlanRequest, robot: RobotModel | None = None) -> bool:
    """Start reading, on a background thread, the stored programme ``opt`` will solve ``request`` with
    (``robot``: default flipopt's iiwa 14); the planner's first plan then waits for that read instead of
    making its own (:func:`flipopt.planners.nlp_functions.read_ahead`). Returns whether a read started:
    not when the programme is not stored (the planner builds it), the store is off, it was read in this
    process already, or the box cannot be grasped there (the plan says why)."""
    robot = RobotModel() if robot is None else robot
    try:
        grasp = plan_grasp(request.box, request.box_pose, robot, table_height=request.table_height)
    except FlipoptError:
        return False
    return nlp_functions.read_ahead(request_key(FlipProblem.of(robot, request, grasp), request))
