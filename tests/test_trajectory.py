"""The trajectory value type: validation, interpolation, velocity consistency and the limits report."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from flipopt.errors import InvalidValueError, TrajectoryFormatError
from flipopt.robot.limits import JointLimits
from flipopt.trajectory import NUMERIC_COLUMNS, InvalidSampleError, Trajectory

ACC = np.array([8.57, 8.57, 8.74, 11.36, 12.23, 15.72, 15.72])
LIMITS = JointLimits(
    names=tuple(f"iiwa_joint_{i}" for i in range(1, 8)),
    lower=-np.radians([170, 120, 170, 120, 170, 120, 175]),
    upper=np.radians([170, 120, 170, 120, 170, 120, 175]),
    velocity=np.radians([85, 85, 100, 75, 130, 135, 135]),
    acceleration=ACC,
    jerk=10 * ACC,
)


def random_trajectory(n: int = 9, seed: int = 0, release_time: float | None = None) -> Trajectory:
    rng = np.random.default_rng(seed)
    t = np.cumsum(rng.uniform(0.05, 0.2, n))
    return Trajectory(
        t=t, q=rng.normal(size=(n, 7)), qd=rng.normal(size=(n, 7)), qdd=rng.normal(size=(n, 7)),
        gripper=rng.uniform(0, 0.1, n), phase=tuple(f"p{k // 3}" for k in range(n)),
        release_time=t[n // 2] if release_time is None else release_time,
    )


def zero_trajectory(n: int = 10, h: float = 0.1) -> dict:
    """Keyword arguments of an all-zero trajectory, to be edited by a test."""
    return dict(
        t=np.arange(n) * h, q=np.zeros((n, 7)), qd=np.zeros((n, 7)), qdd=np.zeros((n, 7)),
        gripper=np.full(n, 0.05), phase="hold", release_time=0.0,
    )


# ----- validation -----------------------------------------------------------------------------------


def test_arrays_are_read_only_copies():
    q = np.zeros((3, 7))
    traj = Trajectory(t=[0, 1, 2], q=q, qd=q, qdd=q, gripper=[0, 0, 0], phase="a", release_time=1.0)
    q[0, 0] = 5.0
    assert traj.q[0, 0] == 0.0
    with pytest.raises(ValueError):
        traj.q[0, 0] = 1.0
    with pytest.raises(ValueError):
        traj.t.setflags(write=True)
    assert traj.phase == ("a", "a", "a") and traj.dof == 7 and len(traj) == 3 and traj.duration == 2.0


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
@pytest.mark.parametrize("column", NUMERIC_COLUMNS)
def test_non_finite_refused_naming_column_and_row(column, bad):
    table = random_trajectory().as_table()
    table[4, NUMERIC_COLUMNS.index(column)] = bad
    with pytest.raises(InvalidSampleError, match=rf"\b{column} at row 4\b") as info:
        Trajectory.from_table(table, "x", None)
    assert (info.value.column, info.value.row) == (column, 4)
    assert isinstance(info.value, TrajectoryFormatError) and isinstance(info.value, InvalidValueError)


@pytest.mark.parametrize("repeat", [True, False])
def test_time_not_increasing_names_the_row(repeat):
    kwargs = zero_trajectory()
    kwargs["t"] = kwargs["t"].copy()
    kwargs["t"][6] = kwargs["t"][5] if repeat else kwargs["t"][5] - 0.01
    with pytest.raises(InvalidSampleError, match=r"t\[6\].*row 6") as info:
        Trajectory(**kwargs)
    assert (info.value.column, info.value.row) == ("t", 6)


@pytest.mark.parametrize(
    "field, value, message",
    [
        ("q", np.zeros((10, 6)), r"Trajectory\.q must have shape \(N, 7\)"),
        ("qd", np.zeros((9, 7)), r"Trajectory\.qd must have shape"),
        ("gripper", np.zeros(11), r"Trajectory\.gripper must have shape \(N,\)"),
        ("phase", ("a",) * 9, r"Trajectory\.phase must have N = 10 labels"),
        ("release_time", 2.0, r"release_time must lie within .*0\.0, 0\.9"),
        ("release_time", -0.1, r"release_time must lie within"),
        ("release_time", "soon", r"release_time must be a time \[s\] or None"),
        ("qdd", "abc", r"Trajectory\.qdd must be numbers"),
    ],
)
def test_bad_fields_refused_naming_the_field(field, value, message):
    kwargs = zero_trajectory()
    kwargs[field] = value
    with pytest.raises(InvalidValueError, match=message):
        Trajectory(**kwargs)


def test_one_sample_is_not_a_trajectory():
    with pytest.raises(InvalidValueError, match="at least N = 2"):
        Trajectory(t=[0.0], q=np.zeros((1, 7)), qd=np.zeros((1, 7)), qdd=np.zeros((1, 7)),
                   gripper=[0.0], phase="a", release_time=None)


def test_negative_gripper_gap_names_the_row():
    kwargs = zero_trajectory()
    kwargs["gripper"] = np.full(10, 0.05)
    kwargs["gripper"][7] = -1e-6
    with pytest.raises(InvalidSampleError, match=r"gripper.*row 7"):
        Trajectory(**kwargs)


@pytest.mark.parametrize("label", ["a,b", "a\nb", 'say "hi"', "tab\there", "line\u2028sep", 3])
def test_bad_phase_label_names_the_row(label):
    kwargs = zero_trajectory()
    kwargs["phase"] = ("ok",) * 3 + (label,) + ("ok",) * 6
    with pytest.raises(InvalidSampleError, match=r"phase\[3\]") as info:
        Trajectory(**kwargs)
    assert (info.value.column, info.value.row) == ("phase", 3)


# ----- interpolation --------------------------------------------------------------------------------


def test_at_time_is_exact_at_samples():
    traj = random_trajectory(seed=3)
    for k, tk in enumerate(traj.t):
        s = traj.at_time(tk)
        assert np.array_equal(s.q, traj.q[k]) and np.array_equal(s.qd, traj.qd[k])
        assert np.array_equal(s.qdd, traj.qdd[k])
        assert s.gripper == traj.gripper[k] and s.phase == traj.phase[k] and s.t == tk


def test_at_time_reproduces_a_cubic_between_samples():
    rng = np.random.default_rng(1)
    a, b, c, d = rng.normal(size=(4, 7))
    t = np.cumsum(rng.uniform(0.05, 0.3, 8))

    def q(x): return a + b * x[:, None] + c * x[:, None] ** 2 + d * x[:, None] ** 3
    def qd(x): return b + 2 * c * x[:, None] + 3 * d * x[:, None] ** 2
    def qdd(x): return 2 * c + 6 * d * x[:, None]

    traj = Trajectory(t=t, q=q(t), qd=qd(t), qdd=qdd(t), gripper=np.zeros(8), phase="s", release_time=None)
    times = np.linspace(t[0], t[-1], 101)
    got = traj.at_times(times)
    np.testing.assert_allclose(got.q, q(times), rtol=0, atol=1e-12)
    np.testing.assert_allclose(got.qd, qd(times), rtol=0, atol=1e-11)
    np.testing.assert_allclose(got.qdd, qdd(times), rtol=0, atol=1e-11)  # qdd of a cubic is linear


@settings(max_examples=30, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), frac=st.floats(0.0, 1.0))
def test_interpolated_velocity_is_the_derivative_of_interpolated_position(seed, frac):
    traj = random_trajectory(seed=seed)
    eps = 1e-6
    x = traj.t[0] + eps + frac * (traj.duration - 2 * eps)
    nearest = traj.t[np.argmin(np.abs(traj.t - x))]
    if abs(x - nearest) < 2 * eps:  # a central difference across a sample would mix two cubics
        x = nearest + 3 * eps if nearest + 4 * eps < traj.t[-1] else nearest - 3 * eps
    ends = traj.at_times([x - eps, x + eps])
    numeric = (ends.q[1] - ends.q[0]) / (2 * eps)
    np.testing.assert_allclose(traj.at_time(x).qd, numeric, rtol=1e-6, atol=1e-6)


def test_gripper_and_phase_hold_the_sample_at_or_before():
    traj = random_trajectory(seed=2)
    mid = 0.5 * (traj.t[4] + traj.t[5])
    s = traj.at_time(mid)
    assert s.gripper == traj.gripper[4] and s.phase == traj.phase[4]
    np.testing.assert_allclose(s.qdd, 0.5 * (traj.qdd[4] + traj.qdd[5]), rtol=0, atol=1e-15)


def test_at_times_agrees_with_at_time():
    traj = random_trajectory(seed=4)
    times = np.linspace(traj.t[-1], traj.t[0], 17)  # any order
    many = traj.at_times(times)
    for i, x in enumerate(times):
        one = traj.at_time(x)
        assert np.array_equal(one.q, many.q[i]) and np.array_equal(one.qd, many.qd[i])
        assert one.phase == many.phase[i] and len(many) == 17


@pytest.mark.parametrize("where", [-1e-9, +1e-9])
def test_at_time_outside_the_range_names_the_range(where):
    traj = random_trajectory()
    x = traj.t[0] + where if where < 0 else traj.t[-1] + where
    with pytest.raises(InvalidValueError, match=r"outside the trajectory's range \["):
        traj.at_time(x)


def test_release_index_and_sample():
    traj = random_trajectory(seed=5)
    release = 0.25 * traj.t[3] + 0.75 * traj.t[4]
    traj = Trajectory(traj.t, traj.q, traj.qd, traj.qdd, traj.gripper, traj.phase, release)
    assert traj.release_index == 3
    assert np.array_equal(traj.release_sample.q, traj.at_time(release).q)
    no_release = Trajectory(traj.t, traj.q, traj.qd, traj.qdd, traj.gripper, traj.phase, None)
    with pytest.raises(InvalidValueError, match="no release_time"):
        _ = no_release.release_index


# ----- velocity consistency -------------------------------------------------------------------------


def test_velocity_consistency_is_zero_for_a_quartic():
    t = np.linspace(0, 1, 11) ** 1.5  # uneven steps
    x = t[:, None] * np.linspace(0.5, 2, 7)
    traj = Trajectory(t=t, q=x**4 - x, qd=(4 * x**3 - 1) * np.linspace(0.5, 2, 7),
                      qdd=12 * x**2 * np.linspace(0.5, 2, 7) ** 2, gripper=np.zeros(11), phase="a", release_time=None)
    assert traj.velocity_consistency().within(1e-10)


def test_velocity_consistency_catches_velocities_that_are_not_the_derivative():
    t = np.linspace(0, 1, 101)
    q = np.sin(np.outer(t, np.ones(7)))
    qd, qdd = np.cos(np.outer(t, np.ones(7))), -q
    good = Trajectory(t=t, q=q, qd=qd, qdd=qdd, gripper=np.zeros(101), phase="a", release_time=None)
    assert good.velocity_consistency().within(1e-8)
    bad_qd = qd.copy()
    bad_qd[60, 2] += 0.1  # one wrong velocity of joint 3
    bad = Trajectory(t=t, q=q, qd=bad_qd, qdd=qdd, gripper=np.zeros(101), phase="a", release_time=None)
    report = bad.velocity_consistency()
    assert not report.within(1e-3)
    assert report.joint == 2 and report.index in (59, 60)
    # half the 0.1 rad/s error, within the trapezoid's truncation error h^2/12 |q'''| ~ 1e-5
    assert report.max_error_rad_s == pytest.approx(0.05, abs=2e-5)
    assert "joint 3" in str(report)
    doubled = Trajectory(t=t, q=q, qd=2 * qd, qdd=qdd, gripper=np.zeros(101), phase="a", release_time=None)
    assert doubled.velocity_consistency().max_error_rad_s > 0.5


def test_velocity_consistency_is_exact_for_piecewise_constant_acceleration():
    """Knots where qdd jumps (TOPP-RA, the opt planner) are consistent; a wrong qd there is not."""
    t = np.linspace(0, 1, 11)
    acc = np.where(t < 0.5, 2.0, -2.0)[:, None] * np.ones(7)  # the sample at 0.5 carries the next value
    qd = np.concatenate([[0.0], np.cumsum(acc[:-1, 0] * 0.1)])[:, None] * np.ones(7)
    q = np.concatenate([[0.0], np.cumsum(0.1 * 0.5 * (qd[1:, 0] + qd[:-1, 0]))])[:, None] * np.ones(7)
    traj = Trajectory(t=t, q=q, qd=qd, qdd=acc, gripper=np.zeros(11), phase="a", release_time=None)
    assert traj.velocity_consistency().within(1e-12)
    qd_bad = qd.copy()
    qd_bad[5, 0] += 0.01
    bad = Trajectory(t=t, q=q, qd=qd_bad, qdd=acc, gripper=np.zeros(11), phase="a", release_time=None)
    assert bad.velocity_consistency().max_error_rad_s == pytest.approx(0.005, rel=1e-9)


# ----- limits report --------------------------------------------------------------------------------


def peaked_trajectory(velocity_scale: float = 0.5) -> Trajectory:
    """Zero except: joint 2 at 75 % of its upper bound at sample 4, joint 5 at -velocity_scale of its
    velocity limit at sample 6, joint 7 at 90 % of its acceleration limit at sample 2 (h = 0.1 s)."""
    kwargs = zero_trajectory(n=10, h=0.1)
    kwargs["q"][4, 1] = 0.75 * LIMITS.upper[1]
    kwargs["qd"][6, 4] = -velocity_scale * LIMITS.velocity[4]
    kwargs["qdd"][2, 6] = 0.9 * LIMITS.acceleration[6]
    return Trajectory(**kwargs)


def test_limits_report_finds_known_peaks_and_where():
    traj = peaked_trajectory()
    report = traj.limits_report(LIMITS)
    pos = report.peak("iiwa_joint_2", "position")
    assert pos.ratio == pytest.approx(0.75) and pos.index == 4 and pos.time_s == pytest.approx(0.4)
    assert pos.limit == LIMITS.upper[1] and pos.unit == "rad"
    vel = report.peak(4, "velocity")
    assert vel.ratio == pytest.approx(0.5) and vel.index == 6 and vel.value == pytest.approx(-0.5 * LIMITS.velocity[4])
    acc = report.peak("iiwa_joint_7", "acceleration")
    assert acc.ratio == pytest.approx(0.9) and acc.time_s == pytest.approx(0.2)
    jerk = report.peak("iiwa_joint_7", "jerk")  # 0.9 amax over 0.1 s = 9 amax vs 10 amax
    assert jerk.ratio == pytest.approx(0.9) and jerk.index == 1 and jerk.unit == "rad/s^3"
    assert jerk.time_s == pytest.approx(0.1) and jerk.value == pytest.approx(9 * LIMITS.acceleration[6])
    assert report.ratios("velocity")[[0, 1, 2, 3, 5, 6]].tolist() == [0.0] * 6
    assert report.worst.ratio == pytest.approx(0.9)
    assert report.within() and report.violations() == ()


def test_limits_report_one_sample_over_is_not_within():
    report = peaked_trajectory(velocity_scale=1.01).limits_report(LIMITS)
    assert not report.within()
    (violation,) = report.violations()
    assert (violation.joint, violation.quantity) == ("iiwa_joint_5", "velocity")
    assert violation.ratio == pytest.approx(1.01) and violation.time_s == pytest.approx(0.6)
    assert report.worst == violation
    text = str(report)
    assert "iiwa_joint_5 velocity" in text and "rad/s" in text and "1 limit(s) exceeded" in text


def test_position_ratio_is_one_on_either_bound():
    kwargs = zero_trajectory()
    kwargs["q"][3] = LIMITS.lower
    kwargs["q"][8] = LIMITS.upper
    report = Trajectory(**kwargs).limits_report(LIMITS)
    np.testing.assert_allclose(report.ratios("position"), 1.0, rtol=1e-12)
    assert report.within()
    kwargs["q"][8, 0] = LIMITS.upper[0] + 1e-6
    assert [v.joint for v in Trajectory(**kwargs).limits_report(LIMITS).violations()] == ["iiwa_joint_1"]


def test_limits_report_refuses_other_joint_counts_and_quantities():
    six = JointLimits(LIMITS.names[:6], LIMITS.lower[:6], LIMITS.upper[:6], LIMITS.velocity[:6],
                      LIMITS.acceleration[:6], LIMITS.jerk[:6])
    with pytest.raises(InvalidValueError, match="6 joints"):
        peaked_trajectory().limits_report(six)
    with pytest.raises(InvalidValueError, match="position, velocity"):
        peaked_trajectory().limits_report(LIMITS).ratios("snap")


