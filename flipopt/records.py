"""The records of a planned flip: the box's state at release, the predicted landing and the release
errors it survives, and the whole record that ``flip.json`` holds (:mod:`flipopt.io.flipfile` writes and
reads it). Values only: frozen, validated on construction, numbers finite, arrays read-only.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, fields
from typing import Any

import numpy as np

from flipopt.box import Box, BoxPose
from flipopt.errors import InvalidValueError

ORTHONORMAL_TOL = 1e-6
"""Largest |R^T R - I| entry accepted in a rotation [-]."""

TOLERANCE_SEARCH_LIMITS = {"spin": 0.5, "time_s": 0.05, "offset_m": 0.05, "velocity_m_s": 1.0}
"""Largest error the tolerance search tries, per kind (spin as a fraction; :mod:`flipopt.tolerance`): a
flip that survives it is reported at it, so a :class:`LandingTolerance` figure at its limit is a lower
bound ("at least 50 ms"), not a measure."""


def _vector(values: Any, field: str, n: int, unit: str) -> np.ndarray:
    try:
        arr = np.array(values, dtype=float).reshape(-1)
    except (TypeError, ValueError) as exc:
        raise InvalidValueError(f"{field} must be {n} numbers [{unit}], got {values!r}") from exc
    if arr.shape != (n,) or not np.all(np.isfinite(arr)):
        raise InvalidValueError(f"{field} must be {n} finite numbers [{unit}], got {arr.tolist()}")
    arr.setflags(write=False)
    return arr


def _finite(value: Any, field: str, unit: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.floating, np.integer)):
        raise InvalidValueError(f"{field} must be a number [{unit}], got {value!r}")
    if not math.isfinite(value):
        raise InvalidValueError(f"{field} must be finite [{unit}], got {value!r}")
    return float(value)


def homogeneous_transform(values: Any, field: str) -> np.ndarray:
    """A read-only 4x4 homogeneous transform [m]: finite, last row (0, 0, 0, 1), rotation orthonormal
    with determinant +1 (within :data:`ORTHONORMAL_TOL`); else InvalidValueError naming ``field``."""
    try:
        T = np.array(values, dtype=float)
    except (TypeError, ValueError) as exc:
        raise InvalidValueError(f"{field} must be a 4x4 homogeneous transform, got {values!r}") from exc
    if T.shape != (4, 4) or not np.all(np.isfinite(T)):
        raise InvalidValueError(
            f"{field} must be a finite 4x4 homogeneous transform, got shape {T.shape}: {T.tolist()}"
        )
    if not np.allclose(T[3], [0, 0, 0, 1], rtol=0, atol=1e-12):
        raise InvalidValueError(f"{field} must have last row [0, 0, 0, 1], got {T[3].tolist()}")
    R = T[:3, :3]
    with np.errstate(over="ignore", invalid="ignore"):  # entries near the float limit: inf, refused below
        deviation = float(np.abs(R.T @ R - np.eye(3)).max())
        det = float(np.linalg.det(R))
    if not deviation <= ORTHONORMAL_TOL or not det > 0:
        raise InvalidValueError(
            f"{field} rotation must be orthonormal with determinant +1 (|R^T R - I| <= {ORTHONORMAL_TOL}), "
            f"got |R^T R - I| = {deviation:.3g}, det = {det:.6g}"
        )
    T.setflags(write=False)
    return T


def _json_dict(value: Any, field: str) -> dict | None:
    """A detached copy of a JSON-serialisable dict with finite numbers, or None."""
    if value is None:
        return None
    if not isinstance(value, dict):
        raise InvalidValueError(f"{field} must be a dict or None, got {type(value).__name__}")
    try:
        return json.loads(json.dumps(value, allow_nan=False))
    except (TypeError, ValueError) as exc:
        raise InvalidValueError(f"{field} must be JSON-serialisable with finite numbers: {exc}") from exc


class _ArrayFieldsEq:
    """Dataclass equality that compares numpy array fields by value."""

    def __eq__(self, other: object) -> bool:
        if type(other) is not type(self):
            return NotImplemented
        for f in fields(self):  # type: ignore[arg-type]  # a mixin: self is the dataclass it is mixed into
            a, b = getattr(self, f.name), getattr(other, f.name)
            if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
                if not np.array_equal(a, b):
                    return False
            elif a != b:
                return False
        return True

    __hash__ = None  # type: ignore[assignment]  # unhashable (typeshed types __hash__ as a method only)


@dataclass(frozen=True, eq=False)
class ReleaseState(_ArrayFieldsEq):
    """The box's state at release, world frame.

    Attributes:
        position: the box centre [m], shape (3,).
        velocity: the box centre's linear velocity [m/s], shape (3,).
        angular_velocity: the box's angular velocity [rad/s], shape (3,).
    """

    position: np.ndarray
    velocity: np.ndarray
    angular_velocity: np.ndarray

    def __post_init__(self) -> None:
        for name, unit in (("position", "m"), ("velocity", "m/s"), ("angular_velocity", "rad/s")):
            object.__setattr__(self, name, _vector(getattr(self, name), f"ReleaseState.{name}", 3, unit))


@dataclass(frozen=True)
class LandingTolerance:
    """The release errors a plan survives, each alone, by the flight model and the cell's measured
    standing band (:mod:`flipopt.tolerance`).

    Attributes:
        spin_low_pct, spin_high_pct: the spin may be this much lower / higher [%].
        early_ms, late_ms: the fingers may let go this much earlier / later [ms].
        offset_mm: the box may be held this far off centre along its long edge, either way [mm].
        velocity_m_s: the centre's vertical release velocity may be off by this much, either way [m/s].
        band_deg: (lowest, highest) first-contact tilt that stands at the planned contact [deg].
    """

    spin_low_pct: float
    spin_high_pct: float
    early_ms: float
    late_ms: float
    offset_mm: float
    velocity_m_s: float
    band_deg: tuple[float, float]

    def __post_init__(self) -> None:
        for name in ("spin_low_pct", "spin_high_pct", "early_ms", "late_ms", "offset_mm", "velocity_m_s"):
            value = _finite(getattr(self, name), f"LandingTolerance.{name}", "")
            if value < 0:
                raise InvalidValueError(f"LandingTolerance.{name} must be >= 0, got {value!r}")
            object.__setattr__(self, name, value)
        lo, hi = (float(v) for v in self.band_deg)
        object.__setattr__(self, "band_deg", (lo, hi))

    @property
    def spin_pct(self) -> float:
        """The spin error survived either way [%]."""
        return min(self.spin_low_pct, self.spin_high_pct)

    def at_search_limit(self) -> tuple[str, ...]:
        """The names of the figures at the search's limit (:data:`TOLERANCE_SEARCH_LIMITS`), in field
        order: each is a lower bound (the flip survives at least that much), not a measure."""
        limits = TOLERANCE_SEARCH_LIMITS
        caps = {"spin_low_pct": 100 * limits["spin"], "spin_high_pct": 100 * limits["spin"],
                "early_ms": 1e3 * limits["time_s"], "late_ms": 1e3 * limits["time_s"],
                "offset_mm": 1e3 * limits["offset_m"], "velocity_m_s": limits["velocity_m_s"]}
        return tuple(name for name, cap in caps.items() if getattr(self, name) >= cap * (1 - 1e-9))

    def to_dict(self) -> dict[str, Any]:
        """The figures by field name (``flip.json``'s ``predicted_landing.tolerance`` adds
        ``at_search_limit``)."""
        return {"spin_low_pct": self.spin_low_pct, "spin_high_pct": self.spin_high_pct,
                "early_ms": self.early_ms, "late_ms": self.late_ms, "offset_mm": self.offset_mm,
                "velocity_m_s": self.velocity_m_s, "band_deg": list(self.band_deg)}

    def summary(self) -> str:
        """One line with units."""
        return (f"survives spin -{self.spin_low_pct:.1f}/+{self.spin_high_pct:.1f} %, release "
                f"{self.early_ms:.1f} ms early / {self.late_ms:.1f} ms late, grasp offset {self.offset_mm:.1f} mm, "
                f"vertical speed {self.velocity_m_s:.3f} m/s (predicted)")


@dataclass(frozen=True, eq=False)
class PredictedLanding(_ArrayFieldsEq):
    """Where and how the planner's flip model predicts the box lands.

    Attributes:
        time: touchdown time on the trajectory's clock [s].
        tilt_deg: tilt of the box's upright axis from world +z at touchdown [deg].
        window_deg: (lo, hi) the tilts at touchdown from which the box settles upright [deg], lo <= hi.
        xy: the box centre's world x, y at touchdown [m], shape (2,).
        tolerance: the release errors the flip survives (:class:`LandingTolerance`), or None where not
            predicted (planners leave it out; :func:`flipopt.tolerance.with_tolerance` adds it).
        rest_xy: where the box's centre comes to rest standing, world x, y [m], shape (2,)
            (:func:`flipopt.physics.edge_impact.rest_point`); None in files before schema 3.
    """

    time: float
    tilt_deg: float
    window_deg: tuple[float, float]
    xy: np.ndarray
    tolerance: LandingTolerance | None = None
    rest_xy: np.ndarray | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "time", _finite(self.time, "PredictedLanding.time", "s"))
        object.__setattr__(self, "tilt_deg", _finite(self.tilt_deg, "PredictedLanding.tilt_deg", "deg"))
        lo, hi = _vector(self.window_deg, "PredictedLanding.window_deg", 2, "deg")
        if lo > hi:
            raise InvalidValueError(f"PredictedLanding.window_deg must be [lo, hi] with lo <= hi, got [{lo}, {hi}]")
        object.__setattr__(self, "window_deg", (float(lo), float(hi)))
        object.__setattr__(self, "xy", _vector(self.xy, "PredictedLanding.xy", 2, "m"))
        if self.rest_xy is not None:
            object.__setattr__(self, "rest_xy", _vector(self.rest_xy, "PredictedLanding.rest_xy", 2, "m"))
        if self.tolerance is not None and not isinstance(self.tolerance, LandingTolerance):
            raise InvalidValueError(f"PredictedLanding.tolerance must be a LandingTolerance or None, "
                                    f"got {type(self.tolerance).__name__}")


@dataclass(frozen=True, eq=False)
class FlipRecord(_ArrayFieldsEq):
    """The metadata of a planned flip, written to ``flip.json`` beside the trajectory's ``flip.csv``.

    Attributes:
        planner: name of the planner that made the trajectory.
        robot_name: e.g. ``"iiwa14_wsg50"`` (json ``robot.name``).
        T_world_base: the robot base in the world, 4x4 [m] (json ``robot.base``).
        table_height: height of the table top in the world [m].
        box: the box (size along the box frame's x, y, z [m], mass [kg], friction, restitution).
        box_pose: the box's initial pose on the table (x, y [m], yaw [rad]).
        T_link7_box: the box frame in the iiwa link-7 frame at release, 4x4 [m] (json ``box_in_link7``).
        release: the box's state at release, world frame.
        predicted_landing: the flip model's prediction of the touchdown.
        sim: simulation results (JSON-serialisable dict) or None.
        timings: planning timings (JSON-serialisable dict, seconds) or None.
        diagnostics: free JSON-serialisable dict or None.
        land_at: a flip to a place: the target asked for, world x, y [m]; None otherwise.
        robot_description_sha256: the hash of the robot's description files it was planned with
            (:attr:`flipopt.problem.RobotIdentity.files_sha256`, hex; json ``robot.description_sha256``);
            None in files written before flipopt recorded it.
        robot_joints: the robot's arm joints in chain order, the names of the CSV's joint columns 1..n
            (json ``robot.joints``); None in files written before flipopt recorded them.

    The release time is the trajectory's (:attr:`Trajectory.release_time`), not stored here.
    """

    planner: str
    robot_name: str
    T_world_base: np.ndarray
    table_height: float
    box: Box
    box_pose: BoxPose
    T_link7_box: np.ndarray
    release: ReleaseState
    predicted_landing: PredictedLanding
    sim: dict | None = None
    timings: dict | None = None
    diagnostics: dict | None = None
    land_at: tuple[float, float] | None = None
    robot_description_sha256: str | None = None
    robot_joints: tuple[str, ...] | None = None

    def __post_init__(self) -> None:
        sha = self.robot_description_sha256
        if sha is not None and not (isinstance(sha, str) and len(sha) == 64
                                    and all(c in "0123456789abcdef" for c in sha)):
            raise InvalidValueError(f"FlipRecord.robot_description_sha256 must be 64 lower-case hex digits (a "
                                    f"sha256) or None, got {sha!r}")
        if self.robot_joints is not None:
            joints = tuple(self.robot_joints)
            if not joints or not all(isinstance(j, str) and j for j in joints) or len(set(joints)) != len(joints):
                raise InvalidValueError(f"FlipRecord.robot_joints must be distinct non-empty joint names or None, got "
                                        f"{self.robot_joints!r}")
            object.__setattr__(self, "robot_joints", joints)
        if self.land_at is not None:
            x, y = _vector(self.land_at, "FlipRecord.land_at", 2, "m")
            object.__setattr__(self, "land_at", (float(x), float(y)))
        for name in ("planner", "robot_name"):
            value = getattr(self, name)
            if not isinstance(value, str) or not value:
                raise InvalidValueError(f"FlipRecord.{name} must be a non-empty str, got {value!r}")
        object.__setattr__(self, "T_world_base", homogeneous_transform(self.T_world_base, "FlipRecord.T_world_base"))
        object.__setattr__(self, "T_link7_box", homogeneous_transform(self.T_link7_box, "FlipRecord.T_link7_box"))
        object.__setattr__(self, "table_height", _finite(self.table_height, "FlipRecord.table_height", "m"))
        for name, kind in (("box", Box), ("box_pose", BoxPose), ("release", ReleaseState),
                           ("predicted_landing", PredictedLanding)):
            if not isinstance(getattr(self, name), kind):
                raise InvalidValueError(
                    f"FlipRecord.{name} must be a {kind.__name__}, got {type(getattr(self, name)).__name__}"
                )
        for name in ("sim", "timings", "diagnostics"):
            object.__setattr__(self, name, _json_dict(getattr(self, name), f"FlipRecord.{name}"))
