"""flipopt: plan, check, simulate and export box flips for 7-DoF arms with a parallel gripper.

The public names below are imported lazily: ``import flipopt`` loads no Pinocchio, CasADi, SciPy or
PyBullet; the first use of a name imports the module that defines it.
"""

from __future__ import annotations

import importlib
from typing import Any

__version__ = "0.1.0"

_PUBLIC = {
    # planning
    "plan_flip": "flipopt.planning",
    "available_planners": "flipopt.planners.registry",
    "get_planner": "flipopt.planners.registry",
    "PlanRequest": "flipopt.problem",
    "FlipProblem": "flipopt.problem",
    "FlipPlan": "flipopt.planners.base",
    "ReleaseTargets": "flipopt.release.targets",
    # values
    "Box": "flipopt.box",
    "BoxPose": "flipopt.box",
    "Scenario": "flipopt.scenario",
    "load_scenario": "flipopt.scenario",
    "FlipSpec": "flipopt.physics",
    "BoxState": "flipopt.physics",
    "JointLimits": "flipopt.robot.limits",
    # robot
    "RobotModel": "flipopt.robot.model",
    "RobotDescription": "flipopt.robot.model",
    "SymbolicKinematics": "flipopt.robot.symbolic",
    # physics
    "simulate_flight": "flipopt.physics",
    "evaluate_landing": "flipopt.physics",
    "solve_release": "flipopt.physics",
    "best_release": "flipopt.physics",
    "sensitivity": "flipopt.physics",
    # trajectories and files
    "Trajectory": "flipopt.trajectory",
    "FlipRecord": "flipopt.records",
    "read_flip": "flipopt.io.flipfile",
    "write_flip": "flipopt.io.flipfile",
    "export_flip": "flipopt.cli.export",
    "command_stream": "flipopt.io.streams",
    "CommandStream": "flipopt.io.streams",
    # errors
    "FlipoptError": "flipopt.errors",
    "InvalidValueError": "flipopt.errors",
    "UnknownNameError": "flipopt.errors",
    "RobotDescriptionError": "flipopt.errors",
    "TrajectoryFormatError": "flipopt.errors",
    "ScenarioFileError": "flipopt.errors",
    "InfeasibleFlipError": "flipopt.errors",
    "PlanningError": "flipopt.errors",
    "UnreachableError": "flipopt.errors",
    "GraspError": "flipopt.errors",
    "PerceptionError": "flipopt.errors",
    "StandingObjectError": "flipopt.errors",
    "TrackingError": "flipopt.errors",
    "StreamLimitError": "flipopt.errors",
    "FailureKind": "flipopt.errors",
    "SolverStatus": "flipopt.errors",
}

__all__ = sorted(_PUBLIC)


def __getattr__(name: str) -> Any:
    if name in _PUBLIC:
        value = getattr(importlib.import_module(_PUBLIC[name]), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'flipopt' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_PUBLIC))
