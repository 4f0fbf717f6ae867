"""The one exception hierarchy of flipopt.

Every failure the library reports derives from :class:`FlipoptError`; messages say what was asked,
what was wrong and what to change, and the planning errors carry the same facts as fields
(:class:`PlanningError`: a :class:`FailureKind`, the joint and quantity, the solver's raw and
normalised status; :class:`InfeasibleFlipError`: the rotation asked and the largest within the limits).
"""

from __future__ import annotations

import re
from enum import Enum
from typing import Any


class FlipoptError(Exception):
    """Root of every error flipopt raises."""

    def __reduce__(self) -> tuple[Any, ...]:  # keyword-only fields survive pickling (errors cross process pools)
        return _restore_error, (type(self), self.args, self.__dict__)


def _restore_error(cls: type[FlipoptError], args: tuple, state: dict) -> FlipoptError:
    error = cls.__new__(cls)
    Exception.__init__(error, *args)
    error.__dict__.update(state)
    return error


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


class StreamLimitError(TrajectoryLimitError):
    """A fixed-rate command stream goes beyond the robot's limits as a position-only driver sees it (its
    velocities and accelerations by finite differences of the streamed positions). Carries ``joint`` (its
    name), ``quantity`` (``position``, ``velocity`` or ``acceleration``), ``tick`` (0-based tick index),
    ``time_s`` (the tick's time [s]), ``value`` and ``limit`` (in ``unit``); ``column`` and ``row`` as a
    :class:`TrajectoryLimitError`'s (``q3``/``qd3``/``qdd3``, the tick)."""

    def __init__(self, message: str, *, joint: str, quantity: str, tick: int, time_s: float, value: float,
                 limit: float, unit: str, column: str):
        self.joint = joint
        self.quantity = quantity
        self.tick = tick
        self.time_s = time_s
        super().__init__(message, column=column, row=tick, value=value, limit=limit, unit=unit)


class InvalidSampleError(InvalidValueError, TrajectoryFormatError):
    """One sample of a trajectory is invalid (not finite, time not increasing, negative gripper gap,
    bad phase label). Carries ``column`` (e.g. ``"qd3"``) and ``row`` (0-based sample index)."""

    def __init__(self, message: str, *, column: str, row: int):
        self.column = column
        self.row = row
        super().__init__(message)


class ScenarioFileError(FlipoptError):
    """A scenario or problem file is unreadable or has a missing or bad field (the message names both)."""


class GraspError(FlipoptError):
    """The gripper cannot take the box as asked (too wide, too tall, no side to grip); says which and why."""


class FailureKind(Enum):
    """Why planning failed (:attr:`PlanningError.kind`)."""

    UNREACHABLE = "unreachable"
    """A pose the plan needs lies outside the robot's reach or joint limits."""
    INFEASIBLE_FLIP = "infeasible flip"
    """No release within the (scaled) limits lands the flip asked for."""
    SOLVER_FAILURE = "solver failure"
    """A solver (IPOPT, SNOPT, Ruckig, TOPP-RA) found no solution, or missed its target."""
    LIMIT_EXCEEDED = "limit exceeded"
    """A planner's motion leaves a joint limit that the planner itself does not enforce."""
    NO_CLEAR_PATH = "no clear path"
    """No path between two key configurations keeps the held box and the wrist off the table."""
    CONTRACT_VIOLATION = "contract violation"
    """The trajectory breaks the planner contract (:func:`flipopt.planners.base.verify_plan`)."""
    ALL_PLANNERS_FAILED = "all planners failed"
    """Every planner of a fallback failed (``auto``); the causes are in :attr:`PlanningError.causes`."""


class SolverStatus(Enum):
    """A solver's status normalised across solvers (:attr:`PlanningError.solver_status`)."""

    NONE = "none"
    """No solver status: the failure is not a solver's."""
    SOLVED = "solved"
    """The solver reported success; what it returned failed a later check."""
    INFEASIBLE = "infeasible"
    ITERATION_LIMIT = "iteration limit"
    NOT_CONVERGED = "not converged"
    """Stopped without a solution for another reason (e.g. IPOPT's restoration failed, IK's residual)."""
    NUMERICAL_ERROR = "numerical error"
    INVALID_INPUT = "invalid input"
    UNKNOWN = "unknown"
    """A raw status :func:`normalise_status` does not know."""


