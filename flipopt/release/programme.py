"""The release-state programme: a release configuration and joint velocity within the limits that give
the held box a release state landing in the window, on either end.

A small CasADi/IPOPT programme over the release state alone (q, qd, flight time) with the launch
condition of :mod:`flipopt.release.condition`, velocity limits scaled by the planning margin, and room
around q for a straight joint-space run-up and follow-through at the acceleration limits (the paper's
"follow-through" before the release), along which the box stays above the table, and a brake after it
(:class:`Brake`: a short coast at the release velocity, a straight-line deceleration while the fingers
open, then a cubic Hermite to rest at a configuration the programme chooses) that keeps the hand clear of the box in flight. Costs:
impact speed (the landing tolerates more tilt error at low impact speed), the horizontal speed (it
topples landings), then spin (a slower spin tolerates more timing error); or, for the envelope (:mod:`flipopt.release.envelope`), the largest
rotation in the air.

Both landing ends (:data:`flipopt.release.condition.LANDING_ENDS`) are one built programme with the end
as a parameter; :meth:`ReleaseProgramme.solve` solves both and keeps the better.

The release state does not depend on where the box lay: the sequential planners (``ik``, ``ruckig``,
``drake-kto``) take it through :func:`flipopt.release.targets.find_release_target`, which turns it about
the base axis (joint 1) towards the box, and ``opt`` starts its whole-trajectory programme on its end.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from flipopt.errors import InfeasibleFlipError
from flipopt.interrupts import raise_if_interrupted
from flipopt.release.condition import LANDING_ENDS, LaunchGeometry, add_launch_constraints

RUN_UP_SLACK = 1.15
"""Run-up and follow-through are this much longer than uniform acceleration at the limit needs."""

POSITION_MARGIN_RAD = 0.03
"""Release configuration and its run-up stay this far inside the position limits [rad]."""

N_STARTS = 8
"""Seeded starting points of the release programme per landing end, at most (the best solution is kept)."""

CANDIDATES = 6
"""Best distinct optima of the core programme (per end) that start the full programme."""

STOP_AFTER_REPEATS = 3
"""An end's starts stop once this many of them have reached its best cost (within SAME_COST): quarter
flips' starts all reach one optimum, half flips' spread over several."""

SAME_COST = 1e-3
"""Relative difference of two costs taken as the same optimum."""

HORIZONTAL_SPEED_WEIGHT = 1e3
"""Weight of the box centre's horizontal speed^2 at release in the cost [s^2/m^2], beside impact speed^2
(weight 1): within its 0.01 m/s bound per axis the speed was otherwise free, and half flips released at
0.014-0.02 m/s with the centre moving towards the side the box leans to tipped back (12 of 12 above
0.010 m/s along that side, against 5 of 17 below; perception in the loop)."""

POSTURE_WEIGHT = 1e-3
"""Weight of the release posture's distance from the home configuration (joints 2-7) in the cost
[1/rad^2]. The box's release state leaves the arm's posture nearly free, and the seeded starts found
postures of equal cost as different as joint 2 at +1.71 and -1.46 rad; the one reaching back over the
arm stood 2 of 7 perception-noise seeds that the one near home stood 7 of 7 (quarter flips)."""

RUN_UP_SAMPLES = (0.25, 0.5, 0.75, 1.0)
"""Fractions of the straight run-up at which the table clearance is imposed."""

TABLE_CLEARANCE_M = 0.02
"""Least height of the box's lowest point above the table along the run-up and follow-through [m].
Imposed on the run-up and the brake. A straight low run-up without it drove the box 5-87 mm into the
table on long flips (NOTES.md)."""

VELOCITY_ROUND_OFF = 1e-6
"""The release velocity stays this fraction inside the scaled velocity limits, so that a retiming that
holds it exactly (TOPP-RA, Ruckig) does not step over a limit by round-off."""

WRIST_CLEARANCE_M = 0.10
"""Least height of the link-7 origin above the table along the run-up and the brake [m]."""

COAST_S = 0.0
"""How long the joints keep the release velocity before braking [s]. None: the brake slows along the
release velocity from the release on, as `ik`'s time-optimal follow-through did before (200/200 quarter
flips). A 15 ms coast (what `opt` holds) stood 2 of 7 perception-noise seeds that no coast stood 3-7 of 7."""

LINE_BRAKE_S = 0.04
"""After the coast the joints first decelerate along the release velocity (a straight joint-space line,
so the hand slows within the box's plane of motion: the pads slide along its faces instead of closing on
them) for this long [s], while the fingers finish opening; then the Hermite takes the arm anywhere.
A Hermite straight after the coast swung the pads into the box: quarter flips landed 1-2 deg short."""

BRAKE_SAMPLES = 9
"""Points of the brake's Hermite at which the position limits and the table clearance are imposed."""

