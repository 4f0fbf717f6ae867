"""The landing condition: a box stands if it first touches the table tilted inside a window, turning upright.

Generalises the paper's condition (section III): let theta0 be the tilt of the bottom face at first impact;
the box stands if ``0 <= theta0 <= atan(W/H)`` and it hits *before* being fully upright, i.e. still
turning towards upright (its spin then carries it onto its face; arriving upright or past it, the spin
carries it over).

Definitions used here, for a box whose ``upright_axis`` (default: the longest) should end up vertical:

* the *upright direction* ``a`` is that box axis in the world, signed so that it points up (``a_z >= 0``);
  the end face at ``-a`` is the *bottom face*, the one that ends up down;
* the *tilt* is the angle between ``a`` and world +z [rad], in [0, pi/2];
* the *tipping axis* ``k = (z x a)/|z x a|`` is horizontal; turning about ``+k`` increases the tilt, so the
  *tilt rate* is ``omega . k`` [rad/s] (negative = turning towards upright). At tilt 0 any rotation about
  a horizontal axis moves away from upright: the rate is ``+|omega_perp|``;
* the *tipping plane* is spanned by ``a`` and z; ``d = k x a`` is the direction in it perpendicular to ``a``;
  ``W`` is the box's extent along ``d`` (``2 sum_j h_j |d . e_j|`` over the two other axes), ``H`` its extent
  along ``a``; the window's top is ``atan(W/H)``: up to that tilt the centre lies over the support corner.
  With a centre-of-mass offset ``c`` (:attr:`flipopt.box.Box.com_offset`) it is the tilt at which the
  centre of mass lies over the support edge, ``atan2(W/2 - c.d, H/2 + c.a)`` (``c`` in world axes): the
  window of each end and edge differs, widest on the heavy end.

For spin about box y with box x upright, ``d`` is +-box z and W is ``size[2]``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from flipopt.box import Box
from flipopt.errors import InvalidValueError
from flipopt.physics.flight import BoxState

TURNS_TO_UPRIGHT = {"quarter": 0.5 * math.pi, "half": math.pi, "three-quarter": 1.5 * math.pi}
"""Named flips: the rotation from release to exactly upright [rad] (the impact comes theta0 earlier)."""

DEFAULT_TURN = "quarter"
"""The flip asked for when none is named (``FlipSpec()``, the planners, the CLI, the problem sets)."""

MAX_TURN_RAD = 4.0 * math.pi
"""Largest explicit turn to upright accepted [rad] (two full turns)."""

DEFAULT_AIM = 0.9
"""Fraction of the window's top aimed at by a quarter flip (and any shorter one) [-]: the middle of the
first-contact tilts that stand in flipopt's cell (docs/simulation.md; how it was chosen:
docs/notebook/experiments.md)."""

HALF_FLIP_AIM = 0.975
"""Fraction of the window's top aimed at by a half flip (and any longer one) [-]: its faster impact
stands only higher in the window, and 0.975 is the middle of the tilts that stood (docs/notebook/experiments.md)."""

_TINY = 1e-12


def default_aim(upright_turn: float) -> float:
    """The aim of a flip turning ``upright_turn`` [rad] to upright when none is given: DEFAULT_AIM up to
    the quarter turn, HALF_FLIP_AIM from the half turn on, linear in between (impact speed grows with the
    rotation, and with it the lowest tilt that stands)."""
    quarter, half = 0.5 * math.pi, math.pi
    s = min(1.0, max(0.0, (upright_turn - quarter) / (half - quarter)))
    return DEFAULT_AIM + s * (HALF_FLIP_AIM - DEFAULT_AIM)


def check_axis(name: str, axis: int) -> int:
    """Validate a box axis index (0, 1, 2 for x, y, z) and return it as an int."""
    if isinstance(axis, bool) or not isinstance(axis, (int, np.integer)) or int(axis) not in (0, 1, 2):
        raise InvalidValueError(f"{name} must be a box axis index 0, 1 or 2 (x, y, z), got {axis!r}")
    return int(axis)


def resolve_upright_axis(box: Box, upright_axis: int | None) -> int:
    """The box axis that should stand vertical: ``upright_axis`` or, if None, the box's longest."""
    return box.longest_axis if upright_axis is None else check_axis("upright_axis", upright_axis)


def default_spin_axis(box: Box, upright_axis: int | None = None) -> int:
    """The box axis of largest inertia perpendicular to the upright axis (stable spin, tips in-plane)."""
    u = resolve_upright_axis(box, upright_axis)
    others = [j for j in range(3) if j != u]
    inertia = np.diag(box.inertia)
    return max(others, key=lambda j: inertia[j])


def resolve_spin_axis(box: Box, spin_axis: int | None, upright_axis: int | None = None) -> int:
    """Validate ``spin_axis`` (None: :func:`default_spin_axis`); refuse an axis parallel to the upright one."""
    u = resolve_upright_axis(box, upright_axis)
    if spin_axis is None:
        return default_spin_axis(box, u)
    s = check_axis("spin_axis", spin_axis)
    if s == u:
        raise InvalidValueError(
            f"spin_axis {s} is the upright axis {u}: spinning about the axis that should stand up never "
            f"tips the box upright; choose one of {[j for j in range(3) if j != u]}"
        )
    return s


