"""What to plan, as values: :class:`PlanRequest` (a box lying at a pose, the flip, the start, the margins)
and :class:`FlipProblem`, what every release, envelope and programme computed for a flip depends on.

A :class:`FlipProblem` is the flip of one box, held in one grasp frame, by one robot standing at one
place, wherever on the table the box lies: the robot's identity (:class:`RobotIdentity`: its
description's files, its limits, its base pose), the box, the flip, the grasp frame and spin axis, the
table's height and the margins of the limits planned for. It is frozen and hashable, and
:meth:`FlipProblem.key` names it: every in-process cache and every on-disk store of flipopt keys its
entries by it (a store adds only what names its own artefact: its code's fingerprint and its options).
A result computed for one robot, base or box can so never be handed to another.

Frames: the world is z up. A release is solved in the robot's base frame
(:meth:`FlipProblem.in_base_frame`: the base at the origin, the table's height taken from the base), so
one solve serves a robot wherever it stands on the floor and however it is turned about z; the release
is then carried into the world by the base pose (:meth:`flipopt.release.programme.ReleaseTarget.in_world`).
"""

from __future__ import annotations

import hashlib
import json
import math
from dataclasses import dataclass, field, replace
from typing import TYPE_CHECKING

import numpy as np

from flipopt.box import Box, BoxPose
from flipopt.errors import InvalidValueError
from flipopt.physics import FlipSpec
from flipopt.placement import as_target
from flipopt.runtime.disk_cache import box_inputs, files_fingerprint

if TYPE_CHECKING:
    from flipopt.grasp import Grasp
    from flipopt.physics.landing import FlipSpec
    from flipopt.robot.model import RobotModel

__all__ = ["ACCELERATION_MARGIN", "BASE_TILT_TOLERANCE", "VELOCITY_MARGIN", "FlipProblem", "PlanRequest",
           "RobotIdentity", "matrix_key"]

KEY_DIGITS = 12
"""Transforms enter a problem rounded to this many decimals (a round-off apart is the same problem)."""

VELOCITY_MARGIN = 0.9
"""Default fraction of the published velocity limits flipopt plans for (room for a controller) [-]."""

ACCELERATION_MARGIN = 0.9
"""Default fraction of the acceleration limits flipopt plans for [-]."""

BASE_TILT_TOLERANCE = 1e-9
"""How far the base's z axis may lean from the world's [-] (``1 - R_zz``): flipopt plans for a base
standing upright, turned about z only (gravity along the base's -z)."""


def matrix_key(T: np.ndarray) -> tuple[float, ...]:
    """A 4x4 transform as 16 floats, row by row, rounded to :data:`KEY_DIGITS` (hashable)."""
    return tuple(round(float(v), KEY_DIGITS) for v in np.asarray(T, dtype=float).reshape(16))


def _quarter_flip() -> FlipSpec:
    return FlipSpec("quarter")


@dataclass(frozen=True, eq=False)
class PlanRequest:
    """What to plan.

    Attributes:
        box: the box.
        box_pose: where it rests on the table (world x, y [m], yaw [rad]).
        flip: the flip asked for (:class:`flipopt.physics.FlipSpec`); None: ``FlipSpec()``, the quarter turn.
        start: the arm's start configuration (7,) [rad], at rest; None: the robot's home (:meth:`start_of`).
        table_height: the table plane's height [m].
        velocity_margin, acceleration_margin: fractions in (0, 1] of the robot's limits planned for.
        grasp_dwell_s: time the arm stays still at the pick while the fingers close [s].
        land_at: a flip to a place: where the box's centre must come to rest standing, world x, y [m]
            (:mod:`flipopt.placement`); None: wherever the flip's best release puts it.
    """

    box: Box
    box_pose: BoxPose
    flip: FlipSpec = field(default_factory=_quarter_flip)  # None is taken too: the quarter turn
    start: np.ndarray | None = None
    table_height: float = 0.0
    velocity_margin: float = VELOCITY_MARGIN
    acceleration_margin: float = ACCELERATION_MARGIN
    grasp_dwell_s: float = 0.3
    land_at: tuple[float, float] | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "land_at", as_target(self.land_at))

        flip = FlipSpec() if self.flip is None else self.flip
        if not isinstance(flip, FlipSpec):
            raise InvalidValueError(f"PlanRequest.flip must be a FlipSpec or None, got {self.flip!r}")
        object.__setattr__(self, "flip", flip)
        if self.start is not None:
            start = np.array(self.start, dtype=float).reshape(-1)
            if start.shape != (7,) or not np.all(np.isfinite(start)):
                raise InvalidValueError(f"PlanRequest.start must be 7 finite joint angles [rad], got {self.start!r}")
            start.setflags(write=False)
            object.__setattr__(self, "start", start)
        for name in ("velocity_margin", "acceleration_margin"):
            value = getattr(self, name)
            if not 0 < value <= 1:
                raise InvalidValueError(f"PlanRequest.{name} must lie in (0, 1], got {value}")
        if not self.grasp_dwell_s > 0:
            raise InvalidValueError(f"PlanRequest.grasp_dwell_s must be positive [s], got {self.grasp_dwell_s}")

    def start_of(self, robot: RobotModel) -> np.ndarray:
        """The start configuration (7,) [rad] on ``robot``: :attr:`start`, or the robot's home."""
        return np.array(robot.description.home_q) if self.start is None else self.start


