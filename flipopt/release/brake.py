"""The motion after the release, and what keeps the hand clear of the box while it flies.

Both programmes that choose a release (the release-state programme of :mod:`flipopt.release.programme`
and ``opt``'s whole-trajectory programme) end the same way: :func:`add_brake` gives them the brake
(:class:`Brake`: from the end of the release window (:mod:`flipopt.release.window`), a short coast at its
velocity, a straight-line deceleration while the fingers open, then a cubic Hermite to rest at a
configuration the programme chooses) as CasADi variables and
constraints, with the table clearance along it and the in-flight clearances (palm plane, finger slab,
the box's bounding sphere late in the flight, the fall column at rest). Joints [rad], times after the
release [s], world frame.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING, TypeVar

import numpy as np

from flipopt.errors import InvalidValueError
from flipopt.grasp import SQUEEZE_M, GripperGeometry
from flipopt.robot.model import SHOULDER_MIRROR_SIGNS

if TYPE_CHECKING:
    import casadi as ca

    from flipopt.box import Box
    from flipopt.release.condition import LaunchExpressions
    from flipopt.robot.model import RobotModel
    from flipopt.robot.symbolic import SymbolicKinematics

_Tau = TypeVar("_Tau", float, "np.ndarray", "ca.MX")
"""The Hermite's parameter: a number, an array (numeric brakes) or an expression (symbolic ones)."""

_SymbolicTau = TypeVar("_SymbolicTau", float, "ca.MX")
"""The parameter of a symbolic brake's Hermite: a number or an expression."""

TABLE_CLEARANCE_M = 0.02
"""Least height of the box's lowest point above the table along the run-up and follow-through [m].
Imposed on the run-up and the brake (docs/notebook/experiments.md)."""

WRIST_CLEARANCE_M = 0.10
"""Least height of the link-7 origin above the table along the run-up and the brake [m]."""

COAST_S = 0.0
"""How long a fast hand's joints keep the release velocity before braking [s]; 0: the brake slows along the
release velocity from the release on (docs/notebook/experiments.md)."""

SLOW_HAND_COAST_S = 0.02
"""How long a slow hand's joints keep the release velocity before braking [s] (:func:`release_coast_s`): the
Franka Hand's fingers leave the pads' squeeze at 0.05 m/s, and a hand that braked meanwhile turned slower
than the spinning box, so the pads still touching it dragged it round and changed its spin by up to 12 %.
Coasting, the hand turns with the box while the pads unload. Chosen on 20 poses of the Panda's three-quarter
flip and 40 of its half flip (docs/robots.md, "The Franka Hand's slow fingers", which also gives unseen
poses)."""

LINE_BRAKE_S = 0.04
"""After the coast the joints first decelerate along the release velocity (a straight joint-space line,
so the hand slows within the box's plane of motion: the pads slide along its faces instead of closing on
them) for this long [s], while the fingers finish opening; then the Hermite takes the arm anywhere
(docs/notebook/experiments.md)."""

BRAKE_SAMPLES = 9
"""Points of the brake's Hermite at which the position limits and the table clearance are imposed."""

BRAKE_VELOCITY_SAMPLES = 41
"""Points of the brake's Hermite at which the velocity limits are imposed: the velocity is quadratic in
time, so between points 1/40 apart it can exceed them by at most a few 1e-4 of its range."""

BRAKE_TIME_S = (1.0, 2.0)
"""Bounds of the Hermite's duration [s]. Until issue 10 these were passed to ``opti.bounded`` in the
wrong order, which CasADi read as ``duration >= 1``: every brake took 1.0 s. Imposed as meant, with
0.1 s as the lower bound, the brakes shrank to 0.1-0.3 s and the returning hand struck the flying box
between the clearance checks' samples (pose r029 of random200: the fingers touched it 0.06-0.12 s after
the release and it landed lying; 5 of 40 poses fell), so 1.0 s, the duration every flip so far was
measured with, is now the stated lower bound; a shorter brake needs denser clearance checks first."""

PALM_CLEARANCE_M = 0.01
"""Least distance of the flying, spinning box from the palm plane while it leaves the hand [m]; it grows
by PALM_RETREAT_M_S, so that the constraint holds between its samples too."""

