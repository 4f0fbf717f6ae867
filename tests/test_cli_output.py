"""What the CLI prints (flipopt/cli/output.py): short label: value lines, bounds marked as bounds, and
one-off work named with where it is kept."""

from types import SimpleNamespace

from flipopt.cli.output import MAX_LINE, SOLVED_S, Report, add_one_off, add_tolerance
from flipopt.io.flipfile import LandingTolerance
from flipopt.tolerance import SEARCH_LIMITS


def printed(report: Report, capsys, **kwargs) -> list[str]:
    report.emit(**kwargs)
    return capsys.readouterr().out.splitlines()


def test_a_tolerance_at_the_searchs_limit_is_printed_as_a_bound(capsys):
    late_cap_ms = 1e3 * SEARCH_LIMITS["time_s"]
    report = Report()
    add_tolerance(report, LandingTolerance(spin_low_pct=8.4, spin_high_pct=100 * SEARCH_LIMITS["spin"], early_ms=21.4,
                                           late_ms=late_cap_ms, offset_mm=33.1, velocity_m_s=0.164,
                                           band_deg=(13.6, 24.0)))
    lines = printed(report, capsys)
    assert f"survives release: 21.4 ms early, >= {late_cap_ms:.1f} ms late (predicted)" in lines
    assert "survives spin: 8.4 % lower, >= 50.0 % higher (predicted)" in lines
    assert "survives grasp offset: 33.1 mm (predicted)" in lines  # under its cap: a measure
    assert report.facts["tolerance"]["at_search_limit"] == ["late_ms", "spin_high_pct"]


def plan_with_setup(setup_s: float, planner: str = "ik") -> SimpleNamespace:
    return SimpleNamespace(diagnostics=SimpleNamespace(setup_s=setup_s, planner=planner))


def test_one_off_work_that_was_solved_says_so_and_where_it_is_kept(capsys, monkeypatch):
    monkeypatch.setenv("FLIPOPT_CACHE_DIR", "/srv/store")
    report = Report()
    add_one_off(report, plan_with_setup(5.2))
    assert printed(report, capsys) == ["solved once and kept: release target, 5.2 s",
                                       "kept in: /srv/store (FLIPOPT_CACHE_DIR moves it, 'off' disables it)"]
    assert report.facts["solved_once"] == {"what": "release target", "setup_s": 5.2, "cache_dir": "/srv/store"}
    monkeypatch.setenv("FLIPOPT_CACHE_DIR", "off")
    report = Report()
    add_one_off(report, plan_with_setup(5.2, "opt"))
    assert printed(report, capsys) == ["solved once and kept: release target and opt's programme, 5.2 s",
                                       "kept in: this process only (FLIPOPT_CACHE_DIR is 'off')"]


def test_one_off_work_read_from_the_store_prints_nothing(capsys, monkeypatch):
    monkeypatch.delenv("FLIPOPT_CACHE_DIR", raising=False)
    monkeypatch.setenv("HOME", "/home/someone")
    monkeypatch.delenv("XDG_CACHE_HOME", raising=False)
    report = Report()
    add_one_off(report, plan_with_setup(0.9 * SOLVED_S))
    assert printed(report, capsys) == [] and "solved_once" not in report.facts
    add_one_off(report, plan_with_setup(2 * SOLVED_S))
    assert printed(report, capsys)[1].startswith("kept in: ~/.cache/flipopt (")


def test_details_only_with_verbose_and_long_values_wrapped(capsys):
    report = Report()
    report.line("plan", "ik, duration 3.940 s")
    report.line("note", "word " * 60, detail=True)
    assert printed(report, capsys) == ["plan: ik, duration 3.940 s"]
    lines = printed(report, capsys, verbose=True)
    assert len(lines) > 3 and all(len(line) <= MAX_LINE for line in lines) and lines[2].startswith("  word")
