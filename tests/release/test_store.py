"""The release-target store: an entry reads back bit for bit, a different input or source is a different
entry, a damaged entry is solved again, and the store can be turned off."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from flipopt.box import Box, BoxPose
from flipopt.grasp import plan_grasp
from flipopt.physics import FlipSpec
from flipopt.problem import FlipProblem, RobotIdentity, matrix_key
from flipopt.release import store
from flipopt.release.targets import ReleaseTargets

BOX = Box()


@pytest.fixture(scope="module")
def grasp(robot):
    return plan_grasp(BOX, BoxPose(0.55, 0.0, 0.0), robot)


def problem_of(model, grasp, **change) -> FlipProblem:
    return replace(FlipProblem.of_grasp(RobotIdentity.of(model), grasp, FlipSpec("quarter")), **change)


@pytest.fixture(scope="module")
def target(releases, robot, grasp):
    return releases.best(problem_of(robot, grasp))


def _same(a, b) -> None:
    for name in ("q", "qd", "centre", "centre_velocity", "omega"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name))
    for name in ("rotation", "run_up_time", "flight_time", "impact_speed", "spin", "velocity_ratio", "iterations",
                 "status", "end", "cost", "half_turns"):
        assert getattr(a, name) == getattr(b, name), name
    for name in ("q_start", "qd_start", "q_rest"):
        np.testing.assert_array_equal(getattr(a.brake, name), getattr(b.brake, name))
    assert (a.brake.line_ratio, a.brake.duration_s) == (b.brake.line_ratio, b.brake.duration_s)


def _key(model, grasp, **change):
    return store.entry_key(problem_of(model, grasp, **change))


def test_an_entry_reads_back_bit_for_bit(target):
    _same(store.from_json(store.to_json(target)), target)


def test_a_new_process_reads_the_solved_target_from_the_store(robot, grasp, target):
    # the solve above wrote the entry; a new ReleaseTargets (as in a new process) reads it back
    again = ReleaseTargets(robot).best(problem_of(robot, grasp))
    _same(again, target)


def test_every_input_of_the_solve_is_in_the_key(robot, grasp):
    base = _key(robot, grasp)
    moved = np.eye(4)
    moved[0, 3] = 0.1
    identity = RobotIdentity.of(robot)
    changes = [dict(flip=FlipSpec("half")), dict(flip=FlipSpec("quarter", 0.95)),
               dict(spin_axis=(grasp.grip_axis + 1) % 3), dict(table_height=0.01),
               dict(velocity_margin=0.8), dict(acceleration_margin=0.8),
               dict(T_link7_box=matrix_key(grasp.T_link7_box @ np.diag([1.0, -1.0, -1.0, 1.0]))),
               dict(box=Box(mass=0.25)), dict(robot=RobotIdentity.of(robot.at_base(moved))),
               dict(robot=replace(identity, files_sha256="another description")),
               dict(robot=replace(identity, limits=(identity.limits[0], identity.limits[1],
                                                    tuple(0.5 * v for v in identity.limits[2]),
                                                    identity.limits[3], identity.limits[4])))]
    keys = {_key(robot, grasp, **change) for change in changes}
    assert base not in keys and len(keys) == len(changes)


def test_a_zero_of_either_sign_is_the_same_key(robot, grasp):
    """A rotation's zeros come out of a product as 0.0 or -0.0 from pose to pose (the same grasp frame):
    both name one entry, so the release is solved once for every pose."""
    frame = list(matrix_key(grasp.T_link7_box))
    zero = next(i for i, v in enumerate(frame) if v == 0.0)
    flipped = frame.copy()
    flipped[zero] = -frame[zero]
    assert str(flipped[zero]) != str(frame[zero])  # the two zeros print apart
    assert _key(robot, grasp, T_link7_box=tuple(flipped)) == _key(robot, grasp, T_link7_box=tuple(frame))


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
