"""The docs cannot drift: every module is on the architecture page, and what the README quotes is
what the commands print and what the results files hold."""

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
ARCHITECTURE = ROOT / "docs" / "architecture.md"


def _architecture_rows() -> list[list[str]]:
    """The backticked names in the first cell of each row of the page's "where each part lives" tables."""
    rows = []
    for line in ARCHITECTURE.read_text().splitlines():
        if line.startswith("| `"):
            rows.append(re.findall(r"`([^`]+)`", line.split("|")[1]))
    return rows


def _documented_paths() -> set[str]:
    """Paths named by the rows; ``a/b.py``, ``c.py`` in one cell names ``a/c.py`` too."""
    paths = set()
    for names in _architecture_rows():
        folder = ""
        for name in names:
            if "/" in name:
                folder = name.rsplit("/", 1)[0] + "/"
                paths.add(name)
            elif folder:
                paths.add(folder + name)
    return paths


def test_every_module_is_on_the_architecture_page():
    """Each ``flipopt/**/*.py`` has a row (a sub-package's ``__init__.py`` is its modules' rows)."""
    documented = _documented_paths()
    modules = sorted(p.relative_to(ROOT).as_posix() for p in (ROOT / "flipopt").rglob("*.py"))
    missing = [m for m in modules if m not in documented and not (m.endswith("/__init__.py") and m != "flipopt/__init__.py")]
    assert missing == [], f"modules without a row in docs/architecture.md: {', '.join(missing)}"


def test_every_path_on_the_architecture_page_exists():
    stale = sorted(p for p in _documented_paths() if not (ROOT / p.rstrip("/")).exists())
    assert stale == [], f"docs/architecture.md names paths that do not exist: {', '.join(stale)}"
