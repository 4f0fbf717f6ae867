"""The release window: for the last 10 ms before the release the joints keep one constant
acceleration, chosen so that the held box moves as close to its own free flight as the limits allow.

Why: the fingers never open at exactly the planned instant. A box let go ``dt`` early leaves with the
hand's state at that instant and then flies freely, so what it carries into the landing, compared
with the planned release, is ``dt`` times the difference between the hand's acceleration and free
flight's (``-g`` for the centre, zero angular acceleration for a box spinning about a principal
axis). With the joints at a constant velocity (the old hold), the hand accelerated the box *upwards*
at 1.5-3.5 m/s^2 just before the release, 11-13 m/s^2 away from free fall: 5 ms early took 0.06-0.07
m/s of vertical speed off the box and landed it about 2 deg steeper (docs/simulation.md). Over the
window ``[-before_s, +after_s]`` about the release the joints follow

    q(tau) = q_r + qd_r tau + qdd tau^2 / 2

with ``qdd`` a decision variable of the release programmes; its cost is the squared mismatch of the box
frame's acceleration from free flight (:func:`mismatch_function`), within the velocity and acceleration
limits over the whole window. The arm cannot always fall with the box (joint 2's 8.6 rad/s^2 is short
of what a 9.81 m/s^2 drop at 0.7 m needs), so the mismatch is weighed against the release's other costs,
not zeroed, and reported.

After the release the brake starts at once (``after_s`` = 0): it slows the hand along its velocity, so
the hand falls away from the box and the pads let go cleanly. Carrying the box on for 15 ms more
(``after_s`` = 0.015) measured worse on random200: 191/200 upright on time against 194 (docs/simulation.md).

The window is the run-up's end and the brake's start (:mod:`flipopt.release.brake`): the planners time
their run-up to ``(q_in, qd_in)`` at ``-before_s`` and start the brake at ``(q_out, qd_out)`` at
``+after_s``. Joints [rad], times from the release [s], world frame.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING, Any

import numpy as np

from flipopt.release.brake import GRAVITY
from flipopt.robot.model import SHOULDER_MIRROR_SIGNS
from flipopt.segment import Segment, sample_times

if TYPE_CHECKING:
    import casadi as ca

BEFORE_S = 0.010
"""How long before the release the joints keep the window's acceleration [s]: a release up to this early
leaves from the window (the issue's target is 5 ms; 10 ms is reported)."""

AFTER_S = 0.0
"""How long after the release the window lasts [s]: 0, the brake starts at the release (see above)."""

MISMATCH_WEIGHT = 0.01
"""Weight of the squared free-flight mismatch (m/s^2 and rad/s^2 alike) in the release programmes'
costs [s^4]: a landing's tilt moves about as much per m/s of vertical speed as per rad/s of spin (both
through the flight time, about 0.5 s), so the two parts are weighed alike. 0.05 cost too much of the
release's spin and impact speed (186/200 stood on time on random200, against 191 at 0.01 with a 15 ms
window after the release)."""


def _twist(kin: Any, q: Any, qd: Any, T_link7_box: Any) -> Any:
    """The box centre's velocity and the box's angular velocity (6x1), world frame, at ``(q, qd)``."""
    import casadi as ca

    link7 = kin.robot.description.link7_frame
    _, R7 = kin.frame_pose(q, link7)
    v7, w7 = kin.frame_velocity(q, qd, link7)
    offset = R7 @ T_link7_box[:3, 3]
    return ca.vertcat(v7 + ca.cross(w7, offset), w7)


@functools.lru_cache(maxsize=8)
def mismatch_function(kin: Any) -> ca.Function:
    """``free_flight_mismatch(q, qd, qdd, T_link7_box) -> (6,)``: the held box's acceleration minus free
    flight's, world frame: the centre's [m/s^2] (gravity added back) and the angular [rad/s^2]. ``kin``: a
    :class:`flipopt.robot.symbolic.SymbolicKinematics` (built once per kinematics)."""
    import casadi as ca

    q, qd, qdd = ca.SX.sym("q", 7), ca.SX.sym("qd", 7), ca.SX.sym("qdd", 7)
    T = ca.SX.sym("T", 4, 4)
    twist = _twist(kin, q, qd, T)
    acceleration = ca.jtimes(twist, q, qd) + ca.jtimes(twist, qd, qdd)
    free = ca.vertcat(ca.DM(GRAVITY), ca.DM.zeros(3))
    return ca.Function("free_flight_mismatch", [q, qd, qdd, T], [acceleration - free],
                       ["q", "qd", "qdd", "T_link7_box"], ["mismatch"])


@dataclass(frozen=True, eq=False)
class ReleaseWindow:
    """The solved window: release state ``q, qd`` [rad, rad/s], the constant joint acceleration ``qdd``
    [rad/s^2] (7,), and its extent ``before_s``, ``after_s`` [s] about the release; ``mismatch``: the box's
    acceleration minus free flight's at the release (linear [m/s^2]; angular [rad/s^2]) (6,)."""

    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray
    before_s: float = BEFORE_S
    after_s: float = AFTER_S
    mismatch: np.ndarray | None = None

    def state(self, tau: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(q, qd, qdd), each (N, 7), at times ``tau`` (N,) from the release [s]."""
        tau = np.atleast_1d(np.asarray(tau, dtype=float))[:, None]
        return (self.q + self.qd * tau + 0.5 * self.qdd * tau**2, self.qd + self.qdd * tau,
                np.tile(self.qdd, (tau.shape[0], 1)))

    @property
    def start(self) -> tuple[np.ndarray, np.ndarray]:
        """(q, qd) where the window begins, ``before_s`` before the release: the run-up's end."""
        q, qd, _ = self.state(np.array([-self.before_s]))
        return q[0], qd[0]

    @property
    def end(self) -> tuple[np.ndarray, np.ndarray]:
        """(q, qd) where the window ends, ``after_s`` after the release: the brake's start."""
        q, qd, _ = self.state(np.array([self.after_s]))
        return q[0], qd[0]

    def turned(self, delta: float) -> ReleaseWindow:
        """The same window with joint 1 turned by ``delta`` [rad] (the mismatch turns with it about z)."""
        q = self.q.copy()
        q[0] += delta
        mismatch = self.mismatch
        if mismatch is not None:
            c, s = np.cos(delta), np.sin(delta)
            Rz = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
            mismatch = np.concatenate([Rz @ mismatch[:3], Rz @ mismatch[3:]])
        return replace(self, q=q, mismatch=mismatch)

    def mirrored(self, q: np.ndarray) -> ReleaseWindow:
        """The same window in the other shoulder posture, turned half a turn about the base: ``q`` the
        release configuration mirrored (:meth:`flipopt.robot.model.RobotModel.shoulder_mirror`)."""
        half_turn = np.array([-1.0, -1.0, 1.0, -1.0, -1.0, 1.0])
        mismatch = None if self.mismatch is None else self.mismatch * half_turn
        return replace(self, q=np.asarray(q, dtype=float), qd=self.qd * SHOULDER_MIRROR_SIGNS,
                       qdd=self.qdd * SHOULDER_MIRROR_SIGNS, mismatch=mismatch)

    def segments(self, dt: float = 0.005) -> list[Segment]:
        """The window as segments sampled exactly, every ``dt`` [s] or finer, at its ends and at the
        release: ``throw`` (held, up to the release) and, if the window lasts past the release, ``brake``
        (the fingers open from its first sample, the release, on)."""
        out = []
        for phase, lo, hi in (("throw", -self.before_s, 0.0), ("brake", 0.0, self.after_s)):
            if hi - lo <= 0.0:
                continue
            tau = sample_times(lo, hi, dt)
            out.append(Segment(phase, tau - lo, *self.state(tau)))
        return out


@dataclass(frozen=True, eq=False)
class SymbolicWindow:
    """A :class:`ReleaseWindow` as CasADi expressions after a symbolic release state ``(q, qd)``; its one
    decision variable is ``qdd`` (7); made and constrained by :func:`add_release_window`."""

    q: Any
    qd: Any
    qdd: Any
    mismatch: Any
    before_s: float = BEFORE_S
    after_s: float = AFTER_S

    def at(self, tau: float) -> tuple[Any, Any]:
        """(q, qd) at ``tau`` [s] from the release (symbolic)."""
        return self.q + self.qd * tau + 0.5 * self.qdd * tau**2, self.qd + self.qdd * tau

    @property
    def start(self) -> tuple[Any, Any]:
        """(q, qd) at the window's start (the run-up's end)."""
        return self.at(-self.before_s)

    @property
    def end(self) -> tuple[Any, Any]:
        """(q, qd) at the window's end (the brake's start)."""
        return self.at(self.after_s)

    @property
    def cost(self) -> Any:
        """The mismatch term of the programmes' costs (:data:`MISMATCH_WEIGHT` times its square)."""
        import casadi as ca

        return MISMATCH_WEIGHT * ca.sumsqr(self.mismatch)

    def value(self, sol: Any) -> ReleaseWindow:
        """The solved window."""
        def vec(x: Any) -> np.ndarray:
            return np.asarray(sol.value(x), dtype=float).ravel()

        return ReleaseWindow(vec(self.q), vec(self.qd), vec(self.qdd), self.before_s, self.after_s,
                             vec(self.mismatch))


def add_release_window(opti: Any, kin: Any, q: Any, qd: Any, T_link7_box: Any, lower: np.ndarray, upper: np.ndarray,
                       velocity: np.ndarray, acceleration: np.ndarray, jerk: np.ndarray,
                       before_s: float = BEFORE_S, after_s: float = AFTER_S) -> SymbolicWindow:
    """A release window after the symbolic release state ``(q, qd)`` in ``opti``: its acceleration
    within ``acceleration`` [rad/s^2], its velocity within ``velocity`` [rad/s] and its positions within
    ``[lower, upper]`` [rad] at both ends (the velocity is linear in time and the positions' extreme lies
    at an end or at a velocity zero, where the window is too short to matter: 25 ms at 9 rad/s^2 moves a
    joint 3e-3 rad). ``T_link7_box``: the held box (4x4, numeric or an Opti parameter).

    ``jerk`` [rad/s^3]: a jerk-limited run-up (``ruckig``) reaches an acceleration ``a`` that slows a joint
    only after passing through a velocity ``a^2 / (2 jerk)`` faster than the window's start; that peak,
    ``qd_in - a |a| / (2 jerk)``, is kept within ``velocity`` too."""
    import casadi as ca

    qdd = opti.variable(7)
    opti.set_initial(qdd, 0.0)
    T = T_link7_box if isinstance(T_link7_box, (ca.SX, ca.MX)) else ca.DM(T_link7_box)
    mismatch = mismatch_function(kin)(q, qd, qdd, T)
    window = SymbolicWindow(q, qd, qdd, mismatch, before_s, after_s)
    opti.subject_to(opti.bounded(-acceleration, qdd, acceleration))
    for qk, qdk in (window.start, window.end):
        opti.subject_to(opti.bounded(-velocity, qdk, velocity))
        opti.subject_to(opti.bounded(lower, qk, upper))
    qd_in = window.start[1]
    opti.subject_to(opti.bounded(-velocity, qd_in - qdd * ca.sqrt(qdd**2 + 1e-6) / (2 * jerk), velocity))
    return window


__all__ = ["AFTER_S", "BEFORE_S", "MISMATCH_WEIGHT", "ReleaseWindow", "SymbolicWindow", "add_release_window",
           "mismatch_function"]