def window_top_for_spin(box: Box, spin_axis: int | None = None, upright_axis: int | None = None) -> float:
    """atan(W/H) [rad] for a flip about box axis ``spin_axis``: W is the third axis's size, H the upright's.

    With a centre-of-mass offset, the narrowest of the four windows (two ends, two edges of each;
    :func:`window_top_upright` gives each)."""
    u = resolve_upright_axis(box, upright_axis)
    s = resolve_spin_axis(box, spin_axis, u)
    w_axis = 3 - u - s
    if not box.has_com_offset:
        return math.atan2(box.size[w_axis], box.size[u])
    c = box.com
    return min(_offset_window_top(0.5 * box.size[w_axis] - edge * c[w_axis], 0.5 * box.size[u] + up * c[u])
               for up in (1, -1) for edge in (1, -1))


def _offset_window_top(edge_to_com: float, com_height: float) -> float:
    return math.atan2(edge_to_com, com_height)


def window_top_upright(box: Box, R_upright: np.ndarray, spin_axis_world: np.ndarray,
                       upright_axis: int | None = None) -> float:
    """The window's top [rad] of the box arriving at ``R_upright`` (standing, box axis ``upright_axis``
    along +-z) while spinning positively about the horizontal world axis ``spin_axis_world``: the tilt
    at which its centre of mass is over the edge it lands on (the one leading, along ``-(n x a)`` for
    the up-pointing upright axis ``a``); atan(W/H) for uniform density."""
    u = resolve_upright_axis(box, upright_axis)
    R = np.asarray(R_upright, dtype=float)
    a = R[:, u] * (1.0 if R[2, u] >= 0 else -1.0)
    n = np.asarray(spin_axis_world, dtype=float)
    d = -np.cross(n, a)
    d /= np.linalg.norm(d)
    width = box.support_width(R, d, u)
    if not box.has_com_offset:
        return math.atan2(width, box.size[u])
    c = R @ box.com
    return _offset_window_top(0.5 * width - float(c @ d), 0.5 * box.size[u] + float(c @ a))


@dataclass(frozen=True, eq=False)
class Landing:
    """The box's attitude at first contact, judged against the paper's window.

    Attributes:
        tilt: angle between the upright direction and world +z [rad], in [0, pi/2].
        tilt_rate: d(tilt)/dt [rad/s]; negative means turning towards upright.
        window_top: atan(W/H) [rad], the largest tilt at which the centre (of mass) is over the support edge.
        width: W, the box's extent along the tipping plane's horizontal direction [m].
        height: H, the box's extent along the upright axis [m].
        upright_axis: the box axis that should stand vertical (0, 1, 2).
        bottom_sign: +1 or -1: the bottom face is the upright axis's face at ``bottom_sign * size/2``.
        tipping_axis_world: unit horizontal axis k; turning about +k increases the tilt [-], shape (3,).
    """

    tilt: float
    tilt_rate: float
    window_top: float
    width: float
    height: float
    upright_axis: int
    bottom_sign: int
    tipping_axis_world: np.ndarray = field(repr=False)

    @property
    def window(self) -> tuple[float, float]:
        """The tilts that stand [rad]: (0, atan(W/H))."""
        return (0.0, self.window_top)

    @property
    def turning_to_upright(self) -> bool:
        """True if the tilt decreases at contact (tilt_rate < 0)."""
        return self.tilt_rate < 0.0

    @property
    def signed_tilt(self) -> float:
        """The tilt still to turn before upright [rad]: +tilt if turning towards upright, else -tilt."""
        return self.tilt if self.turning_to_upright else -self.tilt

    @property
    def margin(self) -> float:
        """Distance of :attr:`signed_tilt` from the nearer window edge [rad]; negative outside the window."""
        psi = self.signed_tilt
        return min(psi, self.window_top - psi)

    @property
    def inside(self) -> bool:
        """True if the box lands in the window: 0 < tilt <= atan(W/H) and turning towards upright."""
        return self.turning_to_upright and 0.0 < self.tilt <= self.window_top


def _upright_direction(box: Box, state: BoxState, u: int) -> tuple[np.ndarray, int]:
    a = state.R_world_box[:, u].copy()
    sign = 1 if a[2] >= 0 else -1
    return sign * a, -sign


def _tipping_axis_and_rate(box: Box, state: BoxState, a: np.ndarray, u: int) -> tuple[np.ndarray, float]:
    z = np.array([0.0, 0.0, 1.0])
    k = np.cross(z, a)
    norm = np.linalg.norm(k)
    if norm > _TINY:
        k /= norm
        return k, float(state.omega_world @ k)
    omega_perp = state.omega_world - (state.omega_world @ a) * a
    speed = float(np.linalg.norm(omega_perp))
    if speed > _TINY:
        return omega_perp / speed, speed
    # exactly upright and not tipping: tip about the wider other axis, so W is the narrower (conservative)
    others = [j for j in range(3) if j != u]
    wide = max(others, key=lambda j: box.size[j])
    return state.R_world_box[:, wide].copy(), 0.0


