"""The one trajectory type every planner returns, and the checks run on it.

Shape convention (used throughout flipopt, written down here once):

* ``N`` is the number of samples (``N >= 2``), ``DOF = 7`` the number of arm joints in chain order
  (``iiwa_joint_1`` ... ``iiwa_joint_7``).
* ``t`` has shape ``(N,)`` [s], strictly increasing.
* ``q``, ``qd``, ``qdd`` have shape ``(N, 7)``: row ``k`` is sample ``k`` (at ``t[k]``), column ``j`` is
  joint ``j + 1``. Units [rad], [rad/s], [rad/s^2].
* ``gripper`` has shape ``(N,)``: the commanded gap between the fingers [m], ``>= 0``.
* ``phase`` is a tuple of ``N`` labels (``str``), e.g. ``"approach"``, ``"grasp"``, ``"toss"``.
* Row indices in messages are 0-based sample indices; joint columns are named 1-based like the
  exchange file's header: ``q1`` ... ``q7``, ``qd1`` ..., ``qdd1`` ....

Between samples, :meth:`Trajectory.at_time` interpolates positions by cubic Hermite interpolation of
``q`` with ``qd`` (so the interpolated velocity is exactly the derivative of the interpolated
position), accelerations linearly, and holds the gripper command and the phase label of the sample at
or before the time asked (zero-order hold).
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from flipopt.errors import InvalidSampleError, InvalidValueError, TrajectoryLimitError
from flipopt.robot.limits import JointLimits

DOF = 7
"""Number of arm joints."""

JOINT_COLUMNS = {
    "q": tuple(f"q{j}" for j in range(1, DOF + 1)),
    "qd": tuple(f"qd{j}" for j in range(1, DOF + 1)),
    "qdd": tuple(f"qdd{j}" for j in range(1, DOF + 1)),
}
NUMERIC_COLUMNS: tuple[str, ...] = ("t", *JOINT_COLUMNS["q"], *JOINT_COLUMNS["qd"], *JOINT_COLUMNS["qdd"], "gripper")
"""Names of the numeric columns of :meth:`Trajectory.as_table`, in order (the exchange file's header
without the final ``phase``)."""

QUANTITIES = ("position", "velocity", "acceleration", "jerk")
"""The limited quantities of :meth:`Trajectory.limits_report`."""
QUANTITY_UNITS = {"position": "rad", "velocity": "rad/s", "acceleration": "rad/s^2", "jerk": "rad/s^3"}

FORBIDDEN_PHASE_CHARACTERS = ',"'
"""Characters a phase label may not contain (besides non-printable ones such as newlines)."""



def _read_only(values: np.ndarray) -> np.ndarray:
    """A read-only view whose base is read-only too, so the flag cannot be switched back on."""
    base = np.array(values, dtype=float)
    base.setflags(write=False)
    view = base.view()
    view.setflags(write=False)
    return view


def _as_float_array(values: ArrayLike, field: str, shape: tuple[int, ...], unit: str) -> np.ndarray:
    try:
        arr = np.array(values, dtype=float)
    except (TypeError, ValueError) as exc:
        raise InvalidValueError(f"Trajectory.{field} must be numbers [{unit}], got {values!r:.80}") from exc
    if arr.shape != shape:
        expected = "(N,)" if len(shape) == 1 else f"(N, {DOF})"
        raise InvalidValueError(
            f"Trajectory.{field} must have shape {expected} = {shape} [{unit}], got {arr.shape}"
        )
    return arr


def first_non_finite(table: np.ndarray) -> tuple[int, int] | None:
    """(row, column index) of the first NaN or inf of a 2-D array, scanning row by row, or None."""
    bad = ~np.isfinite(table)
    if not bad.any():
        return None
    row, col = np.argwhere(bad)[0]
    return int(row), int(col)


def _check_finite(table: np.ndarray, columns: Sequence[str]) -> None:
    """InvalidSampleError naming the column and row of the first NaN or inf of ``table`` (N, len(columns))."""
    found = first_non_finite(table)
    if found is not None:
        row, col = found
        raise InvalidSampleError(
            f"Trajectory: {columns[col]} at row {row} is {float(table[row, col])!r}; every sample must be finite",
            column=columns[col],
            row=row,
        )


def check_phase_label(label: object, row: int) -> str:
    """The label if it is a str of printable characters without ``,`` or ``"``; else InvalidSampleError."""
    if not isinstance(label, str):
        raise InvalidSampleError(
            f"Trajectory.phase[{row}] must be a str, got {type(label).__name__} {label!r}", column="phase", row=row
        )
    if not label.isprintable() or any(c in label for c in FORBIDDEN_PHASE_CHARACTERS):
        raise InvalidSampleError(
            f"Trajectory.phase[{row}] = {label!r} must be printable text without commas, double quotes "
            "or line breaks (it is a CSV field)",
            column="phase",
            row=row,
        )
    return label


