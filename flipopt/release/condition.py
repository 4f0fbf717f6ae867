"""The launch condition as CasADi constraints: what the arm's state at release must satisfy for the
held box to land inside the flip physics' window, on either end.

Both the release-only programme (:mod:`flipopt.release.programme`) and the whole-trajectory
programme (:mod:`flipopt.planners.optimization`) add these same constraints on their symbolic release
configuration ``q`` and joint velocity ``qd``.

Model (planar, exact for spin about a horizontal principal axis; see docs/planners.md): the box frame is
``R_world_box = R_world_link7 R_link7_box``; its spin axis ``n`` (the grip axis) is horizontal and the
angular velocity is ``s n`` (no component about the other two box axes). The upright axis ``a`` turns in
the vertical plane normal to ``n`` at angle ``phi`` from vertical; upright is ``phi = k pi``. The box
touches down at ``phi = k pi - theta`` with ``theta = aim * atan(W/H)``, when its centre is
``h_c = H/2 cos(theta) + W/2 sin(theta)`` above the table, after the ballistic flight time ``t_f``:
``z + vz t_f - g t_f^2 / 2 = table + h_c`` and ``phi_0 + s t_f = k pi - theta``. The centre's horizontal
speed is cancelled (at most ``max_horizontal_speed``). The full flight simulation checks every plan.

Non-uniform density (:attr:`flipopt.box.Box.com_offset` ``c``): the point that flies ballistically is the
centre of mass, so ``z``, ``vz``, the horizontal speed and the landing radius are the centre of mass's,
and the aimed contact is the centre of mass's height there, ``(H/2 + c_a) cos(theta) + (W/2 - c_p)
sin(theta)`` with ``c_a`` its offset along the up-pointing upright axis and ``c_p`` towards the landing
edge; ``theta = aim * atan2(W/2 - c_p, H/2 + c_a)``, so the two ends differ (:meth:`LaunchGeometry.at_end`).
The model stays exact while ``c`` has no component along the grip axis (the spin axis stays principal).

Both ends: the box is symmetric end to end and the judge accepts either end standing, so the angle is
measured on ``a = end * (box upright axis)`` with ``end`` in :data:`LANDING_ENDS`. The two values land
opposite ends of the box for the same k; with ``s > 0`` about the
signed grip axis these two classes cover every release (the other spin sign with the other end is the
same motion seen through the symmetric grasp). They are different regions of the arm's configuration
space: a solver started in one never reaches the other, so the programmes solve both
(``end`` is a parameter of one built programme) and keep the better.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, TypeVar, overload

import numpy as np

from flipopt.box import Box
from flipopt.errors import InvalidValueError
from flipopt.physics import GRAVITY, window_top_for_spin
from flipopt.physics.edge_impact import TippingBody, rest_offset

if TYPE_CHECKING:
    import casadi as ca
    import numpy.typing as npt

    from flipopt.physics import FlipSpec
    from flipopt.robot.symbolic import SymbolicKinematics

_Frame = TypeVar("_Frame", "np.ndarray", "ca.MX")
"""A 4x4 frame, numeric or an Opti parameter (:func:`com_frame` returns the type it is given)."""

MAX_HORIZONTAL_SPEED_M_S = 0.01
"""Largest horizontal speed of the box centre at release, per world axis [m/s]: uncancelled horizontal
speed topples the landings (docs/notebook/experiments.md)."""

RELEASE_ANGLE_BAND_RAD = math.radians(20.0)
"""How far the release orientation may turn from the flip's nominal one, about the spin axis [rad]."""

MIN_CLEARANCE_M = 0.15
"""Least height of the box centre above the table at release, beyond its half diagonal [m]."""

MIN_SPIN_RAD_S = 0.5
MIN_DESCENT_SPEED_M_S = 0.5
"""The box must be falling at least this fast at first contact [m/s] (a clean first contact)."""

LANDING_ENDS = (1, -1)
"""The two classes of release: which end of the box the angle is measured on (see the module docstring)."""

LANDING_RADIUS_M = (0.35, 0.85)
"""Release (and so landing) distance from the robot's base axis [m]: clear of the base, on the table."""


