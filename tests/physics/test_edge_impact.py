"""The landing on the end face's edge with horizontal speed (flipopt.physics.edge_impact): the closed forms
against impulses solved in 3D and the pivot's equation of motion integrated, the equivalent spin, the
bands' monotonicity, and the rigid band against the band measured in the cell."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from scipy.integrate import solve_ivp

from flipopt.box import Box
from flipopt.errors import InvalidValueError
from flipopt.physics import BoxState, rotation_about_axis
from flipopt.physics.edge_impact import (
    DEFAULT_BODY,
    EdgeContact,
    TippingBody,
    edge_contact,
    edge_impact,
    equivalent_spin,
    moving_standing_band,
    pivot_rate,
    rest_offset,
    rigid_standing_band,
    small_angle_band,
)
from flipopt.physics.flight import GRAVITY
from flipopt.physics.standing import _BAND_DEG

BOX = Box()
Y = np.array([0.0, 1.0, 0.0])
Z = np.array([0.0, 0.0, 1.0])
TOP = math.atan2(0.08, 0.20)


def contact_state(tilt: float, spin: float, impact: float, lean: float = 0.0, lateral: float = 0.0,
                  yaw: float = 0.0) -> BoxState:
    """The default box at first contact on its end face's edge, leaning ``tilt`` towards +x (turned by ``yaw``
    about z), turning towards upright at ``spin`` about y, with the centre's velocity (lean, lateral, -impact)."""
    R0 = np.column_stack([Z, Y, -np.array([1.0, 0.0, 0.0])])  # box x up, y along y, z along -x
    turn = rotation_about_axis(Z, yaw)
    R = turn @ rotation_about_axis(Y, tilt) @ R0
    position = np.array([0.0, 0.0, -float((BOX.corners() @ R.T)[:, 2].min())])
    return BoxState(position, R, turn @ np.array([lean, lateral, -impact]), turn @ (-spin * Y))