_STATUS_TABLE = {
    # IPOPT (CasADi's return_status)
    "solve_succeeded": SolverStatus.SOLVED, "solved_to_acceptable_level": SolverStatus.SOLVED,
    "infeasible_problem_detected": SolverStatus.INFEASIBLE,
    "maximum_iterations_exceeded": SolverStatus.ITERATION_LIMIT,
    "maximum_cputime_exceeded": SolverStatus.ITERATION_LIMIT,
    "maximum_walltime_exceeded": SolverStatus.ITERATION_LIMIT,
    "restoration_failed": SolverStatus.NOT_CONVERGED, "search_direction_becomes_too_small": SolverStatus.NOT_CONVERGED,
    "diverging_iterates": SolverStatus.NOT_CONVERGED,
    "invalid_number_detected": SolverStatus.NUMERICAL_ERROR, "error_in_step_computation": SolverStatus.NUMERICAL_ERROR,
    "not_enough_degrees_of_freedom": SolverStatus.INVALID_INPUT, "invalid_option": SolverStatus.INVALID_INPUT,
    # Ruckig (ruckig.Result names)
    "working": SolverStatus.SOLVED, "finished": SolverStatus.SOLVED,
    "errorinvalidinput": SolverStatus.INVALID_INPUT, "errorzerolimits": SolverStatus.INVALID_INPUT,
    "errortrajectoryduration": SolverStatus.INVALID_INPUT,
    "errorexecutiontimecalculation": SolverStatus.NUMERICAL_ERROR,
    "errorsynchronizationcalculation": SolverStatus.NUMERICAL_ERROR, "error": SolverStatus.NUMERICAL_ERROR,
    # TOPP-RA (ParameterizationReturnCode names)
    "ok": SolverStatus.SOLVED, "failuncontrollable": SolverStatus.INFEASIBLE,
    "errforwardpassfail": SolverStatus.INFEASIBLE, "errshortpath": SolverStatus.INVALID_INPUT,
    "errunknown": SolverStatus.UNKNOWN,
    # flipopt's own
    "": SolverStatus.NONE, "ik_not_converged": SolverStatus.NOT_CONVERGED, "release_missed": SolverStatus.SOLVED,
}


def _snopt_status(info: int) -> SolverStatus:
    # SNOPT's exit classes (user guide, section 8.6): 1-9 finished, 10s infeasible, 30s resource limits,
    # 40s numerical difficulties, 50s-60s user function errors, 90s input errors
    if 1 <= info <= 9:
        return SolverStatus.SOLVED
    if 10 <= info <= 19:
        return SolverStatus.INFEASIBLE
    if 30 <= info <= 39:
        return SolverStatus.ITERATION_LIMIT
    if 40 <= info <= 69:
        return SolverStatus.NUMERICAL_ERROR
    if 90 <= info <= 99:
        return SolverStatus.INVALID_INPUT
    return SolverStatus.UNKNOWN


def normalise_status(raw: str) -> SolverStatus:
    """The :class:`SolverStatus` of a raw status of IPOPT, SNOPT (``"SNOPT 32: ..."``), Ruckig, TOPP-RA or
    flipopt's own (``"ik_not_converged"``); :attr:`SolverStatus.UNKNOWN` for others."""
    snopt = re.match(r"SNOPT (\d+)", raw)
    if snopt:
        return _snopt_status(int(snopt.group(1)))
    return _STATUS_TABLE.get(raw.strip().lower(), SolverStatus.UNKNOWN)


class PlanningError(FlipoptError):
    """A planner failed; says why as data as well as in the message.

    Attributes:
        kind: the :class:`FailureKind`.
        status: the solver's raw status (e.g. IPOPT's ``Infeasible_Problem_Detected``; "" if none).
        solver_status: ``status`` normalised (:func:`normalise_status`).
        binding: the binding constraint or limit in words (e.g. ``iiwa_joint_2 velocity``, ``landing window``).
        joint: the joint concerned, where there is one (e.g. ``iiwa_joint_4``).
        quantity: the quantity concerned, where there is one (``position``, ``velocity``, ``acceleration``,
            ``reach``, ``landing tilt``, ...).
        value, limit: the quantity's value and the limit it breaks, in the quantity's SI unit, where known.
        causes: the errors behind this one (``auto``: each planner's failure, in the order tried).
    """

    def __init__(self, message: str, *, kind: FailureKind | str, status: str = "", binding: str = "",
                 joint: str | None = None, quantity: str | None = None, value: float | None = None,
                 limit: float | None = None, causes: tuple[PlanningError, ...] = ()):
        self.kind = FailureKind(kind)  # a FailureKind or its value, e.g. "solver failure"
        self.status = status
        self.solver_status = normalise_status(status)
        self.binding = binding
        self.joint = joint
        self.quantity = quantity
        self.value = value
        self.limit = limit
        self.causes = tuple(causes)
        super().__init__(message)


class UnreachableError(PlanningError):
    """A pose the plan needs lies outside the robot's reach or joint limits (kind
    :attr:`FailureKind.UNREACHABLE`; ``value``: the pose's distance from the base axis [m] where known)."""

    def __init__(self, message: str, *, status: str = "", binding: str = "", value: float | None = None,
                 limit: float | None = None):
        super().__init__(message, kind=FailureKind.UNREACHABLE, status=status, binding=binding, quantity="reach",
                         value=value, limit=limit)


