"""Joint limits of the arm: position and velocity from the URDF, acceleration and jerk from the
robot description's ``robot.toml`` (``[joints.<name>]``; KUKA publishes no acceleration limits: see the
robot's README).
"""

from __future__ import annotations

import math
import tomllib
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike

from flipopt.errors import InvalidValueError, RobotDescriptionError
from flipopt.validation import finite_array


@dataclass(frozen=True, eq=False)
class JointLimits:
    """Limits of the arm's joints, one entry a joint in chain order.

    Attributes:
        names: joint names.
        lower, upper: position limits [rad].
        velocity: |qd| limits [rad/s].
        acceleration: |qdd| limits [rad/s^2].
        jerk: |qddd| limits [rad/s^3].
        effort: torque limits [N m]; empty or None: none (infinite).
    """

    names: tuple[str, ...]
    lower: np.ndarray
    upper: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray
    jerk: np.ndarray
    effort: np.ndarray = field(default_factory=lambda: np.empty(0))  # empty (or None): no torque limits

    def __post_init__(self) -> None:
        n = len(self.names)
        object.__setattr__(self, "names", tuple(self.names))
        if self.effort is None or np.size(self.effort) == 0:
            object.__setattr__(self, "effort", np.full(n, np.inf))
        for name in ("lower", "upper", "velocity", "acceleration", "jerk"):
            object.__setattr__(self, name, finite_array(np.ravel(getattr(self, name)), f"JointLimits.{name}", (n,)))
        effort = np.array(self.effort, dtype=float).reshape(-1)
        effort.setflags(write=False)
        object.__setattr__(self, "effort", effort)
        if np.any(self.lower >= self.upper):
            raise InvalidValueError(f"JointLimits: lower must be below upper, got {self.lower} and {self.upper}")
        for name in ("velocity", "acceleration", "jerk"):
            if np.any(getattr(self, name) <= 0):
                raise InvalidValueError(f"JointLimits.{name} must be positive, got {getattr(self, name)}")

    @property
    def dof(self) -> int:
        """Number of joints."""
        return len(self.names)

    def scaled(self, velocity: float = 1.0, acceleration: float = 1.0, jerk: float = 1.0) -> JointLimits:
        """Limits with velocity, acceleration and jerk multiplied by factors in (0, 1] (a planning margin)."""
        for name, factor in (("velocity", velocity), ("acceleration", acceleration), ("jerk", jerk)):
            if not 0 < factor <= 1:
                raise InvalidValueError(f"JointLimits.scaled: {name} factor must lie in (0, 1], got {factor}")
        return JointLimits(
            self.names, self.lower, self.upper, self.velocity * velocity,
            self.acceleration * acceleration, self.jerk * jerk, self.effort,
        )

    @classmethod
    def from_files(cls, urdf_path: Path, toml_path: Path, joint_names: tuple[str, ...]) -> JointLimits:
        """Read position, velocity and effort limits of ``joint_names`` from the URDF and
        acceleration and jerk limits from the TOML data file."""
        try:
            root = ET.parse(urdf_path).getroot()
        except (OSError, ET.ParseError) as exc:
            raise RobotDescriptionError(f"cannot read URDF {urdf_path}: {exc}") from exc
        joints = {j.get("name"): j for j in root.iter("joint")}
        lower, upper, velocity, effort = [], [], [], []
        for name in joint_names:
            lim = joints[name].find("limit") if name in joints else None
            if lim is None:
                raise RobotDescriptionError(f"{urdf_path}: joint {name!r} with a <limit> not found")
            try:  # a missing attribute reads as "": a ValueError like a non-numeric one
                lower.append(float(lim.get("lower", "")))
                upper.append(float(lim.get("upper", "")))
                velocity.append(float(lim.get("velocity", "")))
                effort.append(float(lim.get("effort", "")))
            except (TypeError, ValueError) as exc:
                raise RobotDescriptionError(
                    f"{urdf_path}: joint {name!r} needs numeric lower, upper, velocity and effort limits"
                ) from exc
        try:
            data = tomllib.loads(Path(toml_path).read_text())
        except (OSError, tomllib.TOMLDecodeError) as exc:
            raise RobotDescriptionError(f"cannot read robot description {toml_path}: {exc}") from exc
        table = data.get("joints", {})
        acc, jerk = [], []
        for name in joint_names:
            entry = table.get(name)
            if not isinstance(entry, dict) or "acceleration" not in entry or "jerk" not in entry:
                raise RobotDescriptionError(
                    f"{toml_path}: [joints.{name}] with 'acceleration' [rad/s^2] and 'jerk' [rad/s^3] is missing"
                )
            acc.append(float(entry["acceleration"]))
            jerk.append(float(entry["jerk"]))
        return cls(tuple(joint_names), np.array(lower), np.array(upper), np.array(velocity), np.array(acc),
                   np.array(jerk), np.array(effort))


def deg(values: ArrayLike) -> np.ndarray:
    """Degrees to radians, elementwise."""
    return np.asarray(values, dtype=float) * (math.pi / 180.0)