@dataclass(frozen=True, eq=False)
class LaunchGeometry:
    """The numbers the launch constraints need, from the box, the flip asked for and the grasp.

    Attributes:
        T_link7_box: the box frame in the link-7 frame while held [4x4].
        spin_axis: box axis spun about (the grip axis); upright_axis: box axis that must stand.
        third_axis: the remaining box axis (its size is W, the width in the tipping plane).
        aim_tilt: impact tilt aimed at [rad]; window_top: atan(W/H) [rad].
        contact_height: centre height above the table at the aimed contact [m].
        (These three are landing end +1's; with a centre-of-mass offset the ends differ,
        :attr:`end_values`, and the contact height is the centre of mass's.)
        k: number of half turns to upright; phi0: nominal release angle [rad] (``k pi - turn``).
        table_height: [m]; min_centre_height: least centre height at release [m].
        rest_offset: how far the centre moves along the lean direction from the aimed contact to rest,
            standing [m] (:func:`flipopt.physics.edge_impact.rest_offset`; -0.036 m for the quarter flip).
    """

    T_link7_box: np.ndarray
    spin_axis: int
    upright_axis: int
    third_axis: int
    aim_tilt: float
    window_top: float
    contact_height: float
    k: int
    phi0: float
    table_height: float
    min_centre_height: float
    rest_offset: float = 0.0
    com_offset: tuple[float, float, float] = (0.0, 0.0, 0.0)
    """The box's centre of mass from its centre, box frame [m] (:attr:`flipopt.box.Box.com_offset`)."""
    end_values: tuple[tuple[float, float, float, float], tuple[float, float, float, float]] | None = None
    """Per landing end (+1, -1), (aimed tilt [rad], centre-of-mass height at the aimed contact [m], the
    centre's move from contact to rest along the lean [m], the centre's horizontal offset from the centre
    of mass at the aimed contact along ``n x z`` [m]); None: uniform density (:attr:`aim_tilt`,
    :attr:`contact_height`, :attr:`rest_offset`, 0)."""

    @overload
    def at_end(self, end: float) -> tuple[float, float]: ...
    @overload
    def at_end(self, end: ca.MX) -> tuple[float | ca.MX, float | ca.MX]: ...
    def at_end(self, end: float | ca.MX) -> tuple[float | ca.MX, float | ca.MX]:
        """(aimed tilt [rad], contact height [m]) of landing ``end`` (+1 or -1, a number or a CasADi
        parameter): the one pair for uniform density, else the blend that picks the end's pair."""
        if self.end_values is None:
            return self.aim_tilt, self.contact_height
        return self._blend(end, 0), self._blend(end, 1)

    @overload
    def rest_at_end(self, end: float) -> tuple[float, float]: ...
    @overload
    def rest_at_end(self, end: ca.MX) -> tuple[float | ca.MX, float | ca.MX]: ...
    def rest_at_end(self, end: float | ca.MX) -> tuple[float | ca.MX, float | ca.MX]:
        """(the centre's move from the aimed contact to rest along the lean [m], the centre's offset from
        the centre of mass there along ``n x z`` [m]) of landing ``end`` (a number or a parameter)."""
        if self.end_values is None:
            return self.rest_offset, 0.0
        return self._blend(end, 2), self._blend(end, 3)

    @overload
    def _blend(self, end: float, i: int) -> float: ...
    @overload
    def _blend(self, end: ca.MX, i: int) -> ca.MX: ...
    def _blend(self, end: float | ca.MX, i: int) -> float | ca.MX:
        """Item ``i`` of :attr:`end_values` for ``end``: +1's, -1's, or between for a symbolic end."""
        assert self.end_values is not None
        plus, minus = self.end_values[0][i], self.end_values[1][i]
        return minus + 0.5 * (1 + end) * (plus - minus)

    def end_tiers(self, ends: tuple[int, ...] = LANDING_ENDS) -> tuple[tuple[int, ...], ...]:
        """The landing ``ends`` in the order to try them: all together (the cheaper release is kept) for
        uniform density and an offset that leaves both ends' windows alike (along the grip axis); else the
        end with the wider window alone first (it lands the heavy end down, with more room for error),
        then the other."""
        tilt = dict(zip(LANDING_ENDS, (v[0] for v in self.end_values or ((self.aim_tilt,),) * 2), strict=True))
        if abs(tilt[1] - tilt[-1]) < 1e-12:
            return (tuple(ends),)
        return tuple((end,) for end in sorted(ends, key=lambda e: -tilt[e]))

    @classmethod
    def of(cls, box: Box, spec: FlipSpec, T_link7_box: npt.ArrayLike, spin_axis: int,
           table_height: float = 0.0) -> LaunchGeometry:
        u = box.longest_axis
        if spin_axis == u:
            raise InvalidValueError(f"the spin axis {spin_axis} is the box's upright axis: the box cannot stand up")
        third = 3 - u - spin_axis
        top = window_top_for_spin(box, spin_axis, u)
        aim = spec.aimed_tilt(top)
        H, W = box.size[u], box.size[third]
        turn = spec.upright_turn
        k = max(1, math.ceil(turn / math.pi - 1e-12))

        end_values = None
        if box.has_com_offset:
            plus, minus = (_offset_end(box, spec, spin_axis, u, third, (-1) ** k * end) for end in LANDING_ENDS)
            end_values = (plus, minus)
            aim, contact = plus[0], plus[1]
            assert spec.aim is not None  # FlipSpec.__post_init__ resolves None to the turn's default
            top = aim / spec.aim
        else:
            contact = 0.5 * H * math.cos(aim) + 0.5 * W * math.sin(aim)
        return cls(
            T_link7_box=np.asarray(T_link7_box, dtype=float), spin_axis=spin_axis, upright_axis=u, third_axis=third,
            aim_tilt=aim, window_top=top, contact_height=contact,
            k=k, phi0=k * math.pi - turn, table_height=table_height,
            min_centre_height=table_height + 0.5 * float(np.linalg.norm(box.size)) + MIN_CLEARANCE_M,
            rest_offset=rest_offset(TippingBody.from_box(box, spin_axis, u), aim), com_offset=box.com_offset,
            end_values=end_values,
        )