def _phase_tuple(phase: str | Iterable[str], n: int) -> tuple[str, ...]:
    labels = (phase,) * n if isinstance(phase, str) else tuple(phase)
    if len(labels) != n:
        raise InvalidValueError(f"Trajectory.phase must have N = {n} labels (or be one str), got {len(labels)}")
    return tuple(check_phase_label(label, row) for row, label in enumerate(labels))


def _check_increasing(t: np.ndarray) -> None:
    steps = np.diff(t)
    if np.all(steps > 0):
        return
    row = int(np.argmax(~(steps > 0))) + 1
    raise InvalidSampleError(
        f"Trajectory.t must be strictly increasing [s]: t[{row}] = {float(t[row])!r} is not after "
        f"t[{row - 1}] = {float(t[row - 1])!r} (row {row})",
        column="t",
        row=row,
    )


def _hermite(t: np.ndarray, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray,
             times: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Cubic Hermite q, its derivative qd, and linear qdd at ``times`` (all inside [t[0], t[-1]])."""
    k = np.clip(np.searchsorted(t, times, side="right") - 1, 0, len(t) - 2)
    h = (t[k + 1] - t[k])[:, None]
    s = ((times - t[k]) / (t[k + 1] - t[k]))[:, None]
    q0, q1, v0, v1 = q[k], q[k + 1], qd[k], qd[k + 1]
    s2, s3 = s * s, s * s * s
    pos = (2 * s3 - 3 * s2 + 1) * q0 + (s3 - 2 * s2 + s) * h * v0 + (-2 * s3 + 3 * s2) * q1 + (s3 - s2) * h * v1
    vel = (6 * s2 - 6 * s) * (q0 - q1) / h + (3 * s2 - 4 * s + 1) * v0 + (3 * s2 - 2 * s) * v1
    acc = (1 - s) * qdd[k] + s * qdd[k + 1]
    return pos, vel, acc


@dataclass(frozen=True)
class LimitViolation:
    """The first sample of a trajectory beyond a limit (see :func:`first_limit_violation`).

    Attributes:
        column: the exchange file's column: ``q1`` ... ``q7``, ``qd1`` ..., ``qdd1`` ..., ``gripper``.
        row: 0-based sample index; time_s: its time [s].
        value: the sample's value; limit: the bound it crosses (signed: the lower bound for a position
            below it, ``-limit`` for a negative velocity beyond it), both in ``unit``.
        unit: ``rad``, ``rad/s``, ``rad/s^2`` or ``m``.
    """

    column: str
    row: int
    time_s: float
    value: float
    limit: float
    unit: str

    def __str__(self) -> str:
        return (f"{self.column} = {self.value:.6g} {self.unit} at sample {self.row} (t = {self.time_s:.6g} s) is "
                f"beyond its limit {self.limit:.6g} {self.unit}")


def first_limit_violation(trajectory: Trajectory, limits: JointLimits, gripper_stroke: float,
                          tol: float = 1e-6) -> LimitViolation | None:
    """The earliest sample (and in it the first column) beyond the joint position, velocity or
    acceleration limits or the gripper's stroke [m], each with a relative tolerance ``tol``; None
    when every sample is within them. Jerk is not checked: the sampled trajectories' finite-difference
    jerk is no limit the planners or the simulated arm keep (see :meth:`Trajectory.limits_report`)."""
    if limits.dof != trajectory.dof:
        raise InvalidValueError(f"limits have {limits.dof} joints, the trajectory has {trajectory.dof}")
    n = len(trajectory.t)
    span = limits.upper - limits.lower
    groups = [  # (columns, values (N, k), lower bounds (k,), upper bounds (k,), slack (k,), unit)
        (JOINT_COLUMNS["q"], trajectory.q, limits.lower, limits.upper, tol * span, "rad"),
        (JOINT_COLUMNS["qd"], trajectory.qd, -limits.velocity, limits.velocity, tol * limits.velocity, "rad/s"),
        (JOINT_COLUMNS["qdd"], trajectory.qdd, -limits.acceleration, limits.acceleration,
         tol * limits.acceleration, "rad/s^2"),
        (("gripper",), trajectory.gripper.reshape(n, 1), np.zeros(1), np.array([gripper_stroke]),
         np.array([tol * gripper_stroke]), "m"),
    ]
    below = np.column_stack([values < lo - slack for _, values, lo, _, slack, _ in groups])
    above = np.column_stack([values > hi + slack for _, values, _, hi, slack, _ in groups])
    bad = below | above
    if not bad.any():
        return None
    row = int(np.argmax(bad.any(axis=1)))
    flat = int(np.argmax(bad[row]))
    col = flat
    for columns, values, lo, hi, _, unit in groups:
        if col < len(columns):
            limit = lo[col] if below[row, flat] else hi[col]
            return LimitViolation(columns[col], row, float(trajectory.t[row]), float(values[row, col]),
                                  float(limit), unit)
        col -= len(columns)
    raise AssertionError("unreachable: a flagged column lies in one of the groups")


def check_within_limits(trajectory: Trajectory, limits: JointLimits, gripper_stroke: float,
                        source: str = "the trajectory") -> None:
    """Raise :class:`flipopt.errors.TrajectoryLimitError` naming ``source`` and the first violation of
    :func:`first_limit_violation` (for a CSV, the line is the sample index + 2)."""
    violation = first_limit_violation(trajectory, limits, gripper_stroke)
    if violation is None:
        return
    v = violation
    advice = ("re-plan it or slow it down" if v.unit in ("rad/s", "rad/s^2")
              else "keep the gripper gap within its stroke" if v.column == "gripper"
              else "keep the joint within its range")
    raise TrajectoryLimitError(
        f"{source}: line {v.row + 2}, column {v.column}: {v} (the robot description's limits); the robot "
        f"cannot play it: {advice}",
        column=v.column, row=v.row, value=v.value, limit=v.limit, unit=v.unit)


@dataclass(frozen=True, eq=False)
class TrajectorySample:
    """The state of a trajectory at one time.

    Attributes:
        t: time [s].
        q, qd, qdd: joint positions [rad], velocities [rad/s], accelerations [rad/s^2], shape (7,).
        gripper: commanded gap between the fingers [m].
        phase: label of the sample at or before ``t``.
    """

    t: float
    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray
    gripper: float
    phase: str


@dataclass(frozen=True, eq=False)
class TrajectorySamples:
    """The state of a trajectory at M times: ``t`` (M,), ``q``/``qd``/``qdd`` (M, 7), ``gripper`` (M,),
    ``phase`` M labels; units as in :class:`TrajectorySample`."""

    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray
    gripper: np.ndarray
    phase: tuple[str, ...]

    def __len__(self) -> int:
        return len(self.t)

    def __getitem__(self, i: int) -> TrajectorySample:
        return TrajectorySample(
            float(self.t[i]), self.q[i], self.qd[i], self.qdd[i], float(self.gripper[i]), self.phase[i]
        )


@dataclass(frozen=True)
class VelocityConsistency:
    """How far the velocities are from being the derivative of the positions.

    Per interval ``[t[k], t[k+1]]`` (step ``h``) and joint, the residual of the corrected trapezoid rule

        ``(q[k+1] - q[k]) / h - (qd[k] + qd[k+1]) / 2 + h / 12 * (qdd[k+1] - qdd[k])``   [rad/s]

    is zero for any quartic q with exact qd and qdd (so for jerk-limited, piecewise-cubic profiles
    sampled at their switch times), O(h^4 |d^5q/dt^5|) for smooth ones, and about half the velocity
    error where qd is not dq/dt.

    Attributes:
        max_error_rad_s: the largest |residual| [rad/s].
        joint: 0-based index of the joint where it occurs.
        index: sample index at the start of that interval.
        time_s: ``t[index]`` [s].
    """

    max_error_rad_s: float
    joint: int
    index: int
    time_s: float

    def within(self, tol_rad_s: float) -> bool:
        """True when the largest residual is at most ``tol_rad_s`` [rad/s]."""
        return self.max_error_rad_s <= tol_rad_s

    def __str__(self) -> str:
        return (
            f"velocity consistency: max residual {self.max_error_rad_s:.3g} rad/s at joint {self.joint + 1}, "
            f"interval starting at sample {self.index} (t = {self.time_s:.6g} s)"
        )


@dataclass(frozen=True)
class LimitPeak:
    """The largest ratio of one quantity of one joint to its limit, and where it happens.

    Attributes:
        joint: joint name.
        quantity: one of ``position``, ``velocity``, ``acceleration``, ``jerk``.
        ratio: 1.0 = on the limit. For position, ``|q - mid| / half_range`` (0 in the middle of the range).
        time_s: time of the sample [s]; for jerk, the start of the interval whose finite difference peaks.
        index: sample index (for jerk, the interval's first sample).
        value: the signed value there, in ``unit``.
        limit: the bound it is compared to, in ``unit`` (for position, the bound on its side).
        unit: ``rad``, ``rad/s``, ``rad/s^2`` or ``rad/s^3``.
    """

    joint: str
    quantity: str
    ratio: float
    time_s: float
    index: int
    value: float
    limit: float
    unit: str

    def __str__(self) -> str:
        return (
            f"{self.joint} {self.quantity}: {self.ratio:.3f} of limit ({self.value:.6g} {self.unit} vs "
            f"{self.limit:.6g} {self.unit}) at t = {self.time_s:.6g} s (sample {self.index})"
        )


@dataclass(frozen=True)
class LimitsReport:
    """Per joint and quantity, the peak ratio to the joint limits (see :meth:`Trajectory.limits_report`).

    Attributes:
        peaks: one :class:`LimitPeak` per joint and quantity, joint-major
            (joint 1 position, velocity, acceleration, jerk; joint 2 ...).
    """

    peaks: tuple[LimitPeak, ...]

    @property
    def joint_names(self) -> tuple[str, ...]:
        return tuple(dict.fromkeys(p.joint for p in self.peaks))

    def peak(self, joint: str | int, quantity: str) -> LimitPeak:
        """The peak of ``quantity`` for ``joint`` (a name, or a 0-based index)."""
        name = self.joint_names[joint] if isinstance(joint, int) else joint
        for p in self.peaks:
            if p.joint == name and p.quantity == quantity:
                return p
        raise InvalidValueError(
            f"LimitsReport has no peak for joint {joint!r} and quantity {quantity!r}; joints: "
            f"{', '.join(self.joint_names)}; quantities: {', '.join(QUANTITIES)}"
        )

    def ratios(self, quantity: str) -> np.ndarray:
        """The peak ratio of ``quantity`` per joint, shape (7,)."""
        if quantity not in QUANTITIES:
            raise InvalidValueError(f"quantity must be one of {', '.join(QUANTITIES)}, got {quantity!r}")
        return np.array([p.ratio for p in self.peaks if p.quantity == quantity])

    @property
    def worst(self) -> LimitPeak:
        """The peak with the largest ratio over all joints and quantities."""
        return max(self.peaks, key=lambda p: p.ratio)

    def within(self, tol: float = 1e-9) -> bool:
        """True when every ratio is at most ``1 + tol``."""
        return self.worst.ratio <= 1.0 + tol

    def violations(self, tol: float = 1e-9) -> tuple[LimitPeak, ...]:
        """The peaks whose ratio exceeds ``1 + tol``, largest first."""
        return tuple(sorted((p for p in self.peaks if p.ratio > 1.0 + tol), key=lambda p: -p.ratio))

    def summary(self) -> str:
        """A table of peak ratios per joint (1.000 = on the limit) and the worst peak with units."""
        header = f"{'joint':<16}" + "".join(f"{q:>14}" for q in QUANTITIES)
        rows = [header]
        for name in self.joint_names:
            rows.append(f"{name:<16}" + "".join(f"{self.peak(name, q).ratio:>14.3f}" for q in QUANTITIES))
        verdict = "within limits" if self.within() else f"{len(self.violations())} limit(s) exceeded"
        rows.append(f"worst: {self.worst} -- {verdict}")
        return "\n".join(rows)

    def __str__(self) -> str:
        return self.summary()


def _peaks_of(names: Sequence[str], quantity: str, ratio: np.ndarray, value: np.ndarray, limit: np.ndarray,
              times: np.ndarray) -> list[LimitPeak]:
    """One LimitPeak per joint from per-sample ``ratio``, ``value`` and ``limit`` arrays of shape (M, 7)."""
    rows = np.argmax(ratio, axis=0)
    return [
        LimitPeak(
            joint=name, quantity=quantity, ratio=float(ratio[k, j]), time_s=float(times[k]), index=int(k),
            value=float(value[k, j]), limit=float(limit[k, j]), unit=QUANTITY_UNITS[quantity],
        )
        for j, (name, k) in enumerate(zip(names, rows, strict=True))
    ]


@dataclass(frozen=True, eq=False)
class Trajectory:
    """A sampled joint trajectory of the arm with its gripper command (shapes: see the module docstring).

    Attributes:
        t: sample times (N,) [s], strictly increasing, N >= 2.
        q: joint positions (N, 7) [rad].
        qd: joint velocities (N, 7) [rad/s].
        qdd: joint accelerations (N, 7) [rad/s^2].
        gripper: commanded gap between the fingers (N,) [m], >= 0.
        phase: N labels (printable, no commas or double quotes); one str is repeated for every sample.
        release_time: the instant the gripper lets go of the box [s], within [t[0], t[-1]];
            None for a trajectory without a release (a segment, or a CSV read without its json).

    Arrays are stored as read-only float64 copies. Invalid samples raise :class:`InvalidSampleError`
    naming the column (``t``, ``q1`` ... ``qdd7``, ``gripper``, ``phase``) and the row.
    """

    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray
    gripper: np.ndarray
    phase: tuple[str, ...]
    release_time: float | None

    def __post_init__(self) -> None:
        t = _as_float_array(self.t, "t", (len(np.atleast_1d(self.t)),), "s")
        n = len(t)
        if n < 2:
            raise InvalidValueError(f"Trajectory needs at least N = 2 samples, got {n}")
        arrays = {
            "t": t,
            "q": _as_float_array(self.q, "q", (n, DOF), "rad"),
            "qd": _as_float_array(self.qd, "qd", (n, DOF), "rad/s"),
            "qdd": _as_float_array(self.qdd, "qdd", (n, DOF), "rad/s^2"),
            "gripper": _as_float_array(self.gripper, "gripper", (n,), "m"),
        }
        _check_finite(
            np.column_stack([t, arrays["q"], arrays["qd"], arrays["qdd"], arrays["gripper"]]), NUMERIC_COLUMNS
        )
        _check_increasing(t)
        self._check_gripper(arrays["gripper"])
        for name, arr in arrays.items():
            object.__setattr__(self, name, _read_only(arr))
        object.__setattr__(self, "phase", _phase_tuple(self.phase, n))
        object.__setattr__(self, "release_time", self._checked_release_time(t))

    # ----- validation -------------------------------------------------------------------------------

    @staticmethod
    def _check_gripper(gripper: np.ndarray) -> None:
        if np.all(gripper >= 0):
            return
        row = int(np.argmax(gripper < 0))
        raise InvalidSampleError(
            f"Trajectory.gripper (gap between the fingers [m]) must be >= 0, got {float(gripper[row])!r} at row {row}",
            column="gripper",
            row=row,
        )

    def _checked_release_time(self, t: np.ndarray) -> float | None:
        if self.release_time is None:
            return None
        try:
            value = float(self.release_time)
        except (TypeError, ValueError) as exc:
            raise InvalidValueError(
                f"Trajectory.release_time must be a time [s] or None, got {self.release_time!r}"
            ) from exc
        if not (t[0] <= value <= t[-1]):
            raise InvalidValueError(
                f"Trajectory.release_time must lie within [t[0], t[-1]] = [{float(t[0])!r}, {float(t[-1])!r}] s, "
                f"got {value!r}"
            )
        return value

    # ----- constructors -----------------------------------------------------------------------------

    @classmethod
    def from_table(cls, table: ArrayLike, phase: str | Iterable[str], release_time: float | None) -> Trajectory:
        """From an (N, 23) array whose columns are :data:`NUMERIC_COLUMNS` (t, q1..q7, qd1..qd7,
        qdd1..qdd7, gripper), the inverse of :meth:`as_table`."""
        arr = np.asarray(table, dtype=float)
        if arr.ndim != 2 or arr.shape[1] != len(NUMERIC_COLUMNS):
            raise InvalidValueError(
                f"Trajectory.from_table needs an (N, {len(NUMERIC_COLUMNS)}) array with columns "
                f"{','.join(NUMERIC_COLUMNS)}, got shape {arr.shape}"
            )
        return cls(
            t=arr[:, 0], q=arr[:, 1:8], qd=arr[:, 8:15], qdd=arr[:, 15:22], gripper=arr[:, 22],
            phase=_phase_tuple(phase, len(arr)), release_time=release_time,
        )

    # ----- properties -------------------------------------------------------------------------------

    def __len__(self) -> int:
        return len(self.t)

    @property
    def dof(self) -> int:
        """Number of joints (7)."""
        return self.q.shape[1]

    @property
    def duration(self) -> float:
        """t[-1] - t[0] [s]."""
        return float(self.t[-1] - self.t[0])

    @property
    def release_index(self) -> int:
        """Index of the last sample at or before the release time."""
        release = self.require_release()
        return int(np.searchsorted(self.t, release, side="right") - 1)

    @property
    def release_sample(self) -> TrajectorySample:
        """The (interpolated) state at the release time."""
        return self.at_time(self.require_release())

    def require_release(self) -> float:
        """The release instant [s]; raises InvalidValueError for a trajectory without one."""
        if self.release_time is None:
            raise InvalidValueError("this trajectory has no release_time (None); it is a segment without a release")
        return self.release_time

    def as_table(self) -> np.ndarray:
        """The numeric columns (t, q1..q7, qd1..qd7, qdd1..qdd7, gripper) as a new (N, 23) array."""
        return np.column_stack([self.t, self.q, self.qd, self.qdd, self.gripper])

    def phase_spans(self) -> tuple[tuple[str, float, float], ...]:
        """(label, first time, last time) [s] of each run of equal consecutive phase labels."""
        spans, start = [], 0
        for k in range(1, len(self.phase) + 1):
            if k == len(self.phase) or self.phase[k] != self.phase[start]:
                spans.append((self.phase[start], float(self.t[start]), float(self.t[k - 1])))
                start = k
        return tuple(spans)

    # ----- evaluation -------------------------------------------------------------------------------

    def at_times(self, times: ArrayLike) -> TrajectorySamples:
        """The state at each of ``times`` [s] (any order, each within [t[0], t[-1]]).

        q by cubic Hermite interpolation of q with qd, qd its exact derivative, qdd linear, gripper and
        phase of the sample at or before each time. Exact at the samples.
        """
        ts = np.atleast_1d(np.asarray(times, dtype=float))
        if ts.ndim != 1:
            raise InvalidValueError(f"times must be a scalar or shape (M,) [s], got shape {ts.shape}")
        outside = ~((ts >= self.t[0]) & (ts <= self.t[-1]))
        if outside.any():
            bad = ts[np.argmax(outside)]
            raise InvalidValueError(
                f"time {float(bad)!r} s is outside the trajectory's range "
                f"[{float(self.t[0])!r}, {float(self.t[-1])!r}] s"
            )
        q, qd, qdd = _hermite(self.t, self.q, self.qd, self.qdd, ts)
        held = np.searchsorted(self.t, ts, side="right") - 1
        gripper = self.gripper[held]
        return TrajectorySamples(
            t=_read_only(ts), q=_read_only(q), qd=_read_only(qd), qdd=_read_only(qdd),
            gripper=_read_only(gripper), phase=tuple(self.phase[k] for k in held),
        )

    def at_time(self, t: float) -> TrajectorySample:
        """The state at time ``t`` [s] within [t[0], t[-1]]; see :meth:`at_times`."""
        return self.at_times([t])[0]

    # ----- checks -----------------------------------------------------------------------------------

    def velocity_consistency(self) -> VelocityConsistency:
        """The largest mismatch between qd and the derivative of q (see :class:`VelocityConsistency`).

        Per interval, the smaller of two residuals, each exactly zero for one class of trajectories:
        the trapezoid rule ``dq/h - mean(qd)`` (exact for constant acceleration within the interval, as
        TOPP-RA and the ``opt`` planner produce, where qdd jumps at knots), and the same corrected by
        ``h/12 dqdd`` (exact for positions up to quartic, smooth profiles such as Ruckig's). A qd that
        is not the derivative of q leaves both large.
        """
        h = np.diff(self.t)[:, None]
        trapezoid = np.diff(self.q, axis=0) / h - 0.5 * (self.qd[1:] + self.qd[:-1])
        corrected = trapezoid + h / 12.0 * np.diff(self.qdd, axis=0)
        residual = np.where(np.abs(trapezoid) < np.abs(corrected), trapezoid, corrected)
        k, j = np.unravel_index(np.argmax(np.abs(residual)), residual.shape)
        return VelocityConsistency(
            max_error_rad_s=float(abs(residual[k, j])), joint=int(j), index=int(k), time_s=float(self.t[k])
        )

    def jerk(self) -> np.ndarray:
        """Finite-difference jerk (qdd[k+1] - qdd[k]) / (t[k+1] - t[k]) per interval, shape (N-1, 7) [rad/s^3]."""
        return np.diff(self.qdd, axis=0) / np.diff(self.t)[:, None]

    def limits_report(self, limits: JointLimits) -> LimitsReport:
        """Per joint, the peak ratio of position, velocity, acceleration and jerk to ``limits``.

        position: ``|q - mid| / half_range`` with mid and half range of [lower, upper] (1.0 = on a bound);
        velocity ``|qd| / velocity``; acceleration ``|qdd| / acceleration``; jerk: the finite-difference
        jerk of :meth:`jerk` over ``jerk``.
        """
        if limits.dof != self.dof:
            raise InvalidValueError(f"limits have {limits.dof} joints, the trajectory has {self.dof}")
        mid, half = 0.5 * (limits.upper + limits.lower), 0.5 * (limits.upper - limits.lower)
        offset = self.q - mid
        bound = np.where(offset >= 0, limits.upper, limits.lower)
        jerk = self.jerk()
        n = len(self.t)
        peaks_by_quantity = {
            "position": _peaks_of(limits.names, "position", np.abs(offset) / half, self.q, bound, self.t),
            "velocity": _peaks_of(
                limits.names, "velocity", np.abs(self.qd) / limits.velocity, self.qd,
                np.broadcast_to(limits.velocity, (n, self.dof)), self.t,
            ),
            "acceleration": _peaks_of(
                limits.names, "acceleration", np.abs(self.qdd) / limits.acceleration, self.qdd,
                np.broadcast_to(limits.acceleration, (n, self.dof)), self.t,
            ),
            "jerk": _peaks_of(
                limits.names, "jerk", np.abs(jerk) / limits.jerk, jerk,
                np.broadcast_to(limits.jerk, jerk.shape), self.t[:-1],
            ),
        }
        return LimitsReport(
            tuple(peaks_by_quantity[quantity][j] for j in range(self.dof) for quantity in QUANTITIES)
        )

    # ----- display ----------------------------------------------------------------------------------

    def summary(self) -> str:
        """Samples, time range, release and phases, with units."""
        release = "none" if self.release_time is None else f"{self.release_time:.6g} s (sample {self.release_index})"
        phases = ", ".join(f"{name} [{a:.6g}, {b:.6g}] s" for name, a, b in self.phase_spans())
        return (
            f"Trajectory: {len(self)} samples over [{self.t[0]:.6g}, {self.t[-1]:.6g}] s "
            f"({self.duration:.6g} s), release {release}; max |qd| {np.abs(self.qd).max():.4g} rad/s, "
            f"max |qdd| {np.abs(self.qdd).max():.4g} rad/s^2; phases: {phases}"
        )

    def __repr__(self) -> str:
        return (
            f"Trajectory(N={len(self)}, t=[{self.t[0]:.6g}, {self.t[-1]:.6g}] s, "
            f"release_time={self.release_time!r}, phases={[s[0] for s in self.phase_spans()]!r})"
        )


__all__ = [
    "DOF",
    "NUMERIC_COLUMNS",
    "QUANTITIES",
    "InvalidSampleError",
    "LimitPeak",
    "LimitsReport",
    "Trajectory",
    "TrajectorySample",
    "TrajectorySamples",
    "VelocityConsistency",
    "first_non_finite",
    "check_phase_label",
]
