"""``plan_flip``: the one call that plans a flip of a box lying on the table.

This module imports no solver: the planners (CasADi, placo, Ruckig, TOPP-RA) and the tolerances (SciPy)
are imported on the first plan, so that a fresh process can start reading what the planner will read
(:func:`read_ahead`) while it imports them. These are flipopt's only function-level imports of its own
modules, with the CLI's commands (:func:`flipopt.cli.parser.command`)."""

from __future__ import annotations

import functools
import sys
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from flipopt.box import Box, BoxPose
from flipopt.errors import InvalidValueError
from flipopt.objects import catalogue_box
from flipopt.physics import FlipSpec
from flipopt.planners.opt_key import read_ahead as read_programme_ahead
from flipopt.problem import PlanRequest
from flipopt.robot.model import DEFAULT_ROBOT, RobotDescription, RobotModel

if TYPE_CHECKING:
    from numpy.typing import ArrayLike

    from flipopt.physics.landing import FlipSpec
    from flipopt.planners.base import FlipPlan, FlipPlanner


@functools.lru_cache(maxsize=4)
def shared_robot(robot: str = DEFAULT_ROBOT) -> RobotModel:
    """This process's model of the robot ``robot`` (a name in ``robots/`` or a description's path), its base
    at the world's origin (built once)."""
    return RobotModel(RobotDescription.load(robot))


@functools.lru_cache(maxsize=16)
def shared_planner(name: str, robot: str = DEFAULT_ROBOT) -> FlipPlanner:
    """This process's planner called ``name`` for :func:`shared_robot` ``(robot)`` (built once: a planner
    keeps its releases and programmes)."""
    from flipopt.planners.registry import get_planner  # lazy: see read_ahead

    return get_planner(name)(shared_robot(robot))


def planner_of(planner: str | FlipPlanner, robot: str | Path | None = None) -> FlipPlanner:
    """``planner`` itself, or the shared planner (:func:`shared_planner`) of that name for ``robot``
    (default flipopt's iiwa 14); a planner object with another ``robot`` named is refused."""
    if isinstance(planner, str):
        return shared_planner(planner, DEFAULT_ROBOT if robot is None else str(robot))
    if robot is not None and planner.robot.description != RobotDescription.load(robot):
        raise InvalidValueError(f"planner {planner.name!r} plans for robot {planner.robot.name!r}, not {str(robot)!r}: "
                                "pass a planner's name with robot=, or a planner object alone")
    return planner


def flip_request(box_pose: BoxPose | tuple[float, float, float], *, box: Box | str | None = None,
                 flip: FlipSpec | str | float | None = None, start: ArrayLike | None = None,
                 table_height: float = 0.0, land_at: tuple[float, float] | None = None) -> PlanRequest:
    """The :class:`flipopt.planners.base.PlanRequest` :func:`plan_flip` plans (its arguments, as there)."""
    if not isinstance(box_pose, BoxPose):
        box_pose = BoxPose(*box_pose)
    if isinstance(box, str):
        box = catalogue_box(box)
    spec = FlipSpec() if flip is None else flip if isinstance(flip, FlipSpec) else FlipSpec(flip)
    return PlanRequest(box=box or Box(), box_pose=box_pose, flip=spec,
                       start=None if start is None else np.array(start, dtype=float), table_height=table_height,
                       land_at=land_at)


def read_ahead(planner: str, request: PlanRequest) -> None:
    """Start reading, in the background, what planner ``planner`` will read from disk for ``request``, so
    that the read overlaps the imports that building the planner costs (``opt``: its stored programme,
    :func:`flipopt.planners.opt_key.read_ahead`; the other planners read nothing large). By name, not by
    asking the planner: importing the planner's module is the work the read is to overlap, so once it is
    imported (a later plan in the process) there is nothing to read ahead of."""
    if planner == "opt" and "flipopt.planners.optimization" not in sys.modules:
        read_programme_ahead(request)


def plan_flip(box_pose: BoxPose | tuple[float, float, float], *, box: Box | str | None = None,
              planner: str | FlipPlanner = "auto", flip: FlipSpec | str | float | None = None,
              start: ArrayLike | None = None, table_height: float = 0.0, tolerance: bool = False,
              land_at: tuple[float, float] | None = None, robot: str | Path | None = None) -> FlipPlan:
    """Plan a flip of ``box`` resting at ``box_pose`` (x, y [m], yaw [rad], world frame).

    Args:
        box_pose: a :class:`BoxPose` or a tuple (x, y, yaw).
        box: the object: a :class:`Box` (a box, or a cylinder from :meth:`Box.cylinder`), or a catalogue
            object's name (``"ycb-sugar-box"``, ``"ycb-tomato-soup-can"``, :mod:`flipopt.objects`); default
            the 0.20 x 0.05 x 0.08 m, 0.2 kg box.
        planner: ``auto`` (default), ``opt``, ``ik``, ``ruckig``, or ``drake-kto`` with the drake extra
            (see ``available_planners()``): this process's shared planner of that name, for flipopt's iiwa 14
            at the world's origin; or a planner object (``get_planner("ik")(robot)``), for another robot or
            a robot whose base stands elsewhere (it keeps its releases and programmes for later plans).
        flip: a :class:`flipopt.physics.FlipSpec`, or ``"quarter"``, ``"half"``, ``"three-quarter"``, or a
            rotation to upright [rad]; default the quarter turn (the one that fits the iiwa's limits).
        start: the arm's start configuration (7,) [rad], at rest; default the home posture.
        table_height: the table plane's height [m].
        tolerance: also predict the release errors the flip survives (``plan.predicted_landing.tolerance``,
            :mod:`flipopt.tolerance`; 0.2-0.4 s more, not counted in the planning time).
        land_at: a flip to a place: where the box's centre must come to rest standing, world (x, y) [m]
            (``plan.predicted_landing.rest_xy`` says where it will; :mod:`flipopt.placement`).
        robot: the robot a planner named by ``planner`` plans for: a description's name in ``robots/``
            (``"iiwa14_wsg50"``, the default; ``"panda"``) or the path of a ``robot.toml`` (docs/robots.md),
            its base at the world's origin.

    Returns:
        a :class:`flipopt.planners.base.FlipPlan`: trajectory, release state, predicted landing,
        diagnostics, and ``write(path)`` (flip.csv and flip.json).

    Raises:
        UnreachableError, GraspError, InfeasibleFlipError, PlanningError: with what failed and why;
        TargetOutOfReachError: ``land_at`` off the table, on the robot, inside the start pose or beyond
            reach (with the reachable region).
    """
    request = flip_request(box_pose, box=box, flip=flip, start=start, table_height=table_height, land_at=land_at)
    if isinstance(planner, str) and robot is None:
        read_ahead(planner, request)
    chosen = planner_of(planner, robot)
    plan = chosen.plan(request)
    if tolerance:
        from flipopt.tolerance import with_tolerance  # lazy: see read_ahead (it imports SciPy)

        plan = with_tolerance(chosen.robot, plan)
    return plan
