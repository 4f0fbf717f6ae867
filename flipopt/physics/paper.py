"""The paper's flip equations (RoboFlipper, section III and IV), exactly as printed, and their general form.

The paper: "Assume an object of height H and width W ... is launched with translational and rotational
velocities v_i and omega_i at angle theta (from the vertical) and height h_i." It releases the box from
rest vertically, with ``theta = pi/2``, and lands it at ``theta0 = atan(W/H)``.

What the paper's fall height assumes: ``dh = h_i + H/2 - sqrt(W^2 + H^2)/2`` with ``h_i`` "the initial
height between the bottom of the box and the ground" puts the centre ``H/2`` above the box's lowest point
at release. That holds for a box held upright (long axis vertical); for the paper's own release at
``theta = pi/2`` (long axis horizontal) the centre is ``W/2`` above its lowest point. The general
counterparts below take the release tilt and say which. Written with the centre height
``h_c`` above the table instead, both agree: ``dh = h_c - sqrt(W^2+H^2)/2`` for an impact at the window's
top, whatever the orientation at release.

All lengths [m], angles [rad], times [s], rates [rad/s], g [m/s^2].
"""

from __future__ import annotations

import math

from flipopt.errors import InfeasibleFlipError, InvalidValueError
from flipopt.physics.flight import GRAVITY


def _positive(name: str, value: float) -> float:
    value = float(value)
    if not (math.isfinite(value) and value > 0):
        raise InvalidValueError(f"{name} must be positive and finite, got {value!r}")
    return value


def paper_theta0(width: float, height: float) -> float:
    """theta0 [rad]: "We will take the highest possible value of theta0, tan^-1(W/H)"."""
    return math.atan(_positive("width", width) / _positive("height", height))


def paper_delta_theta(width: float, height: float, theta: float = 0.5 * math.pi) -> float:
    """The rotation in the air [rad]: "Delta theta = 2 pi - theta - theta0 = 3 pi/2 - theta0" (theta = pi/2)."""
    return 2.0 * math.pi - theta - paper_theta0(width, height)


def paper_t_fall_from_spin(delta_theta: float, omega_i: float) -> float:
    """Flight time [s] from the spin: "Delta theta / omega_i = t_fall"."""
    return delta_theta / _positive("omega_i", omega_i)


def paper_delta_h(h_i: float, width: float, height: float) -> float:
    """The centre's fall [m]: "Delta h = h_i + H/2 - sqrt(W^2 + H^2)/2", h_i = height of the box bottom."""
    return h_i + 0.5 * height - 0.5 * math.hypot(width, height)


def paper_t_fall_from_height(delta_h: float, g: float = GRAVITY) -> float:
    """Flight time [s] from the fall: "Delta h = 1/2 g t_fall^2" (released at rest vertically)."""
    if not (math.isfinite(delta_h) and delta_h > 0):
        raise InfeasibleFlipError(f"the centre must fall a positive height, got Delta h = {delta_h!r} m",
                                  quantity="fall height", value=float(delta_h), limit=0.0)
    return math.sqrt(2.0 * delta_h / _positive("g", g))


def paper_required_omega(
    h_i: float, width: float, height: float, delta_theta: float | None = None, g: float = GRAVITY
) -> float:
    """The spin [rad/s] "from setting our two expressions for t_fall equal": Delta theta / t_fall(Delta h).

    ``delta_theta`` defaults to the paper's ``3 pi/2 - theta0``; ``h_i`` is the height of the box's bottom [m].
    """
    if delta_theta is None:
        delta_theta = paper_delta_theta(width, height)
    return delta_theta / paper_t_fall_from_height(paper_delta_h(h_i, width, height), g)


def paper_throw_duration(theta: float, omega: float) -> float:
    """The throw's duration [s] from rest at uniform acceleration: "Delta t = 2 theta / omega"."""
    return 2.0 * theta / _positive("omega", omega)


def paper_follow_through_angle(t: float, omega_i: float, epsilon: float) -> float:
    """The follow-through's rotation [rad]: "Delta theta_new = 1/2 (t + eps)(omega + eps omega_i / t)".

    Uniform acceleration for ``t + epsilon`` [s] reaching ``omega_i`` [rad/s] at ``t``.
    """
    t = _positive("t", t)
    return 0.5 * (t + epsilon) * (omega_i + epsilon * omega_i / t)


# --- the general counterparts -------------------------------------------------------------------------


def centre_above_lowest_point(width: float, height: float, tilt: float) -> float:
    """Height of the centre above the box's lowest point [m] at ``tilt`` of the H axis from vertical [rad].

    ``(H/2)|cos tilt| + (W/2)|sin tilt|`` (in the tipping plane): H/2 held upright (tilt 0), W/2 held
    horizontal (tilt pi/2), sqrt(W^2+H^2)/2 at tilt atan(W/H). The paper's dh uses H/2 at any tilt.
    """
    return 0.5 * height * abs(math.cos(tilt)) + 0.5 * width * abs(math.sin(tilt))


def general_delta_h(
    h_i: float, width: float, height: float, release_tilt: float, impact_tilt: float | None = None
) -> float:
    """The centre's fall [m] from a release with the box bottom ``h_i`` above the table [m].

    ``h_i + c(release_tilt) - c(impact_tilt)`` with ``c`` = :func:`centre_above_lowest_point`; the impact
    tilt defaults to the paper's atan(W/H), where ``c = sqrt(W^2+H^2)/2``. With ``release_tilt = 0``
    (held upright) this is the paper's Delta h; with ``release_tilt = pi/2`` it is ``(H - W)/2`` less.
    """
    if impact_tilt is None:
        impact_tilt = paper_theta0(width, height)
    return h_i + centre_above_lowest_point(width, height, release_tilt) - centre_above_lowest_point(
        width, height, impact_tilt
    )


def fall_time(delta_h: float, vertical_velocity: float = 0.0, g: float = GRAVITY) -> float:
    """Time [s] for the centre to fall ``delta_h`` [m] when launched with ``vertical_velocity`` [m/s] (up +).

    The later root of ``delta_h + v t - g t^2/2 = 0``; reduces to the paper's sqrt(2 dh/g) for v = 0.
    """
    g = _positive("g", g)
    disc = vertical_velocity**2 + 2.0 * g * delta_h
    if disc < 0 or (delta_h <= 0 and vertical_velocity <= 0):
        raise InfeasibleFlipError(
            f"the centre cannot fall {delta_h:.6g} m with vertical velocity {vertical_velocity:.6g} m/s: "
            "it starts below its landing height; release higher or throw upward",
            quantity="fall height", value=float(delta_h), limit=0.0,
        )
    return (vertical_velocity + math.sqrt(disc)) / g


def general_required_spin(
    centre_height: float,
    width: float,
    height: float,
    rotation: float,
    impact_tilt: float,
    vertical_velocity: float = 0.0,
    g: float = GRAVITY,
) -> float:
    """Spin [rad/s] that turns the box by ``rotation`` [rad] while its centre falls to impact at ``impact_tilt``.

    The centre starts ``centre_height`` above the table [m] (table at 0) with ``vertical_velocity`` [m/s];
    at impact it is ``centre_above_lowest_point(W, H, impact_tilt)`` above the table. Spin about a
    horizontal principal axis (a steady rotation) and first contact at that impact are assumed.
    """
    drop = centre_height - centre_above_lowest_point(width, height, impact_tilt)
    return _positive("rotation", rotation) / fall_time(drop, vertical_velocity, g)
