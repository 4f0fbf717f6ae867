"""Where the stores live and what names their entries (flipopt.runtime.disk_cache)."""

from __future__ import annotations

from pathlib import Path

import pytest

from flipopt.runtime import disk_cache
from flipopt.planners import opt_key
from flipopt.release import store

PACKAGE = Path(disk_cache.__file__).resolve().parent.parent  # flipopt/


@pytest.mark.parametrize("value", ["off", "OFF", "", "  "])
def test_the_stores_can_be_turned_off(monkeypatch, value):
    monkeypatch.setenv(disk_cache.CACHE_ENV, value)
    assert disk_cache.cache_root() is None and store.cache_dir() is None


def test_the_stores_live_where_the_user_says(monkeypatch, tmp_path):
    monkeypatch.setenv(disk_cache.CACHE_ENV, str(tmp_path))
    assert disk_cache.cache_root() == tmp_path
    assert store.cache_dir() == tmp_path / "release-targets"
    monkeypatch.delenv(disk_cache.CACHE_ENV)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    assert disk_cache.cache_root() == tmp_path / "xdg" / "flipopt"


@pytest.mark.parametrize("parts", [store._SOURCE_PACKAGES, opt_key.BUILD_SOURCE])
def test_every_source_a_key_names_exists(parts):
    """A module renamed or moved must change the list, not silently drop out of the key."""
    for part in parts:
        path = PACKAGE / part
        assert (path.is_dir() and any(path.glob("*.py"))) or path.is_file(), part


def test_a_fingerprint_follows_its_label_and_its_sources():
    a = disk_cache.source_fingerprint("a", ("box.py",))
    assert a == disk_cache.source_fingerprint("a", ("box.py",))
    assert a != disk_cache.source_fingerprint("b", ("box.py",))
    assert a != disk_cache.source_fingerprint("a", ("box.py", "grasp.py"))


def test_a_file_fingerprint_follows_the_contents(tmp_path):
    path = tmp_path / "limits.yaml"
    path.write_text("a")
    before = disk_cache.files_fingerprint.__wrapped__(str(path))
    path.write_text("b")
    assert disk_cache.files_fingerprint.__wrapped__(str(path)) != before
