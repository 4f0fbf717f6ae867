"""Landings on the end face's edge with horizontal speed in the cell against the rigid model
(flipopt.physics.edge_impact; the full grid: ``python tools/standing_band.py --horizontal``)."""

from __future__ import annotations

import math

import pytest

from flipopt.box import Box
from flipopt.physics import simulate_flight
from flipopt.physics.edge_impact import DEFAULT_BODY, edge_contact, rest_offset, rigid_standing_band
from flipopt.sim.judge import tilt_deg
from flipopt.sim.scene import Scene
from tools.standing_band import (
    SETTLE_S,
    UPRIGHT_DEG,
    Landing,
    edge_agrees,
    edge_landing_state,
    read_horizontal,
    write_horizontal,
)

BOX = Box()


@pytest.mark.parametrize("horizontal", [(0.3, 0.0), (-0.2, 0.1), (0.0, -0.5)])
def test_the_edge_landing_state_lands_with_the_asked_horizontal_speed(horizontal):
    state = edge_landing_state(BOX, math.radians(19.6), 3.7, 1.8, horizontal=horizontal)
    contact = edge_contact(BOX, simulate_flight(BOX, state).contact_state)
    assert math.degrees(contact.tilt) == pytest.approx(19.6, abs=0.02)  # it starts 0.1 mm high
    assert (contact.spin, contact.impact) == pytest.approx((3.7, 1.8), abs=2e-3)
    assert (contact.lean_speed, contact.lateral_speed) == pytest.approx(horizontal, abs=1e-9)


@pytest.fixture(scope="module")
def scene(robot):
    with Scene(BOX, robot) as s:
        s.reset_arm(s.robot.description.perception_q)
        yield s


def _stands(scene, tilt_deg_: float, spin: float, impact: float, horizontal: tuple[float, float]) -> bool:
    """Whether the landing stands in the cell; if it does, its centre came to rest where rest_offset says
    (within 1 mm along the lean, world x, and not moved along the edge), unless it moved along the edge."""
    state = edge_landing_state(BOX, math.radians(tilt_deg_), spin, impact, horizontal=horizontal)
    contact = simulate_flight(BOX, state).contact_state
    scene.set_box_state(state)
    scene.step(round(SETTLE_S / scene.config.time_step_s))
    final = scene.box_state()
    stood = tilt_deg(BOX, final.R_world_box) < UPRIGHT_DEG
    if stood and horizontal[1] == 0.0:  # speed along the edge rolls it a few mm (up to 12 at 0.5 m/s)
        offset = final.position[:2] - contact.position[:2]
        assert offset[0] == pytest.approx(rest_offset(DEFAULT_BODY, edge_contact(BOX, contact).tilt), abs=1e-3)
        assert offset[1] == pytest.approx(0.0, abs=1e-3)
    return stood


@pytest.mark.slow
@pytest.mark.parametrize("lean", [-0.2, 0.0, 0.2])
def test_the_cell_stands_inside_the_rigid_band_and_not_a_degree_beyond_it(scene, lean):
    """At the quarter flip's landing (3.7 rad/s, 1.8 m/s), with the centre moving towards the lean or away
    from it: a degree inside each edge of the rigid model's band stands, a degree beyond it falls (the
    grid, ``python tools/standing_band.py --horizontal``: 74 of 78 edges within the 0.5 deg step)."""
    band = rigid_standing_band(DEFAULT_BODY, 3.7, 1.8, lean)
    lowest, highest = math.degrees(band.lowest), math.degrees(band.highest)
    assert _stands(scene, lowest + 1.0, 3.7, 1.8, (lean, 0.0))
    assert _stands(scene, highest - 1.0, 3.7, 1.8, (lean, 0.0))
    assert not _stands(scene, lowest - 1.0, 3.7, 1.8, (lean, 0.0))
    assert not _stands(scene, highest + 1.0, 3.7, 1.8, (lean, 0.0))


@pytest.mark.slow
def test_speed_along_the_edge_up_to_half_a_metre_per_second_leaves_the_band_and_more_topples_it(scene):
    """The model ignores speed along the edge up to MAX_LATERAL_SPEED_M_S (0.5 m/s) and refuses more: the cell
    stands inside the band with 0.5 m/s along the edge and nothing with 0.8."""
    band = rigid_standing_band(DEFAULT_BODY, 3.7, 1.8)
    for tilt in (math.degrees(band.lowest) + 1.0, 19.6, math.degrees(band.highest) - 1.0):
        assert _stands(scene, tilt, 3.7, 1.8, (0.0, 0.5))
        assert not _stands(scene, tilt, 3.7, 1.8, (0.0, 0.8))


def test_an_edge_agrees_within_a_tilt_step_or_beyond_the_tilts_tried():
    tilts = (4.0, 4.5, 5.0, 5.5, 6.0)
    assert edge_agrees(5.0, 5.4, tilts, lowest=True) and not edge_agrees(5.0, 5.6, tilts, lowest=True)
    assert edge_agrees(4.0, 1.0, tilts, lowest=True)  # stood from the first tilt tried: the edge lies below
    assert not edge_agrees(4.0, 4.8, tilts, lowest=True)
    assert edge_agrees(6.0, 9.0, tilts, lowest=False) and not edge_agrees(5.0, 9.0, tilts, lowest=False)
    assert edge_agrees(math.nan, math.nan, tilts, lowest=True) and not edge_agrees(math.nan, 5.0, tilts, lowest=True)


def test_the_horizontal_files_read_back(tmp_path):
    landings = [Landing(3.7, 1.8, 19.5, True, -0.1, 0.0, (-0.036, 0.0)), Landing(3.7, 1.8, 20.0, False, -0.1, 0.0)]
    write_horizontal(landings, tmp_path, tilts_deg=(19.5, 20.0))
    assert read_horizontal(tmp_path / "horizontal.csv") == landings
    assert "lowest_agrees" in (tmp_path / "horizontal_band.csv").read_text().splitlines()[0]
