"""The release-target store: an entry reads back bit for bit, a different input or source is a different
entry, a damaged entry is solved again, and the store can be turned off."""

from __future__ import annotations

import numpy as np
import pytest

from flipopt.box import Box, BoxPose
from flipopt.grasp import plan_grasp
from flipopt.physics import FlipSpec
from flipopt.release import release_for_flip, store
from flipopt.release import targets as targets_module
from flipopt.release.envelope import transform_key

BOX = Box()


@pytest.fixture(scope="module")
def grasp(robot):
    return plan_grasp(BOX, BoxPose(0.55, 0.0, 0.0), robot)


@pytest.fixture(scope="module")
def target(robot, grasp):
    return release_for_flip(robot, BOX, FlipSpec("quarter"), grasp.T_link7_box, grasp.grip_axis)


def _same(a, b) -> None:
    for name in ("q", "qd", "centre", "centre_velocity", "omega"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name))
    for name in ("rotation", "run_up_time", "flight_time", "impact_speed", "spin", "velocity_ratio", "iterations",
                 "status", "end", "cost", "half_turns"):
        assert getattr(a, name) == getattr(b, name), name
    for name in ("q_start", "qd_start", "q_rest"):
        np.testing.assert_array_equal(getattr(a.brake, name), getattr(b.brake, name))
    assert (a.brake.line_ratio, a.brake.duration_s) == (b.brake.line_ratio, b.brake.duration_s)


def _key(robot, grasp, **change):
    args = dict(turn="quarter", aim=None, T_key=transform_key(grasp.T_link7_box), spin_axis=grasp.grip_axis,
                table_height=0.0, velocity_margin=0.9, acceleration_margin=0.9)
    args.update(change)
    return store.entry_key(robot, BOX, **args)


def test_an_entry_reads_back_bit_for_bit(target):
    _same(store.from_json(store.to_json(target)), target)


def test_a_new_process_reads_the_solved_target_from_the_store(robot, grasp, target):
    # the solve above wrote the entry; a process without the in-memory cache reads it back
    targets_module._cached_target.cache_clear()
    again = release_for_flip(robot, BOX, FlipSpec("quarter"), grasp.T_link7_box, grasp.grip_axis)
    _same(again, target)


def test_every_input_of_the_solve_is_in_the_key(robot, grasp):
    base = _key(robot, grasp)
    changes = [dict(turn="half"), dict(aim=0.95), dict(spin_axis=(grasp.grip_axis + 1) % 3), dict(table_height=0.01),
               dict(velocity_margin=0.8), dict(acceleration_margin=0.8),
               dict(T_key=transform_key(grasp.T_link7_box @ np.diag([1.0, -1.0, -1.0, 1.0])))]
    keys = {_key(robot, grasp, **change) for change in changes}
    assert base not in keys and len(keys) == len(changes)
    assert store.entry_key(robot, Box(mass=0.25), "quarter", None, transform_key(grasp.T_link7_box),
                           grasp.grip_axis, 0.0, 0.9, 0.9) != base


def test_a_change_to_the_source_is_a_new_key(robot, grasp, monkeypatch):
    base = _key(robot, grasp)
    monkeypatch.setattr(store, "_code_fingerprint", lambda: "edited")
    assert _key(robot, grasp) != base


def test_a_damaged_entry_is_solved_again(robot, grasp, target, monkeypatch, tmp_path):
    monkeypatch.setenv(store.CACHE_ENV, str(tmp_path))
    key = _key(robot, grasp)
    assert store.load(key) is None
    store.save(key, target)
    path = tmp_path / "release-targets" / f"{key}.json"
    _same(store.load(key), target)
    path.write_text(path.read_text()[:-20])
    assert store.load(key) is None
    assert not list(path.parent.glob("*.tmp"))


def test_the_store_can_be_turned_off(robot, grasp, target, monkeypatch):
    monkeypatch.setenv(store.CACHE_ENV, "off")
    assert store.cache_dir() is None
    key = _key(robot, grasp)
    store.save(key, target)
    assert store.load(key) is None