PALM_RETREAT_M_S = 0.1
"""How fast the required palm clearance grows after the release [m/s]."""

PALM_CHECK_S = tuple(round(0.02 * k, 2) for k in range(1, 13))
"""Times after the release at which the palm clearance is imposed [s] (0.02-0.24 s; why so long:
docs/notebook/experiments.md)."""

FINGER_CHECK_S = tuple(round(0.03 + 0.02 * k, 2) for k in range(12))
"""Times after the release (0.03-0.25 s) at which the fingers must stay outside the slab the spinning box
sweeps along its grip axis [s]. The box spins about that axis, so it stays within +-W/2 along it; fingers
that move or tilt into the slab strike it (docs/notebook/experiments.md)."""

FINGER_MARGIN_M = 0.004
"""Least distance of the finger points from the box's slab along the grip axis [m]."""

LATE_FLIGHT_SAMPLES = 6
"""Times, spread evenly from 0.2 s after the release to first contact, at which the hand (link-7 origin,
flange, palm, tcp, fingertips) must be FALL_CLEARANCE_M beyond the box's half diagonal from its centre."""

LATE_FLIGHT_FROM_S = 0.2
"""Start of the late-flight clearance [s] (overlapping the palm checks)."""

FALL_CLEARANCE_M = 0.05
"""Least horizontal distance of the braked hand (link-7 origin, tcp, fingertips, palm) from the box's
vertical fall line, beyond the box's half diagonal [m]. The box leaves with its horizontal speed
cancelled, so it falls back through the column above its release point; without this a box thrown up
fell back onto the braked hand 0.25-0.37 s after the release (half flips, perception in the loop)."""

GRAVITY = (0.0, 0.0, -9.81)
"""World gravity [m/s^2]."""


def hermite_basis(tau: _Tau) -> tuple[tuple[_Tau, _Tau, _Tau], tuple[_Tau, _Tau, _Tau], tuple[_Tau, _Tau, _Tau]]:
    """Cubic Hermite basis (h00, h10, h01) and its first and second derivatives in tau, for a curve from
    (p0, m0) to (p1, 0): ``p(tau) = h00 p0 + h10 m0 + h01 p1`` (works on floats, arrays and CasADi)."""
    t2, t3 = tau * tau, tau * tau * tau
    value = (2 * t3 - 3 * t2 + 1, t3 - 2 * t2 + tau, -2 * t3 + 3 * t2)
    first = (6 * t2 - 6 * tau, 3 * t2 - 4 * tau + 1, -6 * t2 + 6 * tau)
    second = (12 * tau - 6, 6 * tau - 4, -12 * tau + 6)
    return value, first, second


def release_coast_s(robot: RobotModel, width: float) -> float:
    """How long the joints coast at the release velocity before braking [s] for ``robot``'s gripper letting
    go of a box ``width`` [m] across its pads: :data:`COAST_S` for a hand whose fingers clear the box's faces
    before the finger checks begin (:data:`FINGER_CHECK_S`: the WSG-50's, in 14 ms), else
    :data:`SLOW_HAND_COAST_S` (the Franka Hand's need 0.12 s)."""
    slow = fingers_clear_s(GripperGeometry.of(robot), width) > FINGER_CHECK_S[0]
    return SLOW_HAND_COAST_S if slow else COAST_S