def _signless(values: tuple[float, ...]) -> list[float]:
    """``values`` with -0.0 written as 0.0: equal transforms name the same entry (a rotation's zeros come
    out of a product as either sign, and JSON keeps the sign)."""
    return [v + 0.0 for v in values]


@dataclass(frozen=True)
class RobotIdentity:
    """What a result computed for a robot depends on, and nothing else.

    Attributes:
        name: the description's name (``robots/<name>/``).
        files_sha256: hash of the description's files (URDF and limits), hex.
        limits: lower, upper [rad], velocity [rad/s], acceleration [rad/s^2] and jerk [rad/s^3] limits of
            the arm's joints, each a tuple in chain order.
        T_world_base: the base's pose in the world, 16 floats row by row [m] (:func:`matrix_key`).
        joints: the arm's joint names in chain order (what exported files name; not part of the key or of
            equality: the files' hash holds them).
    """

    name: str
    files_sha256: str
    limits: tuple[tuple[float, ...], ...]
    T_world_base: tuple[float, ...]
    joints: tuple[str, ...] = field(default=(), compare=False)

    @classmethod
    def of(cls, robot: RobotModel) -> RobotIdentity:
        """The identity of ``robot`` as it stands (its base pose included)."""
        description, lim = robot.description, robot.limits
        return cls(
            name=description.name,
            files_sha256=files_fingerprint(str(description.urdf_source), str(description.toml_path)),
            limits=tuple(tuple(float(v) for v in np.asarray(getattr(lim, n), dtype=float))
                         for n in ("lower", "upper", "velocity", "acceleration", "jerk")),
            T_world_base=matrix_key(robot.T_world_base), joints=tuple(lim.names))

    @property
    def base_pose(self) -> np.ndarray:
        """T_world_base (4x4) [m]."""
        return np.array(self.T_world_base).reshape(4, 4)

    @property
    def base_at_origin(self) -> bool:
        """Whether the base stands at the world's origin, unturned."""
        return self.T_world_base == matrix_key(np.eye(4))