BRAKE_VELOCITY_SAMPLES = 41
"""Points of the brake's Hermite at which the velocity limits are imposed: the velocity is quadratic in
time, so between points 1/40 apart it can exceed them by at most a few 1e-4 of its range (with 9 points
quarter flips reached 0.914 of the limits against a 0.9 margin)."""

BRAKE_TIME_S = (0.1, 2.0)
"""Bounds of the brake's duration after the coast [s]."""

PALM_CLEARANCE_M = 0.01
"""Least distance of the flying, spinning box from the palm plane while it leaves the hand [m]; it grows
by PALM_RETREAT_M_S, so that the constraint holds between its samples too."""

PALM_RETREAT_M_S = 0.1
"""How fast the required palm clearance grows after the release [m/s]."""

PALM_CHECK_S = tuple(round(0.02 * k, 2) for k in range(1, 13))
"""Times after the release at which the palm clearance is imposed [s] (0.02-0.24 s). With checks only
up to 0.2 s, a brake that dwelt near the box let its end strike the flange 0.22 s after a half-flip
release; before any check it struck at 0.15 s."""

FINGER_CHECK_S = tuple(round(0.03 + 0.02 * k, 2) for k in range(12))
"""Times after the release (0.03-0.25 s) at which the fingers must stay outside the slab the spinning box
sweeps along its grip axis [s]. The box spins about that axis, so it stays within +-W/2 along it; fingers
that move or tilt into the slab strike it (a Hermite brake let a finger strike half-flip boxes 0.12 s
after the release, and they landed 4-14 deg short)."""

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


def add_table_clearance(opti, kin, qk, T_link7_box, box, table_height: float = 0.0) -> None:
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
class ReleaseTarget:
    """A release the arm can make within its limits.

    Attributes:
        q, qd: release configuration [rad] and joint velocity [rad/s], (7,).
        rotation: the box's rotation in the air, release to contact [rad].
        run_up_time: time to reach qd from rest (and to stop from it) at the scaled acceleration limits
            along a straight joint-space line [s].
        centre, centre_velocity, omega: the box at release (world frame) [m, m/s, rad/s].
        flight_time: release to the aimed contact [s]; impact_speed [m/s]; spin [rad/s].
        velocity_ratio: largest |qd_i| / published limit_i [-].
        iterations, status: the solver's.
        end: the landing end (+1 or -1, :data:`flipopt.release.condition.LANDING_ENDS`).
        cost: the programme's objective at the solution [-].
        half_turns: k of the programme that found it (upright at ``phi = k pi``); with ``end`` it names the
            end that lands (programmes of k and k + 1 land the same end with opposite ``end``).
        brake: the motion after the release, to rest (:class:`Brake`).
    """

    q: np.ndarray
    qd: np.ndarray
    rotation: float
    run_up_time: float
    centre: np.ndarray
    centre_velocity: np.ndarray
    omega: np.ndarray
    flight_time: float
    impact_speed: float
    spin: float
    velocity_ratio: float
    iterations: int
    status: str
    end: int = 1
    cost: float = math.nan
    half_turns: int = 1
    brake: "Brake | None" = None

    def turned(self, delta: float) -> "ReleaseTarget":
        """The same release turned by ``delta`` [rad] about the base axis (joint 1 moves by delta)."""
        c, s = math.cos(delta), math.sin(delta)
        Rz = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
        q = self.q.copy()
        q[0] += delta
        brake = None if self.brake is None else self.brake.turned(delta)
        return replace(self, q=q, centre=Rz @ self.centre, centre_velocity=Rz @ self.centre_velocity,
                       omega=Rz @ self.omega, brake=brake)