def _offset_end(box: Box, spec: FlipSpec, s: int, u: int, t: int, up: int) -> tuple[float, float, float, float]:
    """:attr:`LaunchGeometry.end_values` of the landing whose upright axis points ``up`` (+1 or -1) along
    box axis ``u`` (see the module docstring): the leading edge lies along ``-(n x a)``, which is ``-up *
    handedness`` times box axis ``t`` (``handedness`` +1 when (s, u, t) is a cyclic order of the axes).
    At the aimed tilt the centre of mass lies ``c_a sin(theta) + c_p cos(theta)`` against the lean from
    the centre (``c_a = up c_u`` along the up axis, ``c_p = -up handedness c_t`` towards the edge)."""
    handedness = 1 if (s, u, t) in ((0, 1, 2), (1, 2, 0), (2, 0, 1)) else -1
    c = box.com
    c_a, c_p = up * c[u], -up * handedness * c[t]
    com_height = 0.5 * box.size[u] + c_a
    edge_to_com = 0.5 * box.size[t] - c_p
    aim = spec.aimed_tilt(math.atan2(edge_to_com, com_height))
    return (aim, com_height * math.cos(aim) + edge_to_com * math.sin(aim),
            rest_offset(TippingBody.from_box(box, s, u), aim), c_a * math.sin(aim) + c_p * math.cos(aim))


@dataclass(frozen=True)
class LaunchExpressions:
    """Symbolic quantities of the release: box centre (of mass, :attr:`flipopt.box.Box.com_offset`)
    position and velocity [m, m/s], box orientation,
    spin axis (world), spin [rad/s], release angle phi [rad], flight time t_f [s] (a decision variable)
    and impact vertical speed [m/s]."""

    R_world_box: ca.MX
    spin_axis: ca.MX
    centre: ca.MX
    centre_velocity: ca.MX
    omega: ca.MX
    spin: ca.MX
    phi: ca.MX
    flight_time: ca.MX
    impact_vz: ca.MX
    end: float | ca.MX = 1


# Two signatures, without T_link7_box (geom's) and with it, so that options passed as a **dict[str, float]
# type-check (mypy checks such a dict's values against every keyword parameter).
@overload
def add_launch_constraints(opti: ca.Opti, kin: SymbolicKinematics, q: ca.MX, qd: ca.MX, geom: LaunchGeometry, *,
                           g: float = ..., max_horizontal_speed: float = ..., angle_band: float = ...,
                           end: float | ca.MX = ...) -> LaunchExpressions: ...
@overload
def add_launch_constraints(opti: ca.Opti, kin: SymbolicKinematics, q: ca.MX, qd: ca.MX, geom: LaunchGeometry, *,
                           g: float = ..., max_horizontal_speed: float = ..., angle_band: float = ...,
                           T_link7_box: np.ndarray | ca.MX, end: float | ca.MX = ...) -> LaunchExpressions: ...