@dataclass(frozen=True)
class FlipProblem:
    """The flip of one box with one grasp by one robot, wherever the box lies (see the module's docstring).

    Attributes:
        robot: who flips (:class:`RobotIdentity`: files, limits, base pose).
        box: the object; flip: the flip asked for (:class:`flipopt.physics.FlipSpec`).
        T_link7_box: the box in the link-7 frame while held, 16 floats row by row [m] (:func:`matrix_key`).
        spin_axis: the box axis the fingers close across (0 x, 1 y): the flip's spin axis.
        table_height: the table plane's height in the world [m].
        velocity_margin, acceleration_margin: fractions in (0, 1] of the limits planned for [-].
    """

    robot: RobotIdentity
    box: Box
    flip: FlipSpec
    T_link7_box: tuple[float, ...]
    spin_axis: int
    table_height: float = 0.0
    velocity_margin: float = VELOCITY_MARGIN
    acceleration_margin: float = ACCELERATION_MARGIN

    def __post_init__(self) -> None:
        if len(self.T_link7_box) != 16:
            raise InvalidValueError(f"FlipProblem.T_link7_box must be 16 floats (a 4x4 transform), got "
                                    f"{len(self.T_link7_box)}")
        if self.spin_axis not in (0, 1, 2):
            raise InvalidValueError(f"FlipProblem.spin_axis must be a box axis 0, 1 or 2, got {self.spin_axis!r}")
        if not math.isfinite(self.table_height):
            raise InvalidValueError(f"FlipProblem.table_height must be finite [m], got {self.table_height!r}")
        for name in ("velocity_margin", "acceleration_margin"):
            value = getattr(self, name)
            if not 0.0 < value <= 1.0:
                raise InvalidValueError(f"FlipProblem.{name} must lie in (0, 1], got {value!r}")

    @classmethod
    def of(cls, robot: RobotModel, request: PlanRequest, grasp: Grasp, identity: RobotIdentity | None = None
           ) -> FlipProblem:
        """The problem of ``request`` planned with ``grasp`` by ``robot`` (``identity``: the robot's, where
        the caller holds it already)."""
        return cls.of_grasp(RobotIdentity.of(robot) if identity is None else identity, grasp, request.flip,
                            velocity_margin=request.velocity_margin, acceleration_margin=request.acceleration_margin)

    @classmethod
    def of_grasp(cls, robot: RobotIdentity, grasp: Grasp, flip: FlipSpec, *, velocity_margin: float = VELOCITY_MARGIN,
                 acceleration_margin: float = ACCELERATION_MARGIN) -> FlipProblem:
        """The problem of flipping ``grasp``'s box (on its table) by ``flip`` with that grasp."""
        return cls(robot=robot, box=grasp.box, flip=flip, T_link7_box=matrix_key(grasp.T_link7_box),
                   spin_axis=int(grasp.grip_axis), table_height=float(grasp.table_height),
                   velocity_margin=float(velocity_margin), acceleration_margin=float(acceleration_margin))

    @property
    def grasp_frame(self) -> np.ndarray:
        """T_link7_box (4x4) [m]."""
        return np.array(self.T_link7_box).reshape(4, 4)

    def with_flip(self, flip: FlipSpec) -> FlipProblem:
        """The same problem with another flip."""
        return replace(self, flip=flip)

    def with_margins(self, velocity_margin: float, acceleration_margin: float) -> FlipProblem:
        """The same problem planned at other fractions of the limits."""
        return replace(self, velocity_margin=float(velocity_margin), acceleration_margin=float(acceleration_margin))

    def in_base_frame(self) -> FlipProblem:
        """The same problem seen from the robot's base: the base at the origin, unturned, and the table's
        height measured from the base. Its solutions hold for the robot wherever it stands and however
        it is turned about z (carried back by :attr:`RobotIdentity.base_pose`).

        Raises:
            InvalidValueError: the base leans (its z axis is not the world's): gravity would not act along
                the base's -z.
        """
        T = self.robot.base_pose
        if 1.0 - T[2, 2] > BASE_TILT_TOLERANCE:
            raise InvalidValueError(
                f"the robot's base leans {math.degrees(math.acos(min(1.0, T[2, 2]))):.3g} deg from upright: "
                "flipopt plans for a base standing upright and turned about z only; give a T_world_base whose "
                "rotation is about z")
        if self.robot.base_at_origin:
            return self
        robot = replace(self.robot, T_world_base=matrix_key(np.eye(4)))
        return replace(self, robot=robot, table_height=round(self.table_height - float(T[2, 3]), KEY_DIGITS))

    def key(self) -> str:
        """The hash that names this problem in every cache and store (hex): every field, exactly."""
        return hashlib.sha256(json.dumps(self.key_inputs(), sort_keys=True).encode()).hexdigest()

    def key_inputs(self) -> dict[str, object]:
        """What :meth:`key` hashes, as JSON-ready values (a store adds its own inputs beside them)."""
        turn = self.flip.turn
        return {
            "robot": {"name": self.robot.name, "files": self.robot.files_sha256,
                      "limits": [list(row) for row in self.robot.limits], "base": _signless(self.robot.T_world_base)},
            "box": box_inputs(self.box),
            "turn": turn if isinstance(turn, str) else float(turn),
            "aim": None if self.flip.aim is None else float(self.flip.aim),
            "T_link7_box": _signless(self.T_link7_box),
            "spin_axis": int(self.spin_axis),
            "table_height": float(self.table_height),
            "margins": [float(self.velocity_margin), float(self.acceleration_margin)],
        }