def hermite_basis(tau):
    """Cubic Hermite basis (h00, h10, h01) and its first and second derivatives in tau, for a curve from
    (p0, m0) to (p1, 0): ``p(tau) = h00 p0 + h10 m0 + h01 p1`` (works on floats, arrays and CasADi)."""
    t2, t3 = tau * tau, tau * tau * tau
    value = (2 * t3 - 3 * t2 + 1, t3 - 2 * t2 + tau, -2 * t3 + 3 * t2)
    first = (6 * t2 - 6 * tau, 3 * t2 - 4 * tau + 1, -6 * t2 + 6 * tau)
    second = (12 * tau - 6, 6 * tau - 4, -12 * tau + 6)
    return value, first, second


@dataclass(frozen=True, eq=False)
class Brake:
    """The motion after the release, in three pieces (times from the release [s], joints [rad]):
    ``coast_s`` at the release velocity; ``line_s`` decelerating uniformly along it to
    ``line_ratio * qd_release`` (a straight joint-space line); then a cubic Hermite from there to rest at
    ``q_rest`` over ``duration_s``.

    Attributes:
        q_release, qd_release: the release state (7,); q_rest: where the arm stops (7,).
        coast_s, line_s, line_ratio, duration_s: as above ([s], [s], [-], [s]).
    """

    q_release: np.ndarray
    qd_release: np.ndarray
    q_rest: np.ndarray
    coast_s: float
    line_s: float
    line_ratio: float
    duration_s: float

    @property
    def total_s(self) -> float:
        """Release to rest [s]."""
        return self.coast_s + self.line_s + self.duration_s

    def turned(self, delta: float) -> "Brake":
        q_r, q_f = self.q_release.copy(), self.q_rest.copy()
        q_r[0] += delta
        q_f[0] += delta
        return replace(self, q_release=q_r, q_rest=q_f)

    def state(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(q, qd, qdd) at times ``t`` (N,) after the release, each (N, 7); at rest after the end."""
        t = np.atleast_1d(np.asarray(t, dtype=float))[:, None]
        qd0, L, r = self.qd_release, self.line_s, self.line_ratio
        q_c = self.q_release + self.coast_s * qd0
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
        q = np.where(coasting, self.q_release + t * qd0, np.where(on_line, q_line, q_h))
        qd = np.where(coasting, qd0, np.where(on_line, qd0 * (1.0 - decel * u), qd_h))
        # at the end the Hermite's deceleration steps to zero: the end sample carries its left value
        qdd = np.where(coasting, 0.0, np.where(on_line, -decel * qd0, np.where(t > self.total_s, 0.0, qdd_h)))
        return q, qd, qdd


class ReleaseProgramme:
    """The release-state programme for one box, flip, grasp frame and set of margins (built once).

    Args:
        robot: the robot model; box, spec: the box and the flip (:class:`flipopt.physics.FlipSpec`).
        T_link7_box: the box in the link-7 frame while held [4x4]; spin_axis: the grip axis (box axis).
        table_height: [m]; velocity_margin, acceleration_margin: fractions of the limits planned for.
        maximise_rotation: maximise the in-air rotation (any release angle about the spin axis) instead
            of landing ``spec``.
    """

    def __init__(self, robot, box, spec, T_link7_box, spin_axis: int, *, table_height: float = 0.0,
                 velocity_margin: float = 0.9, acceleration_margin: float = 0.9, maximise_rotation: bool = False,
                 in_flight_clearance: bool = True):
        import casadi as ca

        self._args = (robot, box, spec, T_link7_box, spin_axis)
        self._kwargs = dict(table_height=table_height, velocity_margin=velocity_margin,
                            acceleration_margin=acceleration_margin, maximise_rotation=maximise_rotation)
        self.in_flight_clearance = in_flight_clearance
        self._core: ReleaseProgramme | None = None

        from flipopt.robot.symbolic import SymbolicKinematics

        self.robot, self.spec, self.box = robot, spec, box
        self.velocity_margin, self.acceleration_margin = velocity_margin, acceleration_margin
        lim = robot.limits
        kin = SymbolicKinematics(robot)
        self.geometry = LaunchGeometry.of(box, spec, T_link7_box, spin_axis, table_height)
        opti = ca.Opti()
        q, qd, t_run = opti.variable(7), opti.variable(7), opti.variable()
        q_rest, t_brake, line_ratio = opti.variable(7), opti.variable(), opti.variable()
        end = opti.parameter()
        # maximising the rotation: any release angle about the spin axis (k = 1, phi0 = 0, wide band)
        band = math.pi - 0.05 if maximise_rotation else None
        launch = add_launch_constraints(opti, kin, q, qd, self.geometry, end=end,
                                        **({"angle_band": band} if band else {}))
        vmax = lim.velocity * velocity_margin * (1.0 - VELOCITY_ROUND_OFF)
        amax = lim.acceleration * acceleration_margin
        lo, hi = lim.lower + POSITION_MARGIN_RAD, lim.upper - POSITION_MARGIN_RAD
        opti.subject_to(opti.bounded(-vmax, qd, vmax))
        # the straight run-up from rest, before the release
        opti.subject_to(t_run * amax >= qd)
        opti.subject_to(t_run * amax >= -qd)
        run_up = 0.5 * RUN_UP_SLACK * t_run * qd
        for position in (q, q - run_up):
            opti.subject_to(opti.bounded(lo, position, hi))
        for f in RUN_UP_SAMPLES:
            self._table_clearance(opti, kin, q - f * run_up, table_height)
        # the brake after it: coast, then a Hermite to rest at q_rest, within the limits and above the table
        opti.subject_to(opti.bounded(*BRAKE_TIME_S, t_brake))
        opti.subject_to(opti.bounded(0.0, line_ratio, 1.0))
        opti.subject_to(opti.bounded(-amax, (1 - line_ratio) / LINE_BRAKE_S * qd, amax))
        self._brake = (q, qd, q_rest, t_brake, line_ratio)
        for tau in np.linspace(0.0, 1.0, BRAKE_SAMPLES):
            qk, _, ak = self._brake_state(float(tau))
            opti.subject_to(opti.bounded(lo, qk, hi))
            opti.subject_to(opti.bounded(-amax, ak, amax))  # linear in tau: its ends bound it
            self._table_clearance(opti, kin, qk, table_height)
        for tau in np.linspace(0.0, 1.0, BRAKE_VELOCITY_SAMPLES)[:-1]:  # at rest at the end
            opti.subject_to(opti.bounded(-vmax, self._brake_state(float(tau))[1], vmax))
        if in_flight_clearance:
            self._fall_clearance(opti, kin, q_rest, launch)
            self._palm_clearance(opti, kin, launch)
            self._late_flight_clearance(opti, kin, launch)
            self._finger_clearance(opti, kin, launch)
        # joint 1 is turned towards the box afterwards: keep the release near its middle
        opti.subject_to(opti.bounded(-math.pi / 2, q[0], math.pi / 2))
        horizontal2 = launch.centre_velocity[0] ** 2 + launch.centre_velocity[1] ** 2
        impact_speed2 = launch.impact_vz**2 + horizontal2
        from flipopt.robot.model import HOME_Q

        regulariser = (1e-3 * ca.sumsqr(qd / lim.velocity) + 1e-2 * (t_run + t_brake)
                       + POSTURE_WEIGHT * ca.sumsqr(q[1:] - ca.DM(HOME_Q[1:])))
        if maximise_rotation:
            opti.minimize(-launch.spin * launch.flight_time + regulariser)
        else:
            opti.minimize(impact_speed2 + 0.05 * launch.spin**2 + HORIZONTAL_SPEED_WEIGHT * horizontal2 + regulariser)
        opti.solver("ipopt", {"print_time": False, "expand": True}, {"print_level": 0, "sb": "yes", "max_iter": 400})
        self._opti, self._q, self._qd, self._t_run, self._launch, self._end = opti, q, qd, t_run, launch, end
        self._q_rest, self._t_brake, self._line_ratio = q_rest, t_brake, line_ratio
        self._lim = lim

    def _line_start(self):
        """Symbolic configuration at the start of the Hermite (end of the coast and the line brake)."""
        q, qd, _, _, r = self._brake
        return q + COAST_S * qd + qd * LINE_BRAKE_S * 0.5 * (1 + r)

    def _brake_state(self, tau):
        """Symbolic (q, qd, qdd) of the brake's Hermite at ``tau`` in [0, 1] (numeric or symbolic)."""
        _, qd, q_rest, T, r = self._brake
        q1 = self._line_start()
        m0 = T * r * qd
        (h00, h10, h01), (d00, d10, d01), (s00, s10, s01) = hermite_basis(tau)
        return (h00 * q1 + h10 * m0 + h01 * q_rest, (d00 * q1 + d10 * m0 + d01 * q_rest) / T,
                (s00 * q1 + s10 * m0 + s01 * q_rest) / T**2)

    def _arm_at(self, t: float):
        """Symbolic configuration ``t`` [s] after the release (coast, line brake, Hermite, then at rest)."""
        import casadi as ca

        q, qd, _, T, r = self._brake
        if t <= COAST_S:
            return q + t * qd
        if t <= COAST_S + LINE_BRAKE_S:
            u = t - COAST_S
            return q + COAST_S * qd + qd * (u - 0.5 * (1 - r) / LINE_BRAKE_S * u**2)
        return self._brake_state(ca.fmin((t - COAST_S - LINE_BRAKE_S) / T, 1))[0]

    def _table_clearance(self, opti, kin, qk, table_height: float) -> None:
        """The held box's lowest corner and the wrist above the table at configuration ``qk``."""
        add_table_clearance(opti, kin, qk, self.geometry.T_link7_box, self.box, table_height)

    def _palm_clearance(self, opti, kin, launch) -> None:
        """The box (ballistic centre, steady spin about its grip axis) stays in front of the palm plane at
        PALM_CHECK_S after the release, the arm on its brake."""
        import casadi as ca

        from flipopt.grasp import GripperGeometry

        palm_behind = GripperGeometry.of(self.robot).palm_behind_tcp
        half = ca.DM(self.box.half_extents)
        n, s = launch.spin_axis, launch.spin
        K = ca.skew(n)
        g = ca.DM([0.0, 0.0, -9.81])
        tcp = self.robot.description.tcp_frame
        for t in PALM_CHECK_S:
            p, R = kin.frame_pose(self._arm_at(t), tcp)
            z = R[:, 2]
            Rt = (ca.DM.eye(3) + ca.sin(s * t) * K + (1 - ca.cos(s * t)) * (K @ K)) @ launch.R_world_box
            centre = launch.centre + launch.centre_velocity * t + 0.5 * g * t**2
            extent = ca.sum1(half * ca.sqrt((Rt.T @ z) ** 2 + 1e-8))  # the box's half-extent along z
            opti.subject_to(ca.dot(centre - (p - palm_behind * z), z) - extent >= PALM_CLEARANCE_M + PALM_RETREAT_M_S * t)

    def _finger_clearance(self, opti, kin, launch) -> None:
        """Each finger's points (palm to tip, both edges) stay on their own side of the slab
        ``|(p - c) . n| <= W/2`` that the box, spinning about its grip axis ``n``, occupies, at
        FINGER_CHECK_S after the release; the fingers open at the gripper's speed meanwhile."""
        import casadi as ca

        from flipopt.grasp import SQUEEZE_M, GripperGeometry

        gripper = GripperGeometry.of(self.robot)
        width = float(self.box.size[self.geometry.spin_axis])
        closed, opened = width - SQUEEZE_M, min(gripper.stroke, width + 0.03)
        g = ca.DM([0.0, 0.0, -9.81])
        n = launch.spin_axis
        tcp = self.robot.description.tcp_frame
        # the tcp frame's y axis is the closing axis, +-n (sign fixed by the grasp)
        for t in FINGER_CHECK_S:
            p, R = kin.frame_pose(self._arm_at(t), tcp)
            centre = launch.centre + launch.centre_velocity * t + 0.5 * g * t**2
            half_gap = 0.5 * min(opened, closed + 2 * gripper.finger_speed * t)
            side = ca.sign(ca.dot(R[:, 1], n))
            for y in (half_gap, -half_gap):
                for x in (-0.015, 0.015):
                    for z in (-gripper.palm_behind_tcp, gripper.fingertip_beyond_tcp):
                        point = p + R @ ca.DM([x, y, z])
                        s_n = ca.dot(point - centre, n) * side * (1 if y > 0 else -1)
                        opti.subject_to(s_n >= 0.5 * width + FINGER_MARGIN_M)

    def _hand_points(self, kin, qk) -> tuple:
        """Symbolic world points of the hand at ``qk``: link-7 origin, tcp, fingertips, palm."""
        from flipopt.grasp import GripperGeometry

        gripper = GripperGeometry.of(self.robot)
        p_tcp, R_tcp = kin.frame_pose(qk, self.robot.description.tcp_frame)
        p7, _ = kin.frame_pose(qk, self.robot.description.link7_frame)
        palm = p_tcp - gripper.palm_behind_tcp * R_tcp[:, 2]
        return (p7, 0.5 * (p7 + palm), palm, p_tcp, p_tcp + gripper.fingertip_beyond_tcp * R_tcp[:, 2])

    def _late_flight_clearance(self, opti, kin, launch) -> None:
        """From LATE_FLIGHT_FROM_S to first contact, the hand stays clear of the box's bounding sphere.
        (Only where the flight lasts that long: the constraint is switched off smoothly before.)"""
        import casadi as ca

        T = self._brake[3]
        radius = 0.5 * float(np.linalg.norm(self.box.size)) + FALL_CLEARANCE_M
        g = ca.DM([0.0, 0.0, -9.81])
        t0, tf = LATE_FLIGHT_FROM_S, launch.flight_time
        for j in range(1, LATE_FLIGHT_SAMPLES + 1):
            t = t0 + (tf - t0) * j / LATE_FLIGHT_SAMPLES
            qk = self._brake_state(ca.fmin(ca.fmax(t - COAST_S - LINE_BRAKE_S, 0) / T, 1))[0]
            centre = launch.centre + launch.centre_velocity * t + 0.5 * g * t**2
            for point in self._hand_points(kin, qk):
                opti.subject_to(ca.sumsqr(point - centre) - radius**2 + 10.0 * ca.fmax(0, t0 - t) >= 0)

    def _fall_clearance(self, opti, kin, q_rest, launch) -> None:
        """The hand at rest after the brake (``q_rest``) stands clear of the box's fall column."""
        import casadi as ca

        radius = 0.5 * float(np.linalg.norm(self.box.size)) + FALL_CLEARANCE_M
        for point in self._hand_points(kin, q_rest):
            opti.subject_to(ca.sumsqr(point[:2] - launch.centre[:2]) >= radius**2)

    @property
    def opti(self):
        """The CasADi ``Opti`` problem (for inspection in tests)."""
        return self._opti

    def solve(self, n_starts: int = N_STARTS, seed: int = 0, ends: tuple[int, ...] = LANDING_ENDS) -> ReleaseTarget:
        """The best release over both landing ends and ``n_starts`` seeded starting points for each.

        With the in-flight clearances, in two stages: the seeded starts solve the programme without them
        (the core: launch, limits, run-up and brake above the table; a fifth of the cost), and the
        CANDIDATES best distinct core optima of each end start the full programme; seeded starts of the
        full programme only if none of those converges.

        Raises:
            InfeasibleFlipError: no start converged for any end; the message names the flip and the solver.
        """
        statuses: list[str] = []
        best: ReleaseTarget | None = None
        relaxed_feasible = True
        if self.in_flight_clearance:
            core = self._core_programme()
            relaxed_feasible = False
            for end in ends:
                starts = core._seeded(end, n_starts, seed, statuses)[:CANDIDATES]
                relaxed_feasible = relaxed_feasible or bool(starts)
                for start in starts:
                    target = self._solve_from(end, start.q, start.qd, start.run_up_time / RUN_UP_SLACK,
                                              start.flight_time, start.brake.q_rest, start.brake.duration_s)
                    if isinstance(target, str):
                        statuses.append(target)
                    elif best is None or target.cost < best.cost:
                        best = target
        if best is None and relaxed_feasible:  # the core is a relaxation: where it has no optimum, neither has this
            for end in ends:
                found = self._seeded(end, n_starts, seed, statuses)
                if found and (best is None or found[0].cost < best.cost):
                    best = found[0]
        if best is None:
            raise InfeasibleFlipError(
                f"no release within the limits lands the {self.spec.turn} flip on either end (solver: "
                f"{', '.join(sorted(set(statuses)))})"
            )
        return best

    def _core_programme(self) -> "ReleaseProgramme":
        if self._core is None:
            self._core = ReleaseProgramme(*self._args, **self._kwargs, in_flight_clearance=False)
        return self._core

    def _seeded(self, end: int, n_starts: int, seed: int, statuses: list[str]) -> list[ReleaseTarget]:
        """Distinct converged optima from seeded starts on one end, best first; an end's starts stop once
        STOP_AFTER_REPEATS of them have reached its best cost."""
        rng = np.random.default_rng(seed + (0 if end > 0 else 7919))
        found: list[ReleaseTarget] = []
        repeats = 0
        for _ in range(n_starts):
            q0 = rng.uniform(0.6 * self._lim.lower, 0.6 * self._lim.upper)
            qd0 = rng.uniform(-0.5, 0.5, 7) * self._lim.velocity
            target = self._solve_from(end, q0, qd0, 0.3, 0.4, q0 + 0.15 * qd0, 0.3)
            if isinstance(target, str):
                statuses.append(target)
                continue
            same = [f for f in found if abs(target.cost - f.cost) <= SAME_COST * abs(f.cost)]
            if not same:
                found.append(target)
            found.sort(key=lambda f: f.cost)
            if abs(target.cost - found[0].cost) <= SAME_COST * abs(found[0].cost):
                repeats += 1
                if repeats >= STOP_AFTER_REPEATS:
                    break
        return found

    def solve_from(self, start: ReleaseTarget) -> ReleaseTarget:
        """Solve from ``start`` (the end it lands, its configuration, velocities and timing): continuation.

        Raises:
            InfeasibleFlipError: IPOPT did not converge from there.
        """
        end = start.end * (-1) ** (self.geometry.k - start.half_turns)  # the same physical end in this programme
        brake = start.brake
        q_rest = start.q + 0.15 * start.qd if brake is None else brake.q_rest
        result = self._solve_from(end, start.q, start.qd, start.run_up_time / RUN_UP_SLACK, start.flight_time,
                                  q_rest, 0.3 if brake is None else brake.duration_s)
        if isinstance(result, str):
            raise InfeasibleFlipError(f"the release programme did not converge from the given start ({result})")
        return result

    def _solve_from(self, end: int, q0, qd0, t_run0: float, flight_time0: float, q_rest0,
                    t_brake0: float) -> ReleaseTarget | str:
        """One IPOPT run; the target, or IPOPT's status where it failed."""
        opti = self._opti
        opti.set_value(self._end, end)
        opti.set_initial(self._q_rest, q_rest0)
        opti.set_initial(self._t_brake, t_brake0)
        opti.set_initial(self._line_ratio, 0.5)
        opti.set_initial(self._q, q0)
        opti.set_initial(self._qd, qd0)
        opti.set_initial(self._t_run, t_run0)
        opti.set_initial(self._launch.flight_time, flight_time0)
        try:
            sol = opti.solve()
        except RuntimeError:
            raise_if_interrupted()  # IPOPT reports Ctrl-C as a failed solve
            return str(opti.stats()["return_status"])
        return self._target(sol, end)

    def _target(self, sol, end: int) -> ReleaseTarget:
        L = self._launch
        vc = np.asarray(sol.value(L.centre_velocity)).ravel()
        qd = np.asarray(sol.value(self._qd)).ravel()
        impact = math.hypot(float(sol.value(L.impact_vz)), math.hypot(vc[0], vc[1]))
        stats = self._opti.stats()
        q = np.asarray(sol.value(self._q)).ravel()
        brake = Brake(q, qd, np.asarray(sol.value(self._q_rest)).ravel(), COAST_S, LINE_BRAKE_S,
                      float(sol.value(self._line_ratio)), float(sol.value(self._t_brake)))
        return ReleaseTarget(
            q=q, qd=qd, brake=brake,
            rotation=float(sol.value(L.spin * L.flight_time)), run_up_time=RUN_UP_SLACK * float(sol.value(self._t_run)),
            centre=np.asarray(sol.value(L.centre)).ravel(), centre_velocity=vc,
            omega=np.asarray(sol.value(L.omega)).ravel(), flight_time=float(sol.value(L.flight_time)),
            impact_speed=impact, spin=float(sol.value(L.spin)),
            velocity_ratio=float(np.max(np.abs(qd) / self._lim.velocity)),
            iterations=int(stats["iter_count"]), status=str(stats["return_status"]), end=int(end),
            cost=float(sol.value(self._opti.f)), half_turns=self.geometry.k,
        )