def support_width(box: Box, R_world_box: np.ndarray, direction_world: np.ndarray, upright_axis: int) -> float:
    """The base's extent along ``direction_world`` when ``upright_axis`` stands up [m]
    (:meth:`flipopt.box.Box.support_width`)."""
    return box.support_width(R_world_box, direction_world, upright_axis)


def evaluate_landing(box: Box, state: BoxState, upright_axis: int | None = None) -> Landing:
    """Judge the state at first contact against the landing window (see the module docstring).

    Args:
        box: the box.
        state: its state at first contact (world frame).
        upright_axis: the box axis that should stand vertical; None: the longest.
    """
    u = resolve_upright_axis(box, upright_axis)
    a, bottom_sign = _upright_direction(box, state, u)
    tilt = math.acos(min(1.0, max(-1.0, float(a[2]))))
    k, rate = _tipping_axis_and_rate(box, state, a, u)
    d = np.cross(k, a)
    width = support_width(box, state.R_world_box, d, u)
    height = box.size[u]
    if box.has_com_offset:
        c = state.R_world_box @ box.com
        top = _offset_window_top(0.5 * width - float(c @ d), 0.5 * height + float(c @ a))
    else:
        top = math.atan2(width, height)
    return Landing(
        tilt=tilt, tilt_rate=rate, window_top=top, width=width, height=height,
        upright_axis=u, bottom_sign=bottom_sign, tipping_axis_world=k,
    )


@dataclass(frozen=True)
class FlipSpec:
    """The in-air rotation asked for.

    Attributes:
        turn: a name or the rotation from release to exactly upright [rad]:
            ``"quarter"``: pi/2, from a horizontal release (upright axis horizontal) to standing on an end;
            ``"half"``: pi, from a vertical release (box held upright) to standing on the end face that was
            on top at release;
            ``"three-quarter"``: 3 pi/2, from a horizontal release: the paper's flip;
            a float in (0, 4 pi]: any other rotation to upright; the release tilt is then the turn folded
            onto [0, pi/2] (see :attr:`release_tilt`).
            The box touches down ``theta`` before upright, so the rotation in the air is ``turn - theta``:
            the paper's ``3 pi/2 - theta0`` for the three-quarter turn with ``theta = theta0 = atan(W/H)``.
        aim: the impact tilt aimed at, as a fraction of the window's top atan(W/H) [-], in (0, 1];
            None: :func:`default_aim` of the turn (0.9 for the quarter flip, 0.975 for the half).
    """

    turn: str | float = DEFAULT_TURN
    aim: float | None = None

    def __post_init__(self) -> None:
        if isinstance(self.turn, str):
            if self.turn not in TURNS_TO_UPRIGHT:
                raise InvalidValueError(
                    f"FlipSpec.turn {self.turn!r} is not a named flip; use one of {', '.join(TURNS_TO_UPRIGHT)} "
                    f"or a rotation to upright in (0, {MAX_TURN_RAD:.6g}] rad"
                )
        else:
            turn = float(self.turn)
            if not (math.isfinite(turn) and 0.0 < turn <= MAX_TURN_RAD):
                raise InvalidValueError(
                    f"FlipSpec.turn must be a named flip or a rotation to upright in (0, {MAX_TURN_RAD:.6g}] rad, "
                    f"got {self.turn!r}"
                )
            object.__setattr__(self, "turn", turn)
        aim = default_aim(self.upright_turn) if self.aim is None else float(self.aim)
        if not (math.isfinite(aim) and 0.0 < aim <= 1.0):
            raise InvalidValueError(f"FlipSpec.aim must lie in (0, 1] (fraction of atan(W/H)), got {self.aim!r}")
        object.__setattr__(self, "aim", aim)

    @property
    def upright_turn(self) -> float:
        """Rotation from release to exactly upright [rad]."""
        return TURNS_TO_UPRIGHT[self.turn] if isinstance(self.turn, str) else float(self.turn)

    @property
    def release_tilt(self) -> float:
        """Tilt of the upright axis from vertical at release [rad], in [0, pi/2]: pi/2 horizontal, 0 upright."""
        r = math.fmod(self.upright_turn, math.pi)
        return min(r, math.pi - r)

    def aimed_tilt(self, window_top: float) -> float:
        """The impact tilt aimed at [rad]: ``aim * window_top``."""
        assert self.aim is not None  # __post_init__ resolves None to the turn's default
        return self.aim * window_top

    def rotation(self, window_top: float) -> float:
        """The paper's in-air rotation ``turn - atan(W/H)`` [rad]: impact at the window's top."""
        return self.upright_turn - window_top

    def aimed_rotation(self, window_top: float) -> float:
        """The in-air rotation to impact at the aimed tilt [rad]: ``turn - aim * window_top``."""
        return self.upright_turn - self.aimed_tilt(window_top)