def add_launch_constraints(opti: ca.Opti, kin: SymbolicKinematics, q: ca.MX, qd: ca.MX, geom: LaunchGeometry, *,
                           g: float = GRAVITY, max_horizontal_speed: float = MAX_HORIZONTAL_SPEED_M_S,
                           angle_band: float = RELEASE_ANGLE_BAND_RAD, T_link7_box: np.ndarray | ca.MX | None = None,
                           end: float | ca.MX = 1) -> LaunchExpressions:
    """Add the launch condition on release state (q, qd) to a ``casadi.Opti``; returns its expressions.

    ``T_link7_box`` (4x4, numeric or an Opti parameter) overrides ``geom.T_link7_box``, so one programme
    serves both symmetric grasps. ``end`` (+1 or -1, numeric or an Opti parameter) chooses the landing
    end (:data:`LANDING_ENDS`)."""
    import casadi as ca

    link7 = kin.robot.description.link7_frame
    p7, R7 = kin.frame_pose(q, link7)
    v7, w7 = kin.frame_velocity(q, qd, link7)
    T: np.ndarray | ca.MX | ca.DM = geom.T_link7_box if T_link7_box is None else T_link7_box
    T = T if isinstance(T, (ca.SX, ca.MX)) else ca.DM(T)
    R_box = R7 @ T[:3, :3]
    centre = p7 + R7 @ T[:3, 3]
    if any(geom.com_offset):  # the centre of mass flies ballistically
        centre = centre + R_box @ ca.DM(geom.com_offset)
    vc = v7 + ca.cross(w7, centre - p7)
    n = R_box[:, geom.spin_axis]
    a = end * R_box[:, geom.upright_axis]
    z = ca.DM([0.0, 0.0, 1.0])
    w_dir = ca.cross(n, z)
    e0 = math.cos(geom.phi0) * z + math.sin(geom.phi0) * w_dir
    e1 = -math.sin(geom.phi0) * z + math.cos(geom.phi0) * w_dir
    phi_rel = ca.atan2(ca.dot(a, e1), ca.dot(a, e0))
    spin = ca.dot(w7, n)
    tf = opti.variable()
    opti.set_initial(tf, 0.4)
    # spin about the grip axis only, which is horizontal
    opti.subject_to(ca.dot(w7, R_box[:, geom.upright_axis]) == 0)
    opti.subject_to(ca.dot(w7, R_box[:, geom.third_axis]) == 0)
    opti.subject_to(n[2] == 0)
    opti.subject_to(spin >= MIN_SPIN_RAD_S)
    # cancelled horizontal speed; release point clear of the base and the table
    opti.subject_to(opti.bounded(-max_horizontal_speed, vc[0], max_horizontal_speed))
    opti.subject_to(opti.bounded(-max_horizontal_speed, vc[1], max_horizontal_speed))
    opti.subject_to(centre[2] >= geom.min_centre_height)
    r2 = centre[0] ** 2 + centre[1] ** 2
    opti.subject_to(opti.bounded(LANDING_RADIUS_M[0] ** 2, r2, LANDING_RADIUS_M[1] ** 2))
    # ballistic flight to the aimed contact, turning by the rotation asked for
    opti.subject_to(tf >= 0.05)
    aim_tilt, contact_height = geom.at_end(end)
    opti.subject_to(centre[2] + vc[2] * tf - 0.5 * g * tf**2 == geom.table_height + contact_height)
    impact_vz = vc[2] - g * tf
    opti.subject_to(impact_vz <= -MIN_DESCENT_SPEED_M_S)
    opti.subject_to(opti.bounded(-angle_band, phi_rel, angle_band))
    opti.subject_to(geom.phi0 + phi_rel + spin * tf == geom.k * math.pi - aim_tilt)
    return LaunchExpressions(R_box, n, centre, vc, w7, spin, geom.phi0 + phi_rel, tf, impact_vz, end)


def com_frame(T_link7_box: _Frame, geom: LaunchGeometry) -> _Frame:
    """The held box's frame moved to its centre of mass (4x4 of ``T_link7_box``'s type): the frame whose
    free flight the release window matches (``T_link7_box`` itself for uniform density)."""
    if not any(geom.com_offset):
        return T_link7_box
    shift = np.eye(4)
    shift[:3, 3] = geom.com_offset
    if isinstance(T_link7_box, np.ndarray):
        return T_link7_box @ shift
    import casadi as ca

    return T_link7_box @ ca.DM(shift)


def rest_point(launch: LaunchExpressions, geom: LaunchGeometry) -> ca.MX:
    """Where the box's centre comes to rest standing, world x, y [m] (a 2-vector of ``launch``'s type): the
    ballistic centre at the aimed contact, moved by ``geom.rest_offset`` along the lean direction
    ``z x n`` (the upright axis leans away from the spin's sense; the numeric twin is
    :func:`flipopt.physics.edge_impact.rest_point`)."""
    import casadi as ca

    n = launch.spin_axis
    contact = launch.centre[:2] + launch.centre_velocity[:2] * launch.flight_time
    if geom.end_values is None:
        return contact + geom.rest_offset * ca.vertcat(-n[1], n[0])
    # the centre of mass flew: its centre lies shift along n x z and -c_s along n from it at the contact
    offset, shift = geom.rest_at_end(launch.end)
    along_n = geom.com_offset[geom.spin_axis]
    return contact + shift * ca.vertcat(n[1], -n[0]) - along_n * n[:2] + offset * ca.vertcat(-n[1], n[0])