@dataclass(frozen=True, eq=False)
class Brake:
    """The motion from the end of the release window to rest, in three pieces (times from the brake's
    start [s], joints [rad]): ``coast_s`` at the start velocity; ``line_s`` decelerating uniformly along
    it to ``line_ratio * qd_start`` (a straight joint-space line); then a cubic Hermite from there to
    rest at ``q_rest`` over ``duration_s``.

    Attributes:
        q_start, qd_start: where the brake starts (7,): the release window's end
            (:class:`flipopt.release.window.ReleaseWindow`); q_rest: where the arm stops (7,).
        coast_s, line_s, line_ratio, duration_s: as above ([s], [s], [-], [s]).
        start_s: how long after the release the brake starts [s] (the window's ``after_s``).
    """

    q_start: np.ndarray
    qd_start: np.ndarray
    q_rest: np.ndarray
    coast_s: float
    line_s: float
    line_ratio: float
    duration_s: float
    start_s: float = 0.0

    @property
    def total_s(self) -> float:
        """The brake's start to rest [s]."""
        return self.coast_s + self.line_s + self.duration_s

    def turned(self, delta: float) -> Brake:
        """The same brake with joint 1 turned by ``delta`` [rad]."""
        q_s, q_f = self.q_start.copy(), self.q_rest.copy()
        q_s[0] += delta
        q_f[0] += delta
        return replace(self, q_start=q_s, q_rest=q_f)

    def mirrored(self, q_start: np.ndarray, q_rest: np.ndarray) -> Brake:
        """The same brake in the other shoulder posture, turned half a turn about the base: ``q_start``
        and ``q_rest`` mirrored with one shift of joint 3 (:meth:`flipopt.robot.model.RobotModel.shoulder_mirror`)."""
        return replace(self, q_start=np.asarray(q_start, dtype=float), qd_start=self.qd_start * SHOULDER_MIRROR_SIGNS,
                       q_rest=np.asarray(q_rest, dtype=float))

    def state(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(q, qd, qdd) at times ``t`` (N,) after the brake's start, each (N, 7); at rest after the end."""
        t = np.atleast_1d(np.asarray(t, dtype=float))[:, None]
        qd0, L, r = self.qd_start, self.line_s, self.line_ratio
        q_c = self.q_start + self.coast_s * qd0
        decel = (1.0 - r) / L  # of qd0 [1/s]
        u = np.clip(t - self.coast_s, 0.0, L)
        q_line = q_c + qd0 * (u - 0.5 * decel * u**2)
        q1 = q_c + qd0 * (L - 0.5 * decel * L**2)
        T = self.duration_s
        tau = np.clip((t - self.coast_s - L) / T, 0.0, 1.0)
        (h00, h10, h01), (d00, d10, d01), (s00, s10, s01) = hermite_basis(tau)
        m0 = T * r * qd0
        q_h = h00 * q1 + h10 * m0 + h01 * self.q_rest
        qd_h = (d00 * q1 + d10 * m0 + d01 * self.q_rest) / T
        qdd_h = (s00 * q1 + s10 * m0 + s01 * self.q_rest) / T**2
        coasting, on_line = t < self.coast_s, t < self.coast_s + L
        q = np.where(coasting, self.q_start + t * qd0, np.where(on_line, q_line, q_h))
        qd = np.where(coasting, qd0, np.where(on_line, qd0 * (1.0 - decel * u), qd_h))
        # at the end the Hermite's deceleration steps to zero: the end sample carries its left value
        qdd = np.where(coasting, 0.0, np.where(on_line, -decel * qd0, np.where(t > self.total_s, 0.0, qdd_h)))
        return q, qd, qdd


CLEARANCES = ("table", "fall column", "palm", "late flight", "fingers")
"""The kinds of clearance constraint, as :func:`add_brake` reports their rows: the held box and the wrist
above the table (:func:`add_table_clearance`), the hand at rest beside the box's fall column, the palm
plane, the late-flight sphere and the finger slab clear of the flying box."""


def add_table_clearance(opti: ca.Opti, kin: SymbolicKinematics, qk: ca.MX, T_link7_box: np.ndarray | ca.MX, box: Box,
                        table_height: float = 0.0) -> None:
    """Constraints: at configuration ``qk`` (symbolic) the held box's lowest corner is TABLE_CLEARANCE_M
    and the link-7 origin WRIST_CLEARANCE_M above the table. ``T_link7_box``: numeric or a parameter."""
    import casadi as ca

    T = T_link7_box if isinstance(T_link7_box, (ca.SX, ca.MX)) else ca.DM(T_link7_box)
    half = ca.DM(box.half_extents)
    p7, R7 = kin.frame_pose(qk, kin.robot.description.link7_frame)
    R_box = R7 @ T[:3, :3]
    centre_z = p7[2] + ca.dot(R7[2, :].T, T[:3, 3])
    lowest = centre_z - ca.sum1(half * ca.sqrt(R_box[2, :].T ** 2 + 1e-8))
    opti.subject_to(lowest >= table_height + TABLE_CLEARANCE_M)
    opti.subject_to(p7[2] >= table_height + WRIST_CLEARANCE_M)


@dataclass(frozen=True, eq=False)
class SymbolicBrake:
    """A :class:`Brake` as CasADi expressions from a symbolic start state ``(q, qd)`` (the release
    window's end, ``start_s`` after the release), coasting ``coast_s`` [s] first: its decision variables are
    ``q_rest`` (7), ``duration`` [s] and ``line_ratio`` [-]; made by :meth:`of`, constrained by
    :func:`add_brake`."""

    opti: ca.Opti
    q: ca.MX
    qd: ca.MX
    q_rest: ca.MX
    duration: ca.MX
    line_ratio: ca.MX
    start_s: float = 0.0
    coast_s: float = COAST_S

    @classmethod
    def of(cls, opti: ca.Opti, q: ca.MX, qd: ca.MX, start_s: float = 0.0, coast_s: float = COAST_S) -> SymbolicBrake:
        """New brake variables in ``opti`` from the state ``(q, qd)`` ``start_s`` [s] after the release,
        coasting ``coast_s`` [s] (:func:`release_coast_s`); constrain with :func:`add_brake`."""
        return cls(opti, q, qd, opti.variable(7), opti.variable(), opti.variable(), start_s, coast_s)

    @property
    def total(self) -> ca.MX:
        """The brake's start to rest [s] (symbolic)."""
        return self.coast_s + LINE_BRAKE_S + self.duration

    def line_start(self) -> ca.MX:
        """Configuration at the start of the Hermite (end of the coast and the line brake)."""
        return self.q + self.coast_s * self.qd + self.qd * LINE_BRAKE_S * 0.5 * (1 + self.line_ratio)

    def hermite(self, tau: _SymbolicTau) -> tuple[ca.MX, ca.MX, ca.MX]:
        """(q, qd, qdd) of the Hermite at ``tau`` in [0, 1] (numeric or symbolic)."""
        q1, T = self.line_start(), self.duration
        m0 = T * self.line_ratio * self.qd
        (h00, h10, h01), (d00, d10, d01), (s00, s10, s01) = hermite_basis(tau)
        return (h00 * q1 + h10 * m0 + h01 * self.q_rest, (d00 * q1 + d10 * m0 + d01 * self.q_rest) / T,
                (s00 * q1 + s10 * m0 + s01 * self.q_rest) / T**2)

    def arm_at(self, t: float | ca.MX) -> ca.MX:
        """Configuration ``t`` [s] after the release (coast, line brake, Hermite, then at rest), for ``t`` at
        or after the brake's start; ``t`` a number, or symbolic once past the line brake."""
        import casadi as ca

        if isinstance(t, (int, float)):
            if t < self.start_s - 1e-12:
                raise ValueError(f"arm_at({t}) is inside the release window (the brake starts at {self.start_s} s)")
        t = t - self.start_s
        q, qd, r, coast = self.q, self.qd, self.line_ratio, self.coast_s
        if isinstance(t, (int, float)) and t <= coast:
            return q + t * qd
        if isinstance(t, (int, float)) and t <= coast + LINE_BRAKE_S:
            u = t - coast
            return q + coast * qd + qd * (u - 0.5 * (1 - r) / LINE_BRAKE_S * u**2)
        if isinstance(t, (int, float)):
            return self.hermite(ca.fmin((t - coast - LINE_BRAKE_S) / self.duration, 1))[0]
        return self.hermite(ca.fmin(ca.fmax(t - coast - LINE_BRAKE_S, 0) / self.duration, 1))[0]

    def set_initial(self, q_rest: np.ndarray, duration_s: float, line_ratio: float = 0.5) -> None:
        """Warm start of the brake's variables."""
        self.opti.set_initial(self.q_rest, q_rest)
        self.opti.set_initial(self.duration, duration_s)
        self.opti.set_initial(self.line_ratio, line_ratio)

    def value(self, sol: ca.OptiSol) -> Brake:
        """The solved brake."""
        def vec(x: ca.MX) -> np.ndarray:
            return np.asarray(sol.value(x), dtype=float).ravel()

        return Brake(vec(self.q), vec(self.qd), vec(self.q_rest), self.coast_s, LINE_BRAKE_S,
                     float(sol.value(self.line_ratio)), float(sol.value(self.duration)), self.start_s)


@dataclass(frozen=True)
class BrakeLimits:
    """What the brake must respect: joint position bounds [rad] (7,), velocity and acceleration bounds
    [rad/s, rad/s^2] (7,) as planned (the margins applied), and the table height [m]."""

    lower: np.ndarray
    upper: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray
    table_height: float = 0.0


def add_brake(opti: ca.Opti, kin: SymbolicKinematics, brake: SymbolicBrake, launch: LaunchExpressions, box: Box,
              spin_axis: int, T_link7_box: np.ndarray | ca.MX, limits: BrakeLimits, *,
              in_flight_clearance: bool = True, min_duration_s: float = BRAKE_TIME_S[0],
              clearance_rows: dict[str, list[range]] | None = None) -> None:
    """Constrain ``brake`` (made by :meth:`SymbolicBrake.of` after a symbolic release state): within the
    limits and above the table along it, at rest at its end, and (``in_flight_clearance``) the hand clear
    of the box in flight (``launch``: the launch condition's expressions,
    :func:`flipopt.release.condition.add_launch_constraints`). ``spin_axis``: the box axis it spins
    about (the grip axis); ``T_link7_box``: the held box in the link-7 frame (numeric or a parameter).
    ``min_duration_s``: the Hermite's least duration [s] (BRAKE_TIME_S's unless a programme has
    measured a shorter one safe). ``clearance_rows``: where given, the rows in ``opti.g`` of each kind of
    clearance constraint are appended to it, as ranges under :data:`CLEARANCES`' names (``opt`` leaves
    some kinds' curvature out of IPOPT's Hessian, :data:`flipopt.planners.opt_key.EXACT_HESSIAN`)."""
    if not 0.0 < min_duration_s < BRAKE_TIME_S[1]:
        raise InvalidValueError(f"add_brake: min_duration_s must lie in (0, {BRAKE_TIME_S[1]}) s (the Hermite's "
                                f"longest), got {min_duration_s}")
    lo, hi, vmax, amax = limits.lower, limits.upper, limits.velocity, limits.acceleration
    opti.subject_to(opti.bounded(min_duration_s, brake.duration, BRAKE_TIME_S[1]))
    opti.subject_to(opti.bounded(0.0, brake.line_ratio, 1.0))
    opti.subject_to(opti.bounded(-amax, (1 - brake.line_ratio) / LINE_BRAKE_S * brake.qd, amax))
    samples = [brake.hermite(float(tau)) for tau in np.linspace(0.0, 1.0, BRAKE_SAMPLES)]
    for qk, _, ak in samples:
        opti.subject_to(opti.bounded(lo, qk, hi))
        opti.subject_to(opti.bounded(-amax, ak, amax))  # linear in tau: its ends bound it
    first = opti.ng if clearance_rows is not None else 0  # (opti.ng costs milliseconds: asked rarely)
    for qk, _, _ in samples:
        add_table_clearance(opti, kin, qk, T_link7_box, box, limits.table_height)
    if clearance_rows is not None:
        clearance_rows.setdefault("table", []).append(range(first, opti.ng))
    for tau in np.linspace(0.0, 1.0, BRAKE_VELOCITY_SAMPLES)[:-1]:  # at rest at the end
        opti.subject_to(opti.bounded(-vmax, brake.hermite(float(tau))[1], vmax))
    if in_flight_clearance:
        in_flight = {
            "fall column": lambda: _fall_clearance(opti, kin, brake, launch, box),
            "palm": lambda: _palm_clearance(opti, kin, brake, launch, box),
            "late flight": lambda: _late_flight_clearance(opti, kin, brake, launch, box),
            "fingers": lambda: _finger_clearance(opti, kin, brake, launch, box, spin_axis),
        }
        for kind, add in in_flight.items():
            first = opti.ng if clearance_rows is not None else 0
            add()
            if clearance_rows is not None:
                clearance_rows.setdefault(kind, []).append(range(first, opti.ng))


def _bounding_radius(box: Box) -> float:
    """Radius of a sphere about the box's centre of mass that holds the box [m]: its half diagonal plus
    the centre of mass's offset."""
    return 0.5 * float(np.linalg.norm(box.size)) + float(np.linalg.norm(box.com))


def _centre_at(launch: LaunchExpressions, t: float | ca.MX) -> ca.MX:
    """The box's centre of mass ``t`` after the release on its ballistic flight (symbolic) [m] (its
    centre for uniform density)."""
    import casadi as ca

    return launch.centre + launch.centre_velocity * t + 0.5 * ca.DM(GRAVITY) * t**2


def _palm_clearance(opti: ca.Opti, kin: SymbolicKinematics, brake: SymbolicBrake, launch: LaunchExpressions,
                    box: Box) -> None:
    """The box (ballistic centre, steady spin about its grip axis) stays in front of the palm plane at
    PALM_CHECK_S after the release, the arm on its brake."""
    import casadi as ca

    robot = kin.robot
    palm_behind = GripperGeometry.of(robot).palm_behind_tcp
    half = ca.DM(box.half_extents)
    n, s = launch.spin_axis, launch.spin
    K = ca.skew(n)
    tcp = robot.description.tcp_frame
    for t in PALM_CHECK_S:
        p, R = kin.frame_pose(brake.arm_at(t), tcp)
        z = R[:, 2]
        Rt = (ca.DM.eye(3) + ca.sin(s * t) * K + (1 - ca.cos(s * t)) * (K @ K)) @ launch.R_world_box
        # the box's half-extent along z (from its centre of mass: plus the offset's length)
        extent = ca.sum1(half * ca.sqrt((Rt.T @ z) ** 2 + 1e-8)) + float(np.linalg.norm(box.com))
        gap = ca.dot(_centre_at(launch, t) - (p - palm_behind * z), z) - extent
        opti.subject_to(gap >= PALM_CLEARANCE_M + PALM_RETREAT_M_S * t)


def finger_opening(gripper: GripperGeometry, width: float) -> tuple[float, float]:
    """The finger gap [m] commanded while the box of ``width`` [m] across the pads is held (the squeeze
    below its width) and the one the fingers open to after the release."""
    return width - SQUEEZE_M, min(gripper.stroke, width + 0.03)


def fingers_clear_s(gripper: GripperGeometry, width: float) -> float:
    """How long after the release [s] the opening fingers (at the gripper's own speed, from the squeezed
    gap) stand FINGER_MARGIN_M outside the faces of a box of ``width`` [m] on both sides; inf where they
    never open that far."""
    closed, opened = finger_opening(gripper, width)
    needed = width + 2 * FINGER_MARGIN_M
    return math.inf if opened < needed else (needed - closed) / (2 * gripper.finger_speed)


def finger_check_times(gripper: GripperGeometry, width: float) -> tuple[tuple[float, ...], tuple[float, ...]]:
    """The times after the release [s] at which the fingers' points are checked against the slab of a box
    of ``width`` [m] (:func:`_finger_clearance`): (sliding, clear). Fingers that open fast (clear of the
    faces by FINGER_CHECK_S's first time: the WSG-50's, in 14 ms) are checked clear of the slab at
    FINGER_CHECK_S, and none slide. A slow hand's fingers (the Franka Hand's 0.05 m/s need 0.12 s) cannot
    clear it that soon whatever the arm does: the same checks start at the first 10 ms after they can
    (as many, as far apart), and at the times of FINGER_CHECK_S before that the hand slides along the
    box's faces (:func:`_finger_clearance`)."""
    clear_s = fingers_clear_s(gripper, width)
    if clear_s <= FINGER_CHECK_S[0] or not math.isfinite(clear_s):
        return (), FINGER_CHECK_S
    shift = math.ceil((clear_s - FINGER_CHECK_S[0]) / 0.01 + 1e-9) * 0.01
    clear = tuple(round(t + shift, 2) for t in FINGER_CHECK_S)
    return tuple(t for t in FINGER_CHECK_S if t < clear[0]), clear


def _finger_clearance(opti: ca.Opti, kin: SymbolicKinematics, brake: SymbolicBrake, launch: LaunchExpressions,
                      box: Box, spin_axis: int) -> None:
    """Each finger's points (palm to tip, both edges of its width) stay on their own side of the slab
    ``|(p - c) . n| <= W/2`` that the box, spinning about its grip axis ``n``, occupies, at the clear times
    of :func:`finger_check_times` after the release; the fingers open at the gripper's speed meanwhile.
    At its sliding times (a slow hand's, before its fingers can clear the faces) no finger point goes
    further into the slab than the pads held the box (half the squeezed gap from its middle): the hand
    moves away from the box along its faces, its fingers' opening the only room it has to turn or shift
    across them."""
    import casadi as ca

    robot = kin.robot
    gripper = GripperGeometry.of(robot)
    n = launch.spin_axis
    width = float(box.size[spin_axis])
    closed, opened = finger_opening(gripper, width)
    # the slab's middle is the box's centre, c_s behind the flying centre of mass along n (R c . n = c_s
    # while the box turns about n)
    com_along_n = float(box.com[spin_axis])
    tcp = robot.description.tcp_frame
    edge = 0.5 * gripper.finger_width
    sliding, clear = finger_check_times(gripper, width)
    # the tcp frame's y axis is the closing axis, +-n (sign fixed by the grasp)
    for t in sliding + clear:
        p, R = kin.frame_pose(brake.arm_at(t), tcp)
        centre = _centre_at(launch, t) - com_along_n * n if com_along_n else _centre_at(launch, t)
        half_gap = 0.5 * min(opened, closed + 2 * gripper.finger_speed * t)
        side = ca.sign(ca.dot(R[:, 1], n))
        least = 0.5 * closed if t in sliding else 0.5 * width + FINGER_MARGIN_M
        for y in (half_gap, -half_gap):
            for x in (-edge, edge):
                for z in (-gripper.palm_behind_tcp, gripper.fingertip_beyond_tcp):
                    point = p + R @ ca.DM([x, y, z])
                    s_n = ca.dot(point - centre, n) * side * (1 if y > 0 else -1)
                    opti.subject_to(s_n >= least)


def hand_points(kin: SymbolicKinematics, qk: ca.MX) -> tuple[ca.MX, ca.MX, ca.MX, ca.MX, ca.MX]:
    """Symbolic world points of the hand at ``qk``: link-7 origin, flange, palm, tcp, fingertips."""
    robot = kin.robot
    gripper = GripperGeometry.of(robot)
    p_tcp, R_tcp = kin.frame_pose(qk, robot.description.tcp_frame)
    p7, _ = kin.frame_pose(qk, robot.description.link7_frame)
    palm = p_tcp - gripper.palm_behind_tcp * R_tcp[:, 2]
    return (p7, 0.5 * (p7 + palm), palm, p_tcp, p_tcp + gripper.fingertip_beyond_tcp * R_tcp[:, 2])


def _late_flight_clearance(opti: ca.Opti, kin: SymbolicKinematics, brake: SymbolicBrake, launch: LaunchExpressions,
                           box: Box) -> None:
    """From LATE_FLIGHT_FROM_S to first contact, the hand stays clear of the box's bounding sphere.
    (Only where the flight lasts that long: the constraint is switched off smoothly before.)"""
    import casadi as ca

    radius = _bounding_radius(box) + FALL_CLEARANCE_M
    t0, tf = LATE_FLIGHT_FROM_S, launch.flight_time
    for j in range(1, LATE_FLIGHT_SAMPLES + 1):
        t = t0 + (tf - t0) * j / LATE_FLIGHT_SAMPLES
        centre = _centre_at(launch, t)
        for point in hand_points(kin, brake.arm_at(t)):
            opti.subject_to(ca.sumsqr(point - centre) - radius**2 + 10.0 * ca.fmax(0, t0 - t) >= 0)


def _fall_clearance(opti: ca.Opti, kin: SymbolicKinematics, brake: SymbolicBrake, launch: LaunchExpressions,
                    box: Box) -> None:
    """The hand at rest after the brake stands clear of the box's fall column."""
    import casadi as ca

    radius = _bounding_radius(box) + FALL_CLEARANCE_M
    for point in hand_points(kin, brake.q_rest):
        opti.subject_to(ca.sumsqr(point[:2] - launch.centre[:2]) >= radius**2)
