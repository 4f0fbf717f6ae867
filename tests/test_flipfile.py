"""The exchange files flip.csv + flip.json: lossless round trip, atomic writes, typed errors."""

from __future__ import annotations

import json
import re
from dataclasses import replace
import math
import os
import tempfile
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import flipopt.io.flipfile as flipfile
from flipopt.box import Box, BoxPose
from flipopt.errors import InvalidValueError, TrajectoryFormatError
from flipopt.io import (
    CSV_HEADER,
    SCHEMA,
    read_flip,
    read_trajectory_csv,
    write_flip,
    write_trajectory_csv,
)
from flipopt.records import FlipRecord, LandingTolerance, PredictedLanding, ReleaseState
from flipopt.trajectory import NUMERIC_COLUMNS, Trajectory

HEADER = (
    "t,q1,q2,q3,q4,q5,q6,q7,qd1,qd2,qd3,qd4,qd5,qd6,qd7,qdd1,qdd2,qdd3,qdd4,qdd5,qdd6,qdd7,gripper,phase"
)


def rotation_z(angle: float) -> np.ndarray:
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1.0]])


def transform(angle: float, p) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3] = rotation_z(angle)
    T[:3, 3] = p
    return T


def make_trajectory(n: int = 20, seed: int = 0) -> Trajectory:
    rng = np.random.default_rng(seed)
    t = np.cumsum(rng.uniform(0.001, 0.1, n)) / 3.0  # awkward binary fractions
    phases = tuple(("approach", "grasp", "toss", "release")[min(3, 4 * k // n)] for k in range(n))
    return Trajectory(
        t=t, q=rng.normal(size=(n, 7)) / 7.0, qd=rng.normal(size=(n, 7)) * 1e-7, qdd=rng.normal(size=(n, 7)) * 1e5,
        gripper=rng.uniform(0, 0.11, n), phase=phases, release_time=float(t[2 * n // 3]),
    )


def make_record(**changes) -> FlipRecord:
    values = dict(
        planner="casadi_nlp",
        robot_name="iiwa14_wsg50",
        T_world_base=transform(0.1, [0.0, 0.0, 0.02]),
        table_height=0.74,
        box=Box(size=(0.2, 0.05, 0.08), mass=0.2, friction=0.8, restitution=0.1),
        box_pose=BoxPose(0.6, -0.1, 0.3),
        T_link7_box=transform(math.pi / 3, [0.0, 0.0, 0.21]),
        release=ReleaseState([0.5, 0.1, 1.1], [0.3, 0.0, 1.7], [0.0, -9.5, 0.0]),
        predicted_landing=PredictedLanding(time=0.9, tilt_deg=4.5, window_deg=(-12.0, 15.0), xy=[0.72, 0.1]),
        sim={"upright": True, "final_tilt_deg": 1.25, "engine": "pybullet"},
        timings={"build_s": 0.01, "solve_s": 1.5},
    )
    values.update(changes)
    return FlipRecord(**values)


def temp_files(directory: Path) -> list[str]:
    return [p.name for p in directory.iterdir() if p.name.endswith(".tmp")]


def as_schema_5(doc: dict, schema: str = "flipopt.flip/5") -> dict:
    """A written (schema 6) document with the key names of schema 1-5 and ``schema``."""
    return {**flipfile._from_6(doc), "schema": schema}


def assert_same_trajectory(a: Trajectory, b: Trajectory) -> None:
    assert np.array_equal(a.as_table(), b.as_table())
    assert a.phase == b.phase and a.release_time == b.release_time


# ----- round trip -----------------------------------------------------------------------------------


def test_round_trip_is_exact(tmp_path):
    traj, record = make_trajectory(), make_record()
    csv_path, json_path = write_flip(tmp_path, traj, record)
    assert (csv_path.name, json_path.name) == ("flip.csv", "flip.json")
    back, back_record = read_flip(tmp_path)
    assert_same_trajectory(back, traj)
    assert back_record == record
    assert back_record.box == record.box and back_record.sim == record.sim
    assert sorted(p.name for p in tmp_path.iterdir()) == ["flip.csv", "flip.json"]


TOLERANCE = LandingTolerance(spin_low_pct=7.5, spin_high_pct=3.25, early_ms=4.0, late_ms=11.5, offset_mm=6.0,
                             velocity_m_s=0.05, band_deg=(17.5, 23.75))


def test_a_tolerance_round_trips(tmp_path):
    landing = PredictedLanding(time=0.9, tilt_deg=4.5, window_deg=(-12.0, 15.0), xy=[0.72, 0.1], tolerance=TOLERANCE)
    write_flip(tmp_path, make_trajectory(), make_record(predicted_landing=landing))
    doc = json.loads((tmp_path / "flip.json").read_text())
    assert set(doc["predicted_landing"]["tolerance"]) == {
        "spin_low_pct", "spin_high_pct", "early_ms", "late_ms", "offset_mm", "velocity_m_s", "band_deg",
        "at_search_limit"}
    _, record = read_flip(tmp_path)
    assert record.predicted_landing.tolerance == TOLERANCE and TOLERANCE.spin_pct == 3.25


def test_a_version_1_file_without_a_tolerance_still_reads(tmp_path):
    write_flip(tmp_path, make_trajectory(), make_record())
    doc = as_schema_5(json.loads((tmp_path / "flip.json").read_text()), "flipopt.flip/1")
    del doc["predicted_landing"]["tolerance"]
    (tmp_path / "flip.json").write_text(json.dumps(doc))
    _, record = read_flip(tmp_path)
    assert record.predicted_landing.tolerance is None and record == make_record()


def test_a_version_2_file_without_a_target_or_a_rest_point_still_reads(tmp_path):
    record = replace(make_record(), land_at=(0.45, -0.2))
    write_flip(tmp_path, make_trajectory(), record)
    _, back = read_flip(tmp_path)
    assert back.land_at == (0.45, -0.2)
    doc = as_schema_5(json.loads((tmp_path / "flip.json").read_text()), "flipopt.flip/2")
    del doc["land_at"], doc["predicted_landing"]["rest_xy"]
    (tmp_path / "flip.json").write_text(json.dumps(doc))
    _, old = read_flip(tmp_path)
    assert old.land_at is None and old.predicted_landing.rest_xy is None


def test_a_centre_of_mass_offset_round_trips_and_a_version_4_file_reads_as_uniform(tmp_path):
    heavy = Box((0.2, 0.05, 0.08), 0.2, com_offset=(0.02, 0.0, -0.01))
    write_flip(tmp_path, make_trajectory(), replace(make_record(), box=heavy))
    doc = json.loads((tmp_path / "flip.json").read_text())
    assert doc["box"]["com_offset_m"] == [0.02, 0.0, -0.01]
    _, back = read_flip(tmp_path)
    assert back.box == heavy
    doc = as_schema_5(doc, "flipopt.flip/4")
    del doc["box"]["com_offset"]
    (tmp_path / "flip.json").write_text(json.dumps(doc))
    _, old = read_flip(tmp_path)
    assert not old.box.has_com_offset
    doc["schema"] = "flipopt.flip/5"
    doc["box"]["com_offset"] = [0.5, 0.0, 0.0]
    (tmp_path / "flip.json").write_text(json.dumps(doc))
    with pytest.raises(TrajectoryFormatError, match="outside the box"):
        read_flip(tmp_path)


def test_a_cylinder_round_trips_and_a_version_3_file_reads_as_a_box(tmp_path):
    can = Box.cylinder(0.066, 0.101, 0.349)
    write_flip(tmp_path, make_trajectory(), replace(make_record(), box=can))
    doc = json.loads((tmp_path / "flip.json").read_text())
    assert doc["schema"] == "flipopt.flip/6" and doc["box"]["shape"] == "cylinder"
    _, back = read_flip(tmp_path)
    assert back.box == can
    doc = as_schema_5(doc, "flipopt.flip/3")
    del doc["box"]["shape"]
    doc["box"]["size"] = [0.2, 0.05, 0.08]
    (tmp_path / "flip.json").write_text(json.dumps(doc))
    _, old = read_flip(tmp_path)
    assert old.box.shape == "box" and old.box.size == (0.2, 0.05, 0.08)


def test_a_negative_or_malformed_tolerance_is_refused(tmp_path):
    with pytest.raises(InvalidValueError, match=r"LandingTolerance\.late_ms must be >= 0"):
        LandingTolerance(1.0, 1.0, 1.0, -1.0, 1.0, 0.1, (17.0, 23.0))
    landing = PredictedLanding(time=0.9, tilt_deg=4.5, window_deg=(-12.0, 15.0), xy=[0.72, 0.1], tolerance=TOLERANCE)
    write_flip(tmp_path, make_trajectory(), make_record(predicted_landing=landing))
    doc = json.loads((tmp_path / "flip.json").read_text())
    doc["predicted_landing"]["tolerance"]["late_ms"] = "soon"
    (tmp_path / "flip.json").write_text(json.dumps(doc))
    with pytest.raises(TrajectoryFormatError, match=r"predicted_landing\.tolerance\.late_ms"):
        read_flip(tmp_path)


def test_csv_layout_is_the_exchange_format(tmp_path):
    traj = make_trajectory(n=3)
    path = write_trajectory_csv(tmp_path / "only.csv", traj)
    lines = path.read_text(encoding="utf-8").split("\n")
    assert lines[0] == HEADER == ",".join(CSV_HEADER)
    assert len(lines) == 1 + 3 + 1 and lines[-1] == ""  # header, rows, final newline
    fields = lines[2].split(",")
    assert [float(v) for v in fields[:-1]] == traj.as_table()[1].tolist() and fields[-1] == traj.phase[1]
    assert fields[0] == repr(float(traj.t[1]))


def test_json_has_the_documented_keys(tmp_path):
    _, json_path = write_flip(tmp_path, make_trajectory(), make_record(timings=None))
    doc = json.loads(json_path.read_text())
    assert set(doc) == {
        "schema", "planner", "robot", "table_height_m", "box", "box_pose", "release_time_s", "T_link7_box",
        "release", "predicted_landing", "sim", "timings", "land_at_m",
    }
    assert doc["schema"] == SCHEMA == "flipopt.flip/6" and doc["land_at_m"] is None and doc["timings"] is None
    assert set(doc["robot"]) == {"name", "T_world_base"} and np.array(doc["robot"]["T_world_base"]).shape == (4, 4)
    assert set(doc["box"]) == {"shape", "size_m", "mass_kg", "friction", "restitution", "com_offset_m"}
    assert set(doc["release"]) == {"position_m", "velocity_m_s", "angular_velocity_rad_s"}
    assert set(doc["predicted_landing"]) == {"time_s", "tilt_deg", "window_deg", "xy_m", "rest_xy_m", "tolerance"}
    assert doc["predicted_landing"]["tolerance"] is None
    assert doc["release_time_s"] == make_trajectory().release_time
    assert doc["box_pose"] == {"x_m": 0.6, "y_m": -0.1, "yaw_rad": 0.3}


@pytest.mark.parametrize("given_as", ["dir", "csv", "json"])
def test_paths_given_as_directory_csv_or_json(tmp_path, given_as):
    traj = make_trajectory()
    csv_path, json_path = write_flip(tmp_path / "toss_01.csv", traj, make_record())
    assert json_path == tmp_path / "toss_01.json"
    target = {"dir": None, "csv": csv_path, "json": json_path}[given_as]
    if target is None:
        write_flip(tmp_path / "new_dir", traj, make_record())
        target = tmp_path / "new_dir"
    back, _ = read_flip(target)
    assert_same_trajectory(back, traj)


def test_csv_alone_reads_without_a_release(tmp_path):
    traj = make_trajectory()
    path = write_trajectory_csv(tmp_path / "play.csv", traj)
    alone = read_trajectory_csv(path)
    assert alone.release_time is None and np.array_equal(alone.as_table(), traj.as_table())
    assert read_trajectory_csv(path, release_time=traj.release_time).release_time == traj.release_time


finite = st.floats(allow_nan=False, allow_infinity=False, width=64)
label_char = st.one_of(st.characters(categories=["L", "M", "N", "P", "S"], exclude_characters=',"'), st.just(" "))


@st.composite
def trajectories(draw) -> Trajectory:
    n = draw(st.integers(2, 12))
    t = sorted(draw(st.lists(st.floats(-1e9, 1e9, allow_nan=False), min_size=n, max_size=n, unique=True)))
    rows = st.lists(st.lists(finite, min_size=7, max_size=7), min_size=n, max_size=n)
    release = draw(st.sampled_from(t)) if draw(st.booleans()) else 0.5 * (t[0] + t[-1])
    return Trajectory(
        t=t, q=draw(rows), qd=draw(rows), qdd=draw(rows),
        gripper=draw(st.lists(st.floats(0.0, 1e300), min_size=n, max_size=n)),
        phase=tuple(draw(st.lists(st.text(label_char, max_size=6), min_size=n, max_size=n))),
        release_time=release,
    )


@settings(max_examples=60, deadline=None)
@given(traj=trajectories())
def test_round_trip_of_random_trajectories_is_exact(traj):
    with tempfile.TemporaryDirectory() as directory:
        write_flip(directory, traj, make_record())
        back, record = read_flip(directory)
    assert np.array_equal(back.as_table(), traj.as_table())
    signs = np.signbit(traj.as_table())  # -0.0 stays -0.0
    assert np.array_equal(np.signbit(back.as_table()), signs)
    assert back.phase == traj.phase and back.release_time == traj.release_time and record == make_record()


# ----- schema 6: every key says its unit; schema 5 still reads -------------------------------------

DATA = Path(__file__).resolve().parent / "data"
FLIP5 = DATA / "flip5"  # written by flipopt's writer of schema 5 (tests/data/flip5/README.md)

UNIT_SUFFIXES = ("_m", "_s", "_kg", "_rad", "_m_s", "_rad_s", "_deg", "_ms", "_mm", "_pct", "_fraction", "_ratio")
"""The units a flip.json key may end with (docs/exchange-format.md, "Frames and units")."""

UNITLESS = {
    # sections (objects; their keys are checked)
    "robot", "box", "box_pose", "release", "predicted_landing", "tolerance", "sim", "release_measured",
    "perception", "truth", "cell", "timings", "diagnostics", "residuals", "flip",
    # names, texts, flags, counts and coefficients
    "schema", "planner", "name", "shape", "friction", "restitution", "at_search_limit", "upright", "at_rest",
    "bounced", "tipped", "reason", "tracking", "status", "iterations", "notes", "turn", "description_sha256", "joints",
}
"""The flip.json keys that are unitless by nature; a new key needs a unit suffix or a place here (and a
row in docs/exchange-format.md)."""

TRANSFORM = re.compile(r"T_[a-z0-9]+_[a-z0-9]+")
"""A 4x4 homogeneous transform ``T_a_b`` (frame b in frame a): translation in m, rotation unitless."""


def keys_without_a_unit(doc: Any, path: str = "") -> list[str]:
    """The dotted paths of the keys in ``doc`` that neither end with a unit nor are unitless by nature."""
    bad: list[str] = []
    if isinstance(doc, dict):
        for key, value in doc.items():
            where = f"{path}.{key}" if path else key
            if TRANSFORM.fullmatch(key):
                ok = np.array(value).shape == (4, 4)
            else:
                ok = key in UNITLESS or key.endswith(UNIT_SUFFIXES)
            bad += ([] if ok else [where]) + keys_without_a_unit(value, where)
    return bad


def key_paths(doc: Any, path: str = "") -> list[str]:
    """Every key's dotted path in ``doc``; a section of free names (``diagnostics.residuals``) as itself."""
    if not isinstance(doc, dict) or path == "diagnostics.residuals":
        return []
    paths = []
    for key, value in doc.items():
        where = f"{path}.{key}" if path else key
        paths += [where, *key_paths(value, where)]
    return paths


@pytest.fixture(scope="module")
def simulated_flip_json(tmp_path_factory) -> dict:
    """The flip.json of a simulated flip to a place, perceived, with its tolerance: every section present."""
    from flipopt.run import run_flip

    out = tmp_path_factory.mktemp("simulated")
    run = run_flip((0.6, 0.1, 0.3), planner="ik", land_at=(0.45, 0.3), noise_sigma=0.001, seed=3,
                   out_dir=out)
    assert run.success, run.verdict.reason
    return json.loads((out / "flip.json").read_text())


def test_every_key_of_a_written_flip_json_has_a_unit_in_its_name_or_none_by_nature(simulated_flip_json):
    doc = simulated_flip_json
    assert doc["schema"] == SCHEMA and {"sim", "timings", "diagnostics"} <= set(doc)
    assert doc["predicted_landing"]["tolerance"] is not None and doc["sim"]["perception"]["truth"]
    assert keys_without_a_unit(doc) == []
    record = make_record(sim=None, diagnostics={"flip": {"turn": 4.36, "aim": 0.95}, "residuals": {"x_m": 0.0}})
    assert keys_without_a_unit(flipfile.record_to_json(record, 0.8)) == []
    assert keys_without_a_unit({"box": {"mass": 1.0}, "T_world_base": [1.0]}) == ["box.mass", "T_world_base"]


def test_every_key_of_a_written_flip_json_is_documented(simulated_flip_json):
    page = (Path(__file__).resolve().parents[1] / "docs" / "exchange-format.md").read_text(encoding="utf-8")
    missing = [path for path in key_paths(simulated_flip_json) if f"`{path}`" not in page]
    assert missing == [], f"docs/exchange-format.md has no row for: {', '.join(missing)}"


def test_a_capped_tolerance_says_it_is_a_cap(tmp_path):
    capped = replace(TOLERANCE, late_ms=50.0, offset_mm=50.0)
    assert capped.at_search_limit() == ("late_ms", "offset_mm") and TOLERANCE.at_search_limit() == ()
    landing = PredictedLanding(time=0.9, tilt_deg=4.5, window_deg=(-12.0, 15.0), xy=[0.72, 0.1], tolerance=capped)
    write_flip(tmp_path, make_trajectory(), make_record(predicted_landing=landing))
    doc = json.loads((tmp_path / "flip.json").read_text())
    assert doc["predicted_landing"]["tolerance"]["at_search_limit"] == ["late_ms", "offset_mm"]
    assert read_flip(tmp_path)[1].predicted_landing.tolerance == capped
    doc["predicted_landing"]["tolerance"]["at_search_limit"] = ["soon"]
    rewrite(tmp_path, doc)
    with pytest.raises(TrajectoryFormatError, match=r"key 'predicted_landing\.tolerance\.at_search_limit' must be"):
        read_flip(tmp_path)


def test_a_schema_6_file_round_trips_every_section(tmp_path):
    landing = PredictedLanding(time=0.9, tilt_deg=4.5, window_deg=(-12.0, 15.0), xy=[0.72, 0.1], tolerance=TOLERANCE,
                               rest_xy=[0.7, 0.1])
    sim = {"upright": True, "landing_xy": [0.7, 0.1], "final_xy": [None, None], "land_at": [0.7, 0.1],
           "spin_error": -0.01, "release_measured": {"position": [0.5, 0.1, 1.1], "velocity": [0.3, 0.0, 1.7],
                                                   "angular_velocity": [0.0, -9.5, 0.0]},
           "perception": {"x": 0.6, "y": -0.1, "yaw": None, "truth": {"x": 0.6, "y": -0.1, "yaw": 0.3}},
           "cell": {"tracking": "lag", "com_offset_m": [0.0, 0.0, 0.0]}, "engine": "pybullet"}
    for turn in ("half", 4.36):
        diagnostics = {"status": "ok", "flip": {"turn": turn, "aim": 0.9}, "residuals": {"a_m": 1.0}}
        record = make_record(predicted_landing=landing, land_at=(0.7, 0.1), sim=sim, diagnostics=diagnostics)
        traj = make_trajectory()
        write_flip(tmp_path, traj, record)
        doc = json.loads((tmp_path / "flip.json").read_text())
        assert doc["sim"]["perception"]["truth"] == {"x_m": 0.6, "y_m": -0.1, "yaw_rad": 0.3}
        assert doc["sim"]["spin_error_fraction"] == -0.01 and doc["sim"]["engine"] == "pybullet"
        assert doc["diagnostics"]["flip"] == ({"turn": "half"} if turn == "half" else {"turn_rad": 4.36}) | {
            "aim_fraction": 0.9}
        back_traj, back = read_flip(tmp_path)
        assert_same_trajectory(back_traj, traj)
        assert back == record and back.sim == sim and back.diagnostics == record.diagnostics


def test_a_schema_5_name_in_a_schema_6_file_is_not_read(tmp_path):
    doc = written_json(tmp_path)
    doc["box"]["mass"] = doc["box"].pop("mass_kg")
    rewrite(tmp_path, doc)
    with pytest.raises(TrajectoryFormatError, match=r"key 'box\.mass_kg' is missing"):
        read_flip(tmp_path)


def test_a_key_of_a_schema_5_file_is_named_as_that_file_names_it(tmp_path):
    doc = as_schema_5(written_json(tmp_path))
    del doc["box"]["mass"]
    rewrite(tmp_path, doc)
    with pytest.raises(TrajectoryFormatError, match=r"key 'box\.mass' is missing"):
        read_flip(tmp_path)
    doc["box"]["mass"], doc["release_time"] = 0.2, 1e6
    rewrite(tmp_path, doc)
    with pytest.raises(TrajectoryFormatError, match=r"key 'release_time' = 1000000\.0 s lies outside"):
        read_flip(tmp_path)


def test_the_renaming_table_is_one_to_one():
    new_paths = [flipfile.path_in_6(old) for old in flipfile.RENAMED_IN_6]
    assert len(set(new_paths)) == len(new_paths)
    kept = {path for path, name in flipfile.RENAMED_IN_6.items() if isinstance(name, tuple)}  # a name stays a name
    assert set(new_paths) & set(flipfile.RENAMED_IN_6) == kept == {"diagnostics.flip.turn"}
    assert flipfile.path_in_6("sim.perception.truth.yaw") == "sim.perception.truth.yaw_rad"
    old = json.loads((FLIP5 / "flip.json").read_text())
    assert flipfile._from_6(flipfile._to_6(old)) == old


def test_a_stored_schema_5_file_reads_into_the_records_it_writes_as_schema_6(tmp_path):
    old = json.loads((FLIP5 / "flip.json").read_text())
    assert old["schema"] == "flipopt.flip/5" and old["box"]["shape"] == "cylinder" and old["land_at"] == [0.45, 0.3]
    traj, record = read_flip(FLIP5)
    assert record.box.mass == 0.349 and record.land_at == (0.45, 0.3) and record.sim["upright"] is True
    assert record.sim["spin_error"] == old["sim"]["spin_error"] and record.diagnostics["flip"]["turn"] == "quarter"
    assert traj.release_time == old["release_time"] and len(traj) == 92
    write_flip(tmp_path, traj, record)
    new = json.loads((tmp_path / "flip.json").read_text())
    new_tolerance = new["predicted_landing"]["tolerance"]
    assert new_tolerance.pop("at_search_limit") == ["late_ms", "offset_mm"]  # 50.0 ms and 50.0 mm: the search's caps
    assert new == {**flipfile._to_6(old), "schema": "flipopt.flip/6"}  # the same values, renamed by the one table
    assert (tmp_path / "flip.csv").read_bytes() == (FLIP5 / "flip.csv").read_bytes()
    traj_6, record_6 = read_flip(tmp_path)
    assert_same_trajectory(traj_6, traj)
    assert record_6 == record and record_6.sim == record.sim and record_6.diagnostics == record.diagnostics


def test_a_stored_schema_5_file_plays(capsys):
    from flipopt.cli import main

    assert main(["play", str(FLIP5)]) == 0
    assert capsys.readouterr().out.startswith("UPRIGHT")


# ----- refusing NaN and inf -------------------------------------------------------------------------


def corrupted(traj: Trajectory, column: str, row: int, value: float) -> Trajectory:
    """``traj`` with one value replaced behind the validation's back (as a buggy caller could)."""
    table = traj.as_table()
    table[row, NUMERIC_COLUMNS.index(column)] = value
    bad = object.__new__(Trajectory)
    for name, arr in (("t", table[:, 0]), ("q", table[:, 1:8]), ("qd", table[:, 8:15]),
                      ("qdd", table[:, 15:22]), ("gripper", table[:, 22])):
        object.__setattr__(bad, name, arr)
    object.__setattr__(bad, "phase", traj.phase)
    object.__setattr__(bad, "release_time", traj.release_time)
    return bad


@pytest.mark.parametrize("value", [math.nan, math.inf, -math.inf])
@pytest.mark.parametrize("column", NUMERIC_COLUMNS)
def test_non_finite_value_is_refused_naming_column_and_row(tmp_path, column, value):
    traj = make_trajectory()
    write_flip(tmp_path, traj, make_record())
    good_csv, good_json = (tmp_path / "flip.csv").read_bytes(), (tmp_path / "flip.json").read_bytes()
    with pytest.raises(TrajectoryFormatError, match=rf"\b{column} at row 13\b"):
        write_flip(tmp_path, corrupted(traj, column, 13, value), make_record())
    assert (tmp_path / "flip.csv").read_bytes() == good_csv and (tmp_path / "flip.json").read_bytes() == good_json
    assert temp_files(tmp_path) == []
    with pytest.raises(TrajectoryFormatError, match=rf"\b{column} at row 13\b"):
        Trajectory.from_table(corrupted(traj, column, 13, value).as_table(), traj.phase, None)


def test_non_finite_in_metadata_is_refused():
    with pytest.raises(InvalidValueError, match=r"FlipRecord\.sim must be JSON-serialisable with finite"):
        make_record(sim={"final_tilt_deg": math.nan})
    with pytest.raises(InvalidValueError, match=r"ReleaseState\.velocity must be 3 finite"):
        ReleaseState([0, 0, 0], [0, math.inf, 0], [0, 0, 0])


# ----- atomic writes --------------------------------------------------------------------------------


def failing_after(rows: int):
    original = flipfile._format_row

    def format_row(values, label, row):
        if row == rows:
            raise OSError("disk full (simulated)")
        return original(values, label, row)

    return format_row


def test_failure_mid_csv_leaves_old_files_and_no_temporaries(tmp_path, monkeypatch):
    write_flip(tmp_path, make_trajectory(seed=1), make_record())
    before = {p.name: p.read_bytes() for p in tmp_path.iterdir()}
    monkeypatch.setattr(flipfile, "_format_row", failing_after(10))
    with pytest.raises(OSError, match="disk full"):
        write_flip(tmp_path, make_trajectory(seed=2), make_record(planner="other"))
    assert {p.name: p.read_bytes() for p in tmp_path.iterdir()} == before


def test_failure_on_the_json_leaves_the_csv_untouched_too(tmp_path, monkeypatch):
    write_flip(tmp_path, make_trajectory(seed=1), make_record())
    before = {p.name: p.read_bytes() for p in tmp_path.iterdir()}

    def broken_json(doc):
        yield "{\n"
        raise OSError("simulated failure while writing the json")

    monkeypatch.setattr(flipfile, "_json_chunks", broken_json)
    with pytest.raises(OSError, match="while writing the json"):
        write_flip(tmp_path, make_trajectory(seed=2), make_record())
    assert {p.name: p.read_bytes() for p in tmp_path.iterdir()} == before


def test_failed_fsync_of_a_new_file_leaves_nothing(tmp_path, monkeypatch):
    def no_fsync(fd):
        raise OSError("simulated fsync failure")

    monkeypatch.setattr(flipfile.os, "fsync", no_fsync)
    with pytest.raises(OSError, match="fsync"):
        write_trajectory_csv(tmp_path / "new.csv", make_trajectory())
    assert list(tmp_path.iterdir()) == []


def test_written_files_are_readable_by_others(tmp_path):
    csv_path, json_path = write_flip(tmp_path, make_trajectory(), make_record())
    assert os.stat(csv_path).st_mode & 0o444 == 0o444 and os.stat(json_path).st_mode & 0o444 == 0o444


def test_a_trajectory_without_release_is_not_a_flip(tmp_path):
    traj = make_trajectory()
    no_release = Trajectory(traj.t, traj.q, traj.qd, traj.qdd, traj.gripper, traj.phase, None)
    with pytest.raises(InvalidValueError, match="release_time"):
        write_flip(tmp_path, no_release, make_record())
    assert list(tmp_path.iterdir()) == []


# ----- malformed CSV --------------------------------------------------------------------------------


def good_csv_lines(n: int = 5) -> list[str]:
    with tempfile.TemporaryDirectory() as directory:
        path = write_trajectory_csv(Path(directory) / "x.csv", make_trajectory(n=n))
        return path.read_text().split("\n")[:-1]


def replace_field(line: str, column: str, text: str) -> str:
    fields = line.split(",")
    fields[CSV_HEADER.index(column)] = text
    return ",".join(fields)


def edit(lines: list[str], line_no: int, new: str) -> list[str]:
    lines = list(lines)
    lines[line_no - 1] = new
    return lines


@pytest.mark.parametrize(
    "make, message",
    [
        (lambda ls: edit(ls, 1, ls[0].replace("qd3", "qdot3")), r"line 1 must be the header"),
        (lambda ls: edit(ls, 1, ls[0] + ",extra"), r"line 1 must be the header"),
        (lambda ls: edit(ls, 3, ls[2] + ",x"), r"line 3 has 25 fields, the header has 24"),
        (lambda ls: edit(ls, 4, ls[3].rsplit(",", 2)[0]), r"line 4 has 22 fields"),
        (lambda ls: ls[:2] + [""] + ls[2:], r"line 3 has 1 fields"),
        (lambda ls: edit(ls, 4, replace_field(ls[3], "q2", "0.1.2")), r"line 4, column q2: '0\.1\.2' is not a number"),
        (lambda ls: edit(ls, 2, replace_field(ls[1], "t", "")), r"line 2, column t: '' is not a number"),
        (lambda ls: edit(ls, 3, replace_field(ls[2], "qd1", "nan")), r"line 3, column qd1: 'nan' is not finite"),
        (lambda ls: edit(ls, 6, replace_field(ls[5], "qdd7", "-inf")), r"line 6, column qdd7: '-inf' is not finite"),
        (lambda ls: edit(ls, 4, replace_field(ls[3], "t", ls[2].split(",")[0])), r"line 4, column t: .*increasing"),
        (lambda ls: edit(ls, 5, replace_field(ls[4], "gripper", "-0.01")), r"line 5, column gripper: .*>= 0"),
        (lambda ls: edit(ls, 3, replace_field(ls[2], "phase", 'a"b')), r"line 3, column phase"),
        (lambda ls: ls[:2], r"needs at least 2 samples after the header, got 1"),
        (lambda ls: [], r"line 1 must be the header .*\(empty file\)"),
    ],
)
def test_malformed_csv_names_the_file_and_line(tmp_path, make, message):
    path = tmp_path / "bad.csv"
    lines = make(good_csv_lines())
    path.write_text("\n".join(lines) + "\n" if lines else "", encoding="utf-8")
    with pytest.raises(TrajectoryFormatError, match=message) as info:
        read_trajectory_csv(path)
    assert str(path) in str(info.value)


def test_crlf_line_endings_are_read(tmp_path):
    path = tmp_path / "windows.csv"
    path.write_bytes(("\r\n".join(good_csv_lines()) + "\r\n").encode())
    assert len(read_trajectory_csv(path)) == 5


def test_missing_file_is_a_format_error(tmp_path):
    with pytest.raises(TrajectoryFormatError) as info:
        read_flip(tmp_path / "nothing_here")
    assert str(tmp_path / "nothing_here") in str(info.value)


def test_a_missing_csv_is_named_as_given(tmp_path):
    given = tmp_path / "missing" / "flip.csv"
    with pytest.raises(TrajectoryFormatError) as info:
        read_flip(given)
    assert str(given) in str(info.value) and str(given.with_suffix(".json")) not in str(info.value)


# ----- malformed JSON -------------------------------------------------------------------------------


def written_json(tmp_path) -> dict:
    write_flip(tmp_path, make_trajectory(), make_record())
    return json.loads((tmp_path / "flip.json").read_text())


def rewrite(tmp_path, doc) -> None:
    (tmp_path / "flip.json").write_text(json.dumps(doc))


REQUIRED = [
    ("schema",), ("planner",), ("robot",), ("robot", "name"), ("robot", "T_world_base"), ("table_height_m",),
    ("box",), ("box", "size_m"), ("box", "mass_kg"), ("box", "friction"), ("box_pose",), ("box_pose", "yaw_rad"),
    ("release_time_s",), ("T_link7_box",), ("release",), ("release", "angular_velocity_rad_s"),
    ("predicted_landing",), ("predicted_landing", "time_s"), ("predicted_landing", "tilt_deg"),
    ("predicted_landing", "window_deg"), ("predicted_landing", "xy_m"),
]


@pytest.mark.parametrize("key", REQUIRED, ids=".".join)
def test_missing_json_key_is_named(tmp_path, key):
    doc = written_json(tmp_path)
    parent = doc if len(key) == 1 else doc[key[0]]
    del parent[key[-1]]
    rewrite(tmp_path, doc)
    with pytest.raises(TrajectoryFormatError, match=rf"flip\.json: key '{'.'.join(key)}' is missing"):
        read_flip(tmp_path)


@pytest.mark.parametrize(
    "key, value, message",
    [
        (("planner",), 3, r"key 'planner' must be a string"),
        (("schema",), "flipopt.flip/9",
         r"key 'schema' is 'flipopt.flip/9'; this flipopt reads 'flipopt.flip/1' or 'flipopt.flip/2' or "
         r"'flipopt.flip/3' or 'flipopt.flip/4' or 'flipopt.flip/5' or 'flipopt.flip/6'"),
        (("table_height_m",), "0.7", r"key 'table_height_m' must be a number"),
        (("table_height_m",), True, r"key 'table_height_m' must be a number"),
        (("robot",), [], r"key 'robot' must be an object"),
        (("robot", "T_world_base"), np.eye(3).tolist(), r"key 'robot.T_world_base' must be a 4x4"),
        (("robot", "T_world_base"), np.diag([2.0, 2, 2, 1]).tolist(),
         r"key 'robot.T_world_base' is invalid: .*orthonormal"),
        (("robot", "T_world_base"), np.diag([1e200, 1, 1, 1]).tolist(),
         r"key 'robot.T_world_base' is invalid: .*= inf"),
        (("T_link7_box",), np.diag([1.0, 1, -1, 1]).tolist(), r"key 'T_link7_box' is invalid: .*determinant"),
        (("box", "size_m"), [0.1, 0.2], r"key 'box.size_m' must be a list of 3 numbers"),
        (("box", "mass_kg"), -1.0, r"key 'box' is invalid: Box\.mass"),
        (("box", "shape"), "sphere", r"key 'box' is invalid: Box\.shape must be one of box, cylinder"),
        (("box", "shape"), 3, r"key 'box.shape' must be a string"),
        (("box_pose", "x_m"), None, r"key 'box_pose.x_m' must be a number"),
        (("release", "velocity_m_s"), [1, 2, "3"], r"key 'release.velocity_m_s' must be a list of 3 numbers"),
        (("predicted_landing", "window_deg"), [10, -10], r"key 'predicted_landing' is invalid: .*lo <= hi"),
        (("predicted_landing", "xy_m"), [1.0], r"key 'predicted_landing.xy_m' must be a list of 2 numbers"),
        (("release_time_s",), 1e6, r"key 'release_time_s' = 1000000\.0 s lies outside"),
        (("sim",), [1, 2], r"key 'sim' must be an object or null"),
        (("timings",), "fast", r"key 'timings' must be an object or null"),
    ],
)
def test_wrong_json_type_or_value_is_named(tmp_path, key, value, message):
    doc = written_json(tmp_path)
    parent = doc if len(key) == 1 else doc[key[0]]
    parent[key[-1]] = value
    rewrite(tmp_path, doc)
    with pytest.raises(TrajectoryFormatError, match=message):
        read_flip(tmp_path)


def test_optional_json_keys_may_be_absent(tmp_path):
    doc = written_json(tmp_path)
    for key in ("sim", "timings"):
        del doc[key]
    del doc["box"]["restitution"], doc["box"]["shape"], doc["box"]["com_offset_m"]
    rewrite(tmp_path, doc)
    _, record = read_flip(tmp_path)
    assert record.sim is None and record.timings is None and record.diagnostics is None
    assert record.box.restitution == 0.0


@pytest.mark.parametrize(
    "text, message",
    [
        ('{"schema": "flipopt.flip/1",\n "planner": }', r"line 2: invalid JSON"),
        ('{"schema": NaN}', r"NaN is not a finite number"),
        ("[1, 2]", r"must be a JSON object"),
    ],
)
def test_invalid_json_text_names_the_file(tmp_path, text, message):
    write_flip(tmp_path, make_trajectory(), make_record())
    (tmp_path / "flip.json").write_text(text)
    with pytest.raises(TrajectoryFormatError, match=message) as info:
        read_flip(tmp_path)
    assert "flip.json" in str(info.value)


# ----- record validation ----------------------------------------------------------------------------


@pytest.mark.parametrize(
    "changes, message",
    [
        (dict(T_world_base=np.eye(3)), r"FlipRecord\.T_world_base must be a finite 4x4"),
        (dict(T_link7_box=transform(0, [0, 0, 0]) + np.diag([0, 0, 0, 1e-3])), r"T_link7_box must have last row"),
        (dict(planner=""), r"FlipRecord\.planner must be a non-empty str"),
        (dict(table_height=math.inf), r"FlipRecord\.table_height must be finite"),
        (dict(box=(0.2, 0.05, 0.08)), r"FlipRecord\.box must be a Box"),
        (dict(timings=[1.0]), r"FlipRecord\.timings must be a dict or None"),
    ],
)
def test_record_validation_names_the_field(changes, message):
    with pytest.raises(InvalidValueError, match=message):
        make_record(**changes)


def test_record_is_frozen_and_detached():
    sim = {"upright": True}
    record = make_record(sim=sim)
    sim["upright"] = False
    assert record.sim == {"upright": True}
    with pytest.raises(AttributeError):
        record.planner = "x"  # type: ignore[misc]
    with pytest.raises(ValueError):
        record.T_world_base[0, 3] = 1.0


# ----- the documented example -----------------------------------------------------------------------


def test_the_documented_example_reads(tmp_path):
    doc = (Path(__file__).resolve().parents[1] / "docs" / "exchange-format.md").read_text(encoding="utf-8")
    csv_text = doc.split("```\nt,q1")[-1].split("```")[0]
    json_text = doc.split("```json\n")[1].split("```")[0]
    (tmp_path / "flip.csv").write_text("t,q1" + csv_text, encoding="utf-8")
    (tmp_path / "flip.json").write_text(json_text, encoding="utf-8")
    traj, record = read_flip(tmp_path)
    assert len(traj) == 3 and traj.release_time == 0.8 and traj.release_index == 1
    assert traj.phase == ("approach", "grasp", "toss") and record.planner == "casadi_nlp"
    assert record.T_world_base[2, 3] == 0.02 and record.predicted_landing.window_deg == (-12.0, 15.0)
    assert flipfile.record_to_json(record, traj.release_time) == json.loads(json_text)  # what flipopt writes