class TargetOutOfReachError(PlanningError):
    """A flip to a place whose target cannot be reached (kind :attr:`FailureKind.UNREACHABLE`).

    Attributes:
        target_xy: the target asked for, world x, y [m].
        reason: what refuses it: ``"off the table"``, ``"on the robot"``, ``"the box's start pose"``,
            ``"beyond the throw's reach"`` or ``"joint 1's range"``.
        reachable_radius_m: (least, largest) distance from the base axis at which the box can come to
            rest standing [m], where known.
        reachable_azimuth_rad: (least, largest) azimuth about the base axis within joint 1's range [rad],
            where known.
        value, limit: the quantity that binds (``quantity``) and its bound, in SI units.
    """

    def __init__(self, message: str, *, target_xy: tuple[float, float], reason: str, quantity: str,
                 value: float | None = None, limit: float | None = None,
                 reachable_radius_m: tuple[float, float] | None = None,
                 reachable_azimuth_rad: tuple[float, float] | None = None):
        self.target_xy = (float(target_xy[0]), float(target_xy[1]))
        self.reason = reason
        self.reachable_radius_m = reachable_radius_m
        self.reachable_azimuth_rad = reachable_azimuth_rad
        super().__init__(message, kind=FailureKind.UNREACHABLE, binding=reason, quantity=quantity, value=value,
                         limit=limit)


class InfeasibleFlipError(PlanningError):
    """The flip asked for cannot be done within the limits (kind :attr:`FailureKind.INFEASIBLE_FLIP`).

    Attributes (None where the raise site does not know them):
        asked_rotation_rad: the in-air rotation the flip needs [rad].
        largest_rotation_rad: the largest in-air rotation within the limits [rad].
        velocity_margin: the fraction of the joint velocity limits planned for [-].
        binding_limits: the limits active at the largest rotation (e.g. ``("iiwa_joint_2 velocity",)``).
        largest_turn_rad: the largest turn to upright within reach (``--flip`` value) [rad].
        quantity, value, limit: default the in-air rotation (asked, largest); another where that binds,
            e.g. ``"spin"`` [rad/s] beyond ``max_spin`` or ``"fall height"`` [m] not positive.
    """

    def __init__(self, message: str, *, asked_rotation_rad: float | None = None,
                 largest_rotation_rad: float | None = None, velocity_margin: float | None = None,
                 binding_limits: tuple[str, ...] = (), largest_turn_rad: float | None = None, status: str = "",
                 quantity: str = "in-air rotation", value: float | None = None, limit: float | None = None):
        self.asked_rotation_rad = asked_rotation_rad
        self.largest_rotation_rad = largest_rotation_rad
        self.velocity_margin = velocity_margin
        self.binding_limits = tuple(binding_limits)
        self.largest_turn_rad = largest_turn_rad
        super().__init__(message, kind=FailureKind.INFEASIBLE_FLIP, status=status,
                         binding=", ".join(self.binding_limits), quantity=quantity,
                         value=asked_rotation_rad if value is None else value,
                         limit=largest_rotation_rad if limit is None else limit)


class PerceptionError(FlipoptError):
    """The camera's image does not show exactly one graspable box: none, several, partly out of view,
    too few points, or too large for the gripper; the message says what was seen and what to change."""


class StandingObjectError(PerceptionError):
    """The camera sees a cylinder standing on an end face: it is upright already, and there is nothing
    to flip.

    Attributes:
        x, y: its axis [m, world]; top_height: its top disc's height [m].
    """

    def __init__(self, x: float, y: float, top_height: float) -> None:
        self.x, self.y, self.top_height = x, y, top_height
        super().__init__(f"the object at ({x:.3f}, {y:.3f}) m stands on an end already (its top {top_height:.3f} m "
                         "up): there is nothing to flip; lay it on its side to flip it")


class TrackingError(FlipoptError):
    """The simulated arm could not follow the trajectory within the stated bound (the figure says how far).

    Attributes:
        quantity: ``"velocity"`` (a joint beyond its published velocity limit, as a fraction of it) or
            ``"tracking error"`` (the largest joint lag [rad]).
        value, bound: the figure and the bound it exceeded (same unit).
        time_s: the simulated time [s]; joint: the joint's name (``"velocity"`` only), else None.
    """

    def __init__(self, message: str, *, quantity: str, value: float, bound: float, time_s: float,
                 joint: str | None = None):
        self.quantity = quantity
        self.value = value
        self.bound = bound
        self.time_s = time_s
        self.joint = joint
        super().__init__(message)


class MissingExtraError(FlipoptError):
    """A feature needs an optional extra that is not installed; the message names the install command."""


class ResultsFileError(FlipoptError):
    """A benchmark results file is unreadable or malformed; the message names the file and line."""
