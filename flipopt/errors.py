"""The one exception hierarchy of flipopt.

Every failure the library reports derives from :class:`FlipoptError`; messages say what was asked,
what was wrong and what to change.
"""

from __future__ import annotations


class FlipoptError(Exception):
    """Root of every error flipopt raises."""


class InvalidValueError(FlipoptError, ValueError):
    """A value given to flipopt is out of its allowed range (the message names field and range)."""


class UnknownNameError(FlipoptError, KeyError):
    """A frame, joint, planner or other name does not exist; the message lists those that do."""

    def __init__(self, kind: str, name: str, available: list[str] | tuple[str, ...]):
        self.kind = kind
        self.name = name
        self.available = tuple(available)
        super().__init__(f"{kind} {name!r} does not exist; available: {', '.join(self.available)}")

    def __str__(self) -> str:  # KeyError would quote the whole message
        return self.args[0]


class RobotDescriptionError(FlipoptError):
    """A robot description (URDF or its limits file) is missing or inconsistent."""


class TrajectoryFormatError(FlipoptError):
    """A trajectory file or value is malformed; the message names the file, line, row or column."""


class ScenarioFileError(FlipoptError):
    """A scenario or problem file is unreadable or has a missing or bad field (the message names both)."""


class GraspError(FlipoptError):
    """The gripper cannot take the box as asked (too wide, too tall, no side to grip); says which and why."""


class InfeasibleFlipError(FlipoptError):
    """The flip asked for cannot be done within the limits; the message names the binding limits."""


class PlanningError(FlipoptError):
    """A planner failed; carries the solver status and the binding constraint or limit."""

    def __init__(self, message: str, *, status: str = "", binding: str = ""):
        self.status = status
        self.binding = binding
        super().__init__(message)


class UnreachableError(PlanningError):
    """A pose the plan needs lies outside the robot's reach or joint limits."""


class MissingExtraError(FlipoptError):
    """A feature needs an optional extra that is not installed; the message names the install command."""


class ResultsFileError(FlipoptError):
    """A benchmark results file is unreadable or malformed; the message names the file and line."""


# ----- added for issue #12 (bad inputs) -------------------------------------------------------------


class TrajectoryLimitError(FlipoptError):
    """A trajectory goes beyond the robot's limits; carries the first violation's ``column`` (``q3``,
    ``qd1``, ``qdd7``, ``gripper``), ``row`` (0-based sample index), ``value`` and ``limit`` (in ``unit``)."""

    def __init__(self, message: str, *, column: str, row: int, value: float, limit: float, unit: str):
        self.column = column
        self.row = row
        self.value = value
        self.limit = limit
        self.unit = unit
        super().__init__(message)
