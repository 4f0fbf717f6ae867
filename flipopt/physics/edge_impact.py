"""The landing on the end face's edge with horizontal speed: pivot rate, standing condition, equivalent spin.

At first contact the bottom face's lowest edge ``E`` strikes the table. Modelled as a rigid, perfectly
inelastic, non-slipping impact (the edge stops at once), the box's angular momentum about ``E`` is kept
and decides the rate at which it then pivots about ``E``:

    L_E = I_c w + m (r x v) . n,     phi_dot = L_E / I_E,     I_E = I_c + m rho^2,

with ``r`` from ``E`` to the centre, ``v`` the centre's velocity and ``n`` the edge's direction turning
towards upright. The horizontal speed of the centre in the tipping plane adds to the spin's share or
takes from it. The box stands if it then passes neither back over ``E`` nor, after the face lands flat
and the far edge ``F`` strikes (the same impact model), over ``F`` (docs/physics.md, section 9).

Planar quantities (the tipping plane is spanned by the upright axis ``a`` and world +z):

* ``W`` the box's extent in the plane across the upright axis, ``H`` along it, ``rho = sqrt(W^2+H^2)/2``
  the half diagonal, ``theta0 = atan(W/H)`` the window's top;
* the *tilt* ``theta`` of ``a`` from vertical at first contact, ``delta = theta0 - theta`` the angle of the
  line from ``E`` to the centre from vertical (positive: the centre lies over the end face);
* the *spin* ``w`` [rad/s] about the edge's axis, positive turning towards upright (``-tilt_rate``);
* the *impact* speed ``v_z`` [m/s], the centre's downward speed;
* the *lean speed* ``u`` [m/s], the centre's horizontal speed along the lean direction ``l``: the
  horizontal direction ``a`` leans to, which is also the side of the edge ``E`` (the top of the box moves
  against ``l`` as it rights itself); positive towards the lean, i.e. towards falling back;
* the *lateral speed* [m/s], the centre's horizontal speed along the edge (the tipping axis ``k``).

For the default box, spun about box y with box x upright: ``W = 0.08``, ``H = 0.20`` m.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass

import numpy as np

from flipopt.box import Box
from flipopt.errors import InvalidValueError
from flipopt.physics.flight import GRAVITY, BoxState
from flipopt.physics.landing import evaluate_landing, resolve_spin_axis, resolve_upright_axis
from flipopt.physics.standing import StandingBand

MEASURED_LEAN_SPEEDS_M_S = (-0.3, 0.3)
"""The lean speeds over which the model was checked in the cell [m/s] (``python tools/standing_band.py
--horizontal``: spins 3-4.5 rad/s at 1.8 m/s; docs/physics.md, section 9): beyond them a band is flagged
``extrapolated``."""

CHECKED_SPINS_RAD_S = (3.0, 6.0)
CHECKED_IMPACTS_M_S = (1.5, 3.5)
"""The spins [rad/s] and impact speeds [m/s] over which the model was checked in the cell (the measured
band at no horizontal speed, :mod:`flipopt.physics.standing`)."""

MAX_LATERAL_SPEED_M_S = 0.5
"""The largest speed along the edge at which the cell's band stays within a tilt step of the band without
it [m/s] (3.7 rad/s, 1.8 m/s; 0.6-0.7 m/s narrow it, from 0.75 the box falls onto its side)."""

_SCAN_STEP_RAD = math.radians(0.05)
"""Tilt step of the scan that brackets the band's edges before Brent's method closes them [rad]."""


def _check(name: str, value: float, *, positive: bool = False) -> float:
    value = float(value)
    if not math.isfinite(value) or (positive and value <= 0.0):
        kind = "positive and finite" if positive else "finite"
        raise InvalidValueError(f"{name} must be {kind}, got {value!r}")
    return value


@dataclass(frozen=True)
class TippingBody:
    """The box in its tipping plane: what the edge impact needs to know of it.

    Attributes:
        width: W, the extent in the tipping plane across the upright axis [m].
        height: H, the extent along the upright axis [m].
        mass: [kg].
        inertia: I_c, the moment of inertia about the centre, about the axis parallel to the edge [kg m^2].
    """

    width: float
    height: float
    mass: float
    inertia: float

    def __post_init__(self) -> None:
        for name in ("width", "height", "mass", "inertia"):
            object.__setattr__(self, name, _check(f"TippingBody.{name}", getattr(self, name), positive=True))

    @classmethod
    def from_box(cls, box: Box, spin_axis: int | None = None, upright_axis: int | None = None) -> TippingBody:
        """The box flipped about box axis ``spin_axis`` (default: the stable one) to stand on ``upright_axis``
        (default: the longest); the edge is parallel to the spin axis."""
        u = resolve_upright_axis(box, upright_axis)
        s = resolve_spin_axis(box, spin_axis, u)
        return cls(width=box.size[3 - u - s], height=box.size[u], mass=box.mass, inertia=float(box.inertia[s, s]))

    @property
    def half_diagonal(self) -> float:
        """rho, the distance from an edge of the end face to the centre [m]."""
        return 0.5 * math.hypot(self.width, self.height)

    @property
    def window_top(self) -> float:
        """theta0 = atan(W/H) [rad]: the tilt at which the centre is straight above the edge."""
        return math.atan2(self.width, self.height)

    @property
    def edge_inertia(self) -> float:
        """I_E = I_c + m rho^2, the moment of inertia about an edge of the end face [kg m^2]."""
        return self.inertia + self.mass * self.half_diagonal**2

    @property
    def far_edge_ratio(self) -> float:
        """e = 1 - m W^2 / (2 I_E): the pivot rate kept when the far edge strikes the table as the face
        lands flat [-] (Housner's rocking block; 0.793 for the default box)."""
        return 1.0 - self.mass * self.width**2 / (2.0 * self.edge_inertia)

    def gravity_rate(self, g: float = GRAVITY) -> float:
        """Omega_g = sqrt(2 m g rho / I_E) [rad/s]: a pivot rate ``Omega_g sqrt(1 - cos x)`` lifts the
        centre over an edge it lies ``x`` short of."""
        return math.sqrt(2.0 * self.mass * g * self.half_diagonal / self.edge_inertia)


DEFAULT_BODY = TippingBody.from_box(Box())
"""The default box flipped about box y onto its 0.05 x 0.08 m end face (the box the band was measured with)."""


@dataclass(frozen=True)
class EdgeContact:
    """The state at first contact reduced to the tipping plane (see the module docstring for the frame).

    Attributes:
        tilt: theta, the upright axis's angle from vertical [rad], in [0, pi/2].
        spin: the rate about the edge's axis towards upright [rad/s] (negative: turning away).
        impact: the centre's downward speed [m/s].
        lean_speed: the centre's horizontal speed towards the lean (the contact edge's side) [m/s].
        lateral_speed: the centre's horizontal speed along the edge (the tipping axis) [m/s].
    """

    tilt: float
    spin: float
    impact: float
    lean_speed: float = 0.0
    lateral_speed: float = 0.0

    def __post_init__(self) -> None:
        tilt = _check("EdgeContact.tilt", self.tilt)
        if not 0.0 <= tilt <= 0.5 * math.pi:
            raise InvalidValueError(f"EdgeContact.tilt must lie in [0, pi/2] rad, got {tilt!r}")
        object.__setattr__(self, "tilt", tilt)
        for name in ("spin", "impact", "lean_speed", "lateral_speed"):
            object.__setattr__(self, name, _check(f"EdgeContact.{name}", getattr(self, name)))


def edge_contact(box: Box, state: BoxState, upright_axis: int | None = None) -> EdgeContact:
    """The :class:`EdgeContact` of ``state``, the box's state at first contact (world frame).

    The tipping axis and tilt are :func:`flipopt.physics.evaluate_landing`'s; the lean direction is
    ``l = k x z``, the horizontal direction the upright axis leans to.
    """
    landing = evaluate_landing(box, state, upright_axis)
    k = landing.tipping_axis_world
    lean = _lean_direction(k)
    return EdgeContact(tilt=landing.tilt, spin=-landing.tilt_rate, impact=-float(state.velocity[2]),
                       lean_speed=float(state.velocity @ lean), lateral_speed=float(state.velocity @ k))


def _lean_direction(tipping_axis: np.ndarray) -> np.ndarray:
    """``l = k x z`` normalised: the horizontal direction the upright axis leans to (world frame)."""
    lean = np.cross(tipping_axis, np.array([0.0, 0.0, 1.0]))
    return lean / np.linalg.norm(lean)


def rest_point(box: Box, state: BoxState, spin_axis: int | None = None, upright_axis: int | None = None) -> np.ndarray:
    """Where the box's centre comes to rest standing, world x, y [m] (2,), from ``state``, its state at first
    contact: the contact centre moved by :func:`rest_offset` along the lean direction (the edge does not
    slip; speed along the edge, which this leaves out, rolls the box up to 12 mm at 0.5 m/s)."""
    landing = evaluate_landing(box, state, upright_axis)
    body = TippingBody.from_box(box, spin_axis, upright_axis)
    lean = _lean_direction(landing.tipping_axis_world)
    # a landing past its window's top falls back: the tilt is kept within it (the window is the centre
    # of mass's, wider than the shape's atan(W/H) on a heavy end)
    top = landing.window_top if box.has_com_offset else body.window_top
    offset = rest_offset(body, min(landing.tilt, top))
    return np.asarray(state.position[:2] + offset * lean[:2], dtype=float)


def pivot_rate(body: TippingBody, tilt: float, spin: float, impact: float, lean_speed: float = 0.0) -> float:
    """The rate towards upright at which the box pivots about the contact edge after the impact [rad/s].

    phi_dot = (I_c w + m rho (v_z sin delta - u cos delta)) / I_E with delta = theta0 - tilt: the angular
    momentum about the edge, kept through a perfectly inelastic, non-slipping impact.

    Args:
        body: the box in its tipping plane.
        tilt: theta at first contact [rad]. spin: w towards upright [rad/s]. impact: v_z downward [m/s].
        lean_speed: u, the centre's horizontal speed towards the lean [m/s].
    """
    for name, value in (("tilt", tilt), ("spin", spin), ("impact", impact), ("lean_speed", lean_speed)):
        _check(f"pivot_rate: {name}", value)
    delta = body.window_top - tilt
    momentum = body.inertia * spin + body.mass * body.half_diagonal * (
        impact * math.sin(delta) - lean_speed * math.cos(delta))
    return momentum / body.edge_inertia


def equivalent_spin(body: TippingBody, tilt: float, spin: float, lean_speed: float) -> float:
    """The spin [rad/s] that, landing at the same tilt and impact speed without horizontal speed, pivots
    at the same rate: ``w - m rho u cos(theta0 - tilt) / I_c`` (28 rad/s per m/s for the default box).

    In the rigid model standing depends on the tilt and the pivot rate alone, so a landing with lean speed
    ``u`` stands exactly when one at this spin and no horizontal speed does. The result may be negative.
    """
    for name, value in (("tilt", tilt), ("spin", spin), ("lean_speed", lean_speed)):
        _check(f"equivalent_spin: {name}", value)
    delta = body.window_top - tilt
    return spin - body.mass * body.half_diagonal * lean_speed * math.cos(delta) / body.inertia


def rest_offset(body: TippingBody, tilt: float) -> float:
    """Where the centre comes to rest, standing, from where it was at first contact, along the lean
    direction [m]: ``rho sin(theta0 - tilt) - W/2`` (the edge does not slip: the centre ends over the end
    face's middle, W/2 from the contact edge, whatever the horizontal speed; -0.036 m for the quarter flip
    at 19.6 deg). Checked in the cell to 0.11 mm (all 847 standing landings at -0.3..0.3 m/s without speed
    along the edge; speed along it rolls the box up to 12 mm at 0.5 m/s)."""
    _check("rest_offset: tilt", tilt)
    return body.half_diagonal * math.sin(body.window_top - tilt) - 0.5 * body.width


@dataclass(frozen=True)
class EdgeImpact:
    """What the rigid model says of one landing on the edge (docs/physics.md, section 9).

    Attributes:
        pivot_rate: phi_dot after the first impact, towards upright [rad/s].
        upright_rate: the rate as the face lands flat [rad/s] (nan if the box falls back first).
        far_edge_rate: the rate about the far edge after it strikes, ``e * upright_rate`` [rad/s].
        fall_back_margin: phi_dot + sqrt(2) Omega_g sin(delta/2) [rad/s]: negative, the box falls back
            over the contact edge.
        tip_over_margin: Omega_g sqrt(1 - cos theta0) - far_edge_rate [rad/s]: negative, it goes over
            the far edge.
        friction_needed: |tangential| / normal impulse of the first impact [-]: the edge does not slip if
            this is at most the contact's friction coefficient (0.48 in the cell: 0.6 x 0.8).
    """

    pivot_rate: float
    upright_rate: float
    far_edge_rate: float
    fall_back_margin: float
    tip_over_margin: float
    friction_needed: float

    @property
    def falls_back(self) -> bool:
        """It pivots back over the contact edge, onto the side it leaned to."""
        return self.fall_back_margin < 0.0

    @property
    def tips_over(self) -> bool:
        """It reaches upright too fast and goes over the far edge."""
        return not self.falls_back and self.tip_over_margin < 0.0

    @property
    def stands(self) -> bool:
        """It ends standing on its end face."""
        return not self.falls_back and not self.tips_over


def edge_impact(body: TippingBody, tilt: float, spin: float, impact: float, lean_speed: float = 0.0,
                g: float = GRAVITY) -> EdgeImpact:
    """The rigid model's verdict on a first contact at ``tilt`` [rad] turning towards upright at ``spin``
    [rad/s], falling at ``impact`` [m/s] and moving at ``lean_speed`` [m/s] towards the lean."""
    EdgeContact(tilt, spin, impact, lean_speed)  # validates
    _check("edge_impact: g", g, positive=True)
    theta0, rho = body.window_top, body.half_diagonal
    delta = theta0 - tilt
    rate = pivot_rate(body, tilt, spin, impact, lean_speed)
    omega_g = body.gravity_rate(g)
    fall_back = rate + math.sqrt(2.0) * omega_g * math.sin(0.5 * delta)
    if fall_back < 0.0:
        upright = far = math.nan
        tip_over = math.inf
    else:
        upright = math.sqrt(max(0.0, rate**2 + omega_g**2 * (math.cos(delta) - math.cos(theta0))))
        far = body.far_edge_ratio * upright
        tip_over = omega_g * math.sqrt(1.0 - math.cos(theta0)) - far
    # impulse of the first impact: m (v+ - v-), v+ = the centre's velocity pivoting about the edge
    tangential = -rate * rho * math.cos(delta) - lean_speed
    normal = impact - rate * rho * math.sin(delta)
    friction = abs(tangential) / normal if normal > 0.0 else math.inf
    return EdgeImpact(rate, upright, far, fall_back, tip_over, friction)


def _stands_margin(body: TippingBody, tilts: np.ndarray, spin: float, impact: float, lean_speed: float,
                   g: float) -> np.ndarray:
    """min(fall_back_margin, tip_over_margin) at each tilt [rad/s], vectorised; positive where it stands."""
    theta0, rho = body.window_top, body.half_diagonal
    delta = theta0 - tilts
    rate = (body.inertia * spin + body.mass * rho * (impact * np.sin(delta) - lean_speed * np.cos(delta))
            ) / body.edge_inertia
    omega_g = body.gravity_rate(g)
    fall_back = rate + math.sqrt(2.0) * omega_g * np.sin(0.5 * delta)
    upright = np.sqrt(np.maximum(0.0, rate**2 + omega_g**2 * (np.cos(delta) - math.cos(theta0))))
    tip_over = omega_g * math.sqrt(1.0 - math.cos(theta0)) - body.far_edge_ratio * upright
    return np.minimum(fall_back, tip_over)


def rigid_standing_band(body: TippingBody, spin: float, impact: float, lean_speed: float = 0.0,
                        g: float = GRAVITY) -> StandingBand:
    """The first-contact tilts [rad] that stand in the rigid model, at ``spin`` towards upright [rad/s],
    ``impact`` [m/s] and ``lean_speed`` [m/s] towards the lean.

    The tilts from 0 to ``pi/2 - theta0`` (beyond it the first contact is no longer on the end face) are
    scanned in 0.05 deg steps and each edge closed by Brent's method; if the standing tilts form more
    than one interval (not seen for the default box), the widest is returned. Empty: nan edges.
    """
    from scipy.optimize import brentq  # here: flipopt.physics imports without SciPy

    for name, value in (("spin", spin), ("impact", impact), ("lean_speed", lean_speed)):
        _check(f"rigid_standing_band: {name}", value)
    _check("rigid_standing_band: g", g, positive=True)
    if impact <= 0.0:
        raise InvalidValueError(f"rigid_standing_band: impact must be positive (falling) [m/s], got {impact!r}")
    top = 0.5 * math.pi - body.window_top
    tilts = np.linspace(0.0, top, max(3, math.ceil(top / _SCAN_STEP_RAD) + 1))
    margin = _stands_margin(body, tilts, spin, impact, lean_speed, g)
    inside = margin >= 0.0
    if not inside.any():
        return StandingBand(math.nan, math.nan)
    # runs of standing tilts: [start, stop) index pairs
    change = np.flatnonzero(np.diff(inside.astype(int)))
    bounds = np.concatenate(([0], change + 1, [len(tilts)]))
    runs = [(int(a), int(b)) for a, b in itertools.pairwise(bounds) if inside[a]]
    a, b = max(runs, key=lambda r: tilts[r[1] - 1] - tilts[r[0]])

    def margin_at(tilt: float) -> float:
        return float(_stands_margin(body, np.array([tilt]), spin, impact, lean_speed, g)[0])

    lowest = tilts[a] if a == 0 else brentq(margin_at, tilts[a - 1], tilts[a], xtol=1e-10)
    highest = tilts[b - 1] if b == len(tilts) else brentq(margin_at, tilts[b - 1], tilts[b], xtol=1e-10)
    return StandingBand(float(lowest), float(highest))


def moving_standing_band(spin: float, impact: float, lean_speed: float = 0.0, lateral_speed: float = 0.0,
                         body: TippingBody = DEFAULT_BODY, g: float = GRAVITY) -> StandingBand:
    """The first-contact tilts [rad] that stand at ``spin`` [rad/s] towards upright, ``impact`` [m/s],
    ``lean_speed`` [m/s] towards the lean and ``lateral_speed`` [m/s] along the edge: the query the planners
    use for a landing with horizontal speed (docs/physics.md, section 9).

    It is :func:`rigid_standing_band`, which fits nothing and still agrees with the cell better than the
    measured grid read at the :func:`equivalent_spin` (which leaves the measured 3-6 rad/s at a few cm/s
    of lean speed), or the measured band moved by the rigid model's shift (whose bilinear reading between
    impacts is up to 0.6 deg off at 1.8 m/s): over spins 3-4.5 rad/s and lean speeds -0.3..0.3 m/s at
    1.8 m/s, 74 of its 78 edges lie within the 0.5 deg tilt step of the measured ones, and at no horizontal
    speed all 40 edges of the measured grid within 0.7 deg. Speed along the edge up to
    :data:`MAX_LATERAL_SPEED_M_S` leaves the band within a step; beyond it the band returned is empty (the
    cell narrows it from 0.6 m/s and stands nothing from 0.75). ``extrapolated``: the spin, impact or
    lean speed lies outside what was checked in the cell (:data:`CHECKED_SPINS_RAD_S`,
    :data:`CHECKED_IMPACTS_M_S`, :data:`MEASURED_LEAN_SPEEDS_M_S`).
    """
    for name, value in (("spin", spin), ("impact", impact), ("lean_speed", lean_speed),
                        ("lateral_speed", lateral_speed)):
        _check(f"moving_standing_band: {name}", value)
    if impact <= 0.0:
        raise InvalidValueError(f"moving_standing_band: impact must be positive (falling) [m/s], got {impact!r}")
    extrapolated = not (CHECKED_SPINS_RAD_S[0] <= spin <= CHECKED_SPINS_RAD_S[1]
                        and CHECKED_IMPACTS_M_S[0] <= impact <= CHECKED_IMPACTS_M_S[1]
                        and MEASURED_LEAN_SPEEDS_M_S[0] <= lean_speed <= MEASURED_LEAN_SPEEDS_M_S[1])
    if abs(lateral_speed) > MAX_LATERAL_SPEED_M_S:
        return StandingBand(math.nan, math.nan, extrapolated)
    band = rigid_standing_band(body, spin, impact, lean_speed, g)
    return StandingBand(band.lowest, band.highest, extrapolated)


def small_angle_band(body: TippingBody, spin: float, impact: float, lean_speed: float = 0.0,
                     g: float = GRAVITY) -> StandingBand:
    """:func:`rigid_standing_band` in closed form, with ``sin x ~ x`` and ``cos x ~ 1 - x^2/2`` in
    ``delta = theta0 - tilt`` (docs/physics.md, section 9). For the default box at 2-6 rad/s, 1.5-3.5 m/s
    and -0.3..0.3 m/s of lean speed it is within 0.1 deg of the exact band's highest tilt and 0.5 deg of
    its lowest (the larger errors where the lowest tilt is under 10 deg). Smooth in its inputs, so an
    optimiser can hold a landing inside it.

    With ``A = (I_c w - m rho u)/I_E``, ``B = m rho v_z/I_E``, ``Omega_g`` and ``e`` of :class:`TippingBody`:

    * highest tilt (not back over the contact edge): ``theta0 + A / (B + Omega_g/sqrt 2)``;
    * lowest tilt (not over the far edge): ``theta0 - delta_lo``, ``delta_lo`` the larger root of
      ``(B^2 - Omega_g^2/2) d^2 + 2 A B d + A^2 - Omega_g^2 C = 0``, ``C = (1 - cos theta0)(1/e^2 - 1)``
      (0 if it lies beyond upright).

    The lowest edge needs ``B^2 > Omega_g^2/2``, i.e. an impact faster than ``sqrt(g I_E/(m rho))``
    (1.19 m/s for the default box); slower ones raise InvalidValueError (use :func:`rigid_standing_band`).
    """
    for name, value in (("spin", spin), ("impact", impact), ("lean_speed", lean_speed)):
        _check(f"small_angle_band: {name}", value)
    _check("small_angle_band: g", g, positive=True)
    m, rho, inertia = body.mass, body.half_diagonal, body.edge_inertia
    slowest = math.sqrt(g * inertia / (m * rho))
    if not impact > slowest:
        raise InvalidValueError(f"small_angle_band: impact must exceed sqrt(g I_E/(m rho)) = {slowest:.3f} m/s "
                                f"for the closed form of the lowest tilt, got {impact!r}; use rigid_standing_band")
    theta0, omega_g, e = body.window_top, body.gravity_rate(g), body.far_edge_ratio
    a = (body.inertia * spin - m * rho * lean_speed) / inertia
    b = m * rho * impact / inertia
    highest = theta0 + a / (b + omega_g / math.sqrt(2.0))
    c = (1.0 - math.cos(theta0)) * (1.0 / e**2 - 1.0)
    quad = b**2 - 0.5 * omega_g**2
    root = (-a * b + math.sqrt(max(0.0, a**2 * b**2 - quad * (a**2 - omega_g**2 * c)))) / quad
    lowest = max(0.0, theta0 - root)
    if lowest > highest:
        return StandingBand(math.nan, math.nan)
    return StandingBand(lowest, highest)


__all__ = [
    "CHECKED_IMPACTS_M_S", "CHECKED_SPINS_RAD_S", "DEFAULT_BODY", "MAX_LATERAL_SPEED_M_S", "MEASURED_LEAN_SPEEDS_M_S",
    "EdgeContact", "EdgeImpact", "TippingBody",
    "edge_contact", "edge_impact", "equivalent_spin", "moving_standing_band", "pivot_rate", "rest_offset",
    "rigid_standing_band",
    "small_angle_band",
]