def impulse_at(box: Box, state: BoxState, point: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The impulse that stops ``point`` (world) of the box dead, solved in 3D: (impulse [N s], velocity
    [m/s] and angular velocity [rad/s] after it)."""
    r = point - state.position
    inv = np.linalg.inv(state.R_world_box @ box.inertia @ state.R_world_box.T)
    cross = np.array([[0.0, -r[2], r[1]], [r[2], 0.0, -r[0]], [-r[1], r[0], 0.0]])
    K = np.eye(3) / box.mass - cross @ inv @ cross
    v_point = state.velocity + np.cross(state.omega_world, r)
    P = np.linalg.solve(K, -v_point)
    return P, state.velocity + P / box.mass, state.omega_world + inv @ np.cross(r, P)


def lowest_edge_midpoint(box: Box, state: BoxState) -> np.ndarray:
    corners = state.corners_world(box)
    low = corners[np.argsort(corners[:, 2])[:2]]
    assert abs(low[0, 2] - low[1, 2]) < 1e-9  # the edge touches along its length
    return low.mean(axis=0)


landings = st.tuples(st.floats(math.radians(5), math.radians(35)), st.floats(0.0, 8.0), st.floats(0.5, 4.0),
                     st.floats(-0.5, 0.5), st.floats(0.0, 2 * math.pi))


@given(landings)
def test_the_pivot_rate_is_the_angular_momentum_about_the_edge_kept_through_the_impact(landing):
    """pivot_rate's closed form against the impulse that stops the edge, solved in 3D at any yaw; and the
    friction the impact needs against that impulse's tangential to normal ratio."""
    tilt, spin, impact, lean, yaw = landing
    state = contact_state(tilt, spin, impact, lean, yaw=yaw)
    contact = edge_contact(BOX, state)
    assert contact.tilt == pytest.approx(tilt, abs=1e-12)
    assert (contact.spin, contact.impact, contact.lean_speed) == pytest.approx((spin, impact, lean), abs=1e-12)
    assert contact.lateral_speed == pytest.approx(0.0, abs=1e-12)
    P, _, omega = impulse_at(BOX, state, lowest_edge_midpoint(BOX, state))
    k = rotation_about_axis(Z, yaw) @ Y
    rate = pivot_rate(DEFAULT_BODY, tilt, spin, impact, lean)
    assert -omega @ k == pytest.approx(rate, abs=1e-9)
    assert np.linalg.norm(np.cross(omega, k)) < 1e-9  # only about the edge
    verdict = edge_impact(DEFAULT_BODY, tilt, spin, impact, lean)
    if P[2] > 1e-6:
        assert verdict.friction_needed == pytest.approx(np.hypot(P[0], P[1]) / P[2], rel=1e-9)


def test_the_far_edge_keeps_e_of_the_rate_and_the_contact_edge_lifts():
    """Housner's ratio e = 1 - m W^2/(2 I_E) (0.793 for the default box) against the impulse that stops the far
    edge of a box arriving upright while pivoting about the contact edge."""
    R = np.column_stack([Z, Y, -np.array([1.0, 0.0, 0.0])])
    rate = 3.0
    omega = -rate * Y
    edge = np.array([0.04, 0.0, 0.0])  # the contact edge at +x, the centre 0.1 m above the table
    centre = np.array([0.0, 0.0, 0.1])
    state = BoxState(centre, R, np.cross(omega, centre - edge), omega)
    _, v, w = impulse_at(BOX, state, np.array([-0.04, 0.0, 0.0]))
    assert DEFAULT_BODY.far_edge_ratio == pytest.approx(1 - 1.5 * math.sin(TOP) ** 2, rel=1e-12)
    assert -w[1] / rate == pytest.approx(DEFAULT_BODY.far_edge_ratio, rel=1e-9)
    assert (v + np.cross(w, edge - centre))[2] > 0  # the contact edge leaves the table


def _pivot(body: TippingBody, delta: float, rate: float) -> tuple[str, float]:
    """Integrate I_E psi'' = m g rho sin psi (psi: the line from the edge to the centre, from vertical, positive
    over the end face) from (delta, rate): ("upright", the rate there) or ("back", nan) once the centre is
    0.3 rad past the contact edge."""
    k = body.mass * GRAVITY * body.half_diagonal / body.edge_inertia

    def upright(_, y):
        return y[0] - body.window_top

    def back(_, y):
        return y[0] + 0.3

    upright.terminal = back.terminal = True  # type: ignore[attr-defined]
    sol = solve_ivp(lambda _, y: [y[1], k * math.sin(y[0])], (0, 5), [delta, rate], events=[upright, back],
                    rtol=1e-11, atol=1e-12)
    if sol.t_events[0].size:
        return "upright", float(sol.y_events[0][0][1])
    assert sol.t_events[1].size, "neither upright nor back in 5 s"
    return "back", math.nan


@pytest.mark.parametrize("tilt_deg", [12.0, 19.6, 21.8, 23.0, 25.0])
@pytest.mark.parametrize("lean", [-0.2, 0.0, 0.1, 0.3])
def test_the_rate_at_upright_and_the_fall_back_follow_the_pivots_equation_of_motion(tilt_deg, lean):
    tilt = math.radians(tilt_deg)
    verdict = edge_impact(DEFAULT_BODY, tilt, 3.7, 1.8, lean)
    outcome, rate = _pivot(DEFAULT_BODY, TOP - tilt, verdict.pivot_rate)
    if verdict.falls_back:
        assert outcome == "back"
    else:
        assert outcome == "upright"
        assert rate == pytest.approx(verdict.upright_rate, rel=1e-7)
        assert verdict.far_edge_rate == pytest.approx(DEFAULT_BODY.far_edge_ratio * rate, rel=1e-7)


def test_a_pivot_rate_just_short_of_the_barrier_falls_back_and_just_over_it_does_not():
    """The fall-back margin's zero is the energy barrier of the contact edge, on both sides of the window's top."""
    body = DEFAULT_BODY
    omega_g = body.gravity_rate()
    for delta in (math.radians(4.0), math.radians(-3.0)):
        barrier = math.sqrt(2.0) * omega_g * math.sin(0.5 * delta)  # the rate whose margin is zero
        assert _pivot(body, delta, -barrier - 1e-3)[0] == "back"
        assert _pivot(body, delta, -barrier + 1e-3)[0] == "upright"


def test_the_equivalent_spin_is_the_spin_without_horizontal_speed():
    assert equivalent_spin(DEFAULT_BODY, 0.34, 3.7, 0.0) == 3.7
    # 28 rad/s per m/s for the default box: m rho / I_c = 3 / rho
    slope = (3.7 - equivalent_spin(DEFAULT_BODY, TOP, 3.7, 0.1)) / 0.1
    assert slope == pytest.approx(3 / DEFAULT_BODY.half_diagonal, rel=1e-12)
    assert slope == pytest.approx(27.9, abs=0.1)


@given(landings)
def test_a_landing_with_lean_speed_is_judged_as_one_at_its_equivalent_spin_without(landing):
    tilt, spin, impact, lean, _ = landing
    moving = edge_impact(DEFAULT_BODY, tilt, spin, impact, lean)
    still = edge_impact(DEFAULT_BODY, tilt, equivalent_spin(DEFAULT_BODY, tilt, spin, lean), impact, 0.0)
    assert still.pivot_rate == pytest.approx(moving.pivot_rate, abs=1e-12)
    assert still.stands == moving.stands


def test_speed_towards_the_lean_takes_from_the_pivot_rate_and_lowers_the_band():
    leans = np.linspace(-0.3, 0.3, 13)
    rates = [pivot_rate(DEFAULT_BODY, math.radians(19.6), 3.7, 1.8, u) for u in leans]
    assert np.all(np.diff(rates) < 0)
    bands = [rigid_standing_band(DEFAULT_BODY, 3.7, 1.8, u) for u in leans]
    assert np.all(np.diff([b.highest for b in bands]) < 0)
    assert np.all(np.diff([b.lowest for b in bands]) <= 0)
    # about 19 deg per m/s at the quarter flip's landing, on both edges
    slope = (bands[-1].highest - bands[0].highest) / 0.6
    assert math.degrees(slope) == pytest.approx(-19.0, abs=1.5)


def test_more_spin_raises_both_edges_and_a_faster_impact_narrows_the_band():
    spins = [rigid_standing_band(DEFAULT_BODY, w, 2.0) for w in (3.0, 4.0, 5.0, 6.0)]
    assert np.all(np.diff([b.lowest for b in spins]) > 0) and np.all(np.diff([b.highest for b in spins]) > 0)
    impacts = [rigid_standing_band(DEFAULT_BODY, 4.0, v) for v in (1.5, 2.0, 2.5, 3.0, 3.5)]
    assert np.all(np.diff([b.highest - b.lowest for b in impacts]) < 0)


def test_the_rigid_band_is_the_measured_band_within_its_tilt_step():
    """No parameter is fitted: at no horizontal speed the rigid model's band edges lie within 0.7 deg of
    all 40 measured ones (docs/results/standing/band.csv, 0.5 deg steps of tilt: the measured edges are
    the outermost tilts that stood, so the true edge lies up to a step beyond them), 37 within the step."""
    beyond = []
    for (spin, impact), (lo, hi) in _BAND_DEG.items():
        band = rigid_standing_band(DEFAULT_BODY, spin, impact)
        lowest, highest = math.degrees(band.lowest), math.degrees(band.highest)
        assert lo - 0.7 < lowest < lo + 0.2, (spin, impact)
        assert hi - 0.2 < highest < hi + 0.7, (spin, impact)
        beyond += [lowest < lo - 0.5, highest > hi + 0.5]
    assert sum(beyond) <= 3  # 37 of the 40 edges within a step, the others 0.01-0.17 deg beyond it


def test_the_closed_form_band_is_the_exact_one_at_small_angles():
    for spin in (2.0, 3.7, 6.0):
        for impact in (1.5, 1.8, 2.5, 3.5):
            for lean in (-0.3, 0.0, 0.3):
                exact = rigid_standing_band(DEFAULT_BODY, spin, impact, lean)
                closed = small_angle_band(DEFAULT_BODY, spin, impact, lean)
                assert closed.highest == pytest.approx(exact.highest, abs=math.radians(0.1))
                assert closed.lowest == pytest.approx(exact.lowest, abs=math.radians(0.5))
    with pytest.raises(InvalidValueError, match=r"1\.187 m/s"):
        small_angle_band(DEFAULT_BODY, 3.7, 1.0)


def test_the_moving_band_is_the_rigid_one_flagged_outside_what_the_cell_checked():
    for spin, impact, lean in ((3.0, 1.5, 0.0), (3.7, 1.8, -0.2), (5.5, 3.2, 0.3)):
        moving, rigid = moving_standing_band(spin, impact, lean), rigid_standing_band(DEFAULT_BODY, spin, impact, lean)
        assert (moving.lowest, moving.highest) == (rigid.lowest, rigid.highest)
        assert not moving.extrapolated
    assert moving_standing_band(3.7, 1.8, 0.5).extrapolated and moving_standing_band(8.0, 1.8).extrapolated
    assert moving_standing_band(3.7, 1.8, 0.3).lowest >= 0.0
    # along the edge: unchanged to 0.5 m/s, nothing beyond (the cell falls onto its side from 0.75)
    assert moving_standing_band(3.7, 1.8, 0.0, -0.5).highest == moving_standing_band(3.7, 1.8).highest
    assert moving_standing_band(3.7, 1.8, 0.0, 0.6).empty


def test_the_centre_comes_to_rest_over_the_end_faces_middle():
    assert rest_offset(DEFAULT_BODY, TOP) == pytest.approx(-0.04)
    assert rest_offset(DEFAULT_BODY, math.radians(19.6)) == pytest.approx(-0.036, abs=5e-4)
    assert rest_offset(DEFAULT_BODY, 0.0) == pytest.approx(0.0, abs=1e-15)  # landing flat: it is there


def test_a_flip_about_another_axis_has_its_own_body():
    body = TippingBody.from_box(BOX, spin_axis=2)
    assert (body.width, body.height) == (0.05, 0.20)
    assert body.inertia == pytest.approx(BOX.inertia[2, 2])
    assert body.window_top == pytest.approx(math.atan2(0.05, 0.2))


@pytest.mark.parametrize("call", [
    lambda: TippingBody(0.0, 0.2, 0.2, 1e-3),
    lambda: TippingBody(0.08, 0.2, math.nan, 1e-3),
    lambda: EdgeContact(-0.1, 3.0, 1.8),
    lambda: EdgeContact(0.3, math.inf, 1.8),
    lambda: edge_impact(DEFAULT_BODY, 0.3, 3.0, 1.8, math.nan),
    lambda: pivot_rate(DEFAULT_BODY, 0.3, math.nan, 1.8),
    lambda: equivalent_spin(DEFAULT_BODY, 0.3, 3.0, math.inf),
    lambda: rigid_standing_band(DEFAULT_BODY, 3.0, 0.0),
    lambda: rigid_standing_band(DEFAULT_BODY, 3.0, 1.8, g=-9.81),
    lambda: moving_standing_band(3.0, 1.8, math.nan),
    lambda: moving_standing_band(3.0, -1.8),
    lambda: rest_offset(DEFAULT_BODY, math.nan),
])
def test_bad_inputs_raise_invalid_value_errors_naming_the_field(call):
    with pytest.raises(InvalidValueError, match=r"must (be|lie)"):
        call()
