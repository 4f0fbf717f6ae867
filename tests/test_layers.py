"""flipopt's modules import one way: no import cycle, and no import up the layers of :data:`LAYERS`.

Every import of a flipopt module counts: at module level, inside a function, under ``if TYPE_CHECKING:``,
absolute or relative. A module belongs to the layer of the longest name in :data:`LAYERS` that is it or
a sub-package above it (the top package's name is only its ``__init__.py``); it may import its own layer
(without a cycle) and the layers below. The list is the
one in ``docs/architecture.md`` ("Layers").
"""

from __future__ import annotations

import ast
import functools
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "flipopt"

LAYERS: tuple[tuple[str, ...], ...] = (
    # bottom first; a name is a module or a package (all of its modules)
    ("flipopt.errors", "flipopt.validation", "flipopt.resources"),
    ("flipopt.box", "flipopt.objects", "flipopt.robot.limits", "flipopt.trajectory", "flipopt.segment",
     "flipopt.records"),
    ("flipopt.runtime",),
    ("flipopt.io",),
    ("flipopt.physics",),
    ("flipopt.robot",),
    ("flipopt.grasp", "flipopt.placement", "flipopt.held_box", "flipopt.problem"),
    ("flipopt.release",),
    ("flipopt.planners",),
    ("flipopt.tolerance",),
    ("flipopt.planners.auto",),
    ("flipopt.planners.registry",),
    ("flipopt.planning",),
    ("flipopt.sim", "flipopt.perception"),
    ("flipopt.run", "flipopt.scenario", "flipopt.demo", "flipopt.problemsets", "flipopt.bench"),
    ("flipopt.cli", "flipopt"),
)
"""flipopt's layers, bottom first: foundations (errors, checks of values, data files); values (the box,
the objects, the joint limits, trajectories and segments, the records of a plan); runtime (disk stores,
interrupts, solver threads, deferred modules); the exchange files; physics; the robot; grasps and places;
releases; planners; the predicted tolerances; ``auto``; the registry of planners by name; ``plan_flip``;
simulation and perception; runs, scenarios and the benchmark; the command line and the package's lazy
public names (``flipopt/__init__.py`` imports from every layer on first use, by name)."""

KNOWN_EXCEPTIONS: frozenset[tuple[str, str]] = frozenset({
    # (importer, imported), each a cycle or an upward import in a file being rewritten; remove an entry
    # with the import it names.
})


def module_name(path: Path, root: Path) -> str:
    """``flipopt/a/b.py`` -> ``flipopt.a.b``; a package's ``__init__.py`` is the package."""
    parts = list(path.relative_to(root.parent).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def imports_of(path: Path, name: str, modules: set[str]) -> dict[str, int]:
    """The flipopt modules ``path`` (module ``name``) imports, each with the line of its first import."""
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    found: dict[str, int] = {}
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            targets = [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")[: len(package.split(".")) - node.level + 1]
                source = ".".join(base + ([node.module] if node.module else []))
            else:
                source = node.module or ""
            # `from pkg import mod` imports the module; `from mod import name` the module
            targets = [f"{source}.{alias.name}" if f"{source}.{alias.name}" in modules else source
                       for alias in node.names]
        else:
            continue
        for target in targets:
            while target not in modules and "." in target:
                target = target.rpartition(".")[0]
            if target in modules and target != name:
                found.setdefault(target, node.lineno)
    return found


@functools.cache
def import_graph(root: Path) -> dict[str, dict[str, int]]:
    """Each module of the package at ``root`` and the package's modules it imports (with a line)."""
    paths = {module_name(p, root): p for p in sorted(root.rglob("*.py"))}
    return {name: imports_of(path, name, set(paths)) for name, path in paths.items()}


def layer_of(module: str, layers: tuple[tuple[str, ...], ...]) -> int | None:
    """The index of the layer of the longest name that is ``module`` or a sub-package above it (a top
    package's name covers only itself, so that a new module must be placed)."""
    best: tuple[int, int] | None = None
    for index, names in enumerate(layers):
        for name in names:
            covers = module == name or ("." in name and module.startswith(name + "."))
            if covers and (best is None or len(name) > best[0]):
                best = (len(name), index)
    return None if best is None else best[1]


def cycles(graph: dict[str, dict[str, int]], allowed: frozenset[tuple[str, str]] = frozenset()) -> list[list[str]]:
    """The import cycles of ``graph`` (edges in ``allowed`` left out), each as a chain of modules that
    ends where it starts: one cycle per strongly connected group of modules."""
    edges = {m: sorted(t for t in targets if (m, t) not in allowed and t in graph) for m, targets in graph.items()}
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    groups: list[set[str]] = []

    def visit(module: str) -> None:  # Tarjan's strongly connected components
        index[module] = low[module] = len(index)
        stack.append(module)
        for target in edges[module]:
            if target not in index:
                visit(target)
                low[module] = min(low[module], low[target])
            elif target in stack:
                low[module] = min(low[module], index[target])
        if low[module] == index[module]:
            group = set()
            while True:
                member = stack.pop()
                group.add(member)
                if member == module:
                    break
            if len(group) > 1:
                groups.append(group)

    for module in sorted(edges):
        if module not in index:
            visit(module)
    return [_chain(min(group), group, edges) for group in groups]


def _chain(start: str, group: set[str], edges: dict[str, list[str]]) -> list[str]:
    """A shortest chain of imports from ``start`` back to itself inside ``group``."""
    paths = {start: [start]}
    frontier = [start]
    while frontier:
        nxt = []
        for module in frontier:
            for target in edges[module]:
                if target == start:
                    return paths[module] + [start]
                if target in group and target not in paths:
                    paths[target] = paths[module] + [target]
                    nxt.append(target)
        frontier = nxt
    raise AssertionError(f"no cycle through {start}")


def upward_imports(graph: dict[str, dict[str, int]], layers: tuple[tuple[str, ...], ...],
                   allowed: frozenset[tuple[str, str]] = frozenset()) -> list[str]:
    """Each import of a module in a higher layer than its importer's, as ``importer:line -> imported``."""
    found = []
    for module, targets in sorted(graph.items()):
        for target, line in sorted(targets.items()):
            low, high = layer_of(module, layers), layer_of(target, layers)
            if low is not None and high is not None and high > low and (module, target) not in allowed:
                found.append(f"{module}:{line} -> {target}")
    return found


def test_every_module_has_a_layer():
    missing = sorted(m for m in import_graph(PACKAGE) if layer_of(m, LAYERS) is None)
    assert missing == [], f"modules in no layer of LAYERS (place them): {', '.join(missing)}"


def test_every_name_in_the_layers_is_a_module():
    graph = import_graph(PACKAGE)
    stale = sorted(n for names in LAYERS for n in names
                   if not any(m == n or m.startswith(n + ".") for m in graph))
    assert stale == [], f"LAYERS names what does not exist: {', '.join(stale)}"


def test_the_architecture_page_lists_the_same_layers():
    """``docs/architecture.md``'s "Layers" block: one line a layer, bottom first, its label then its names."""
    page = (ROOT / "docs" / "architecture.md").read_text()
    block = page.split("## Layers", 1)[1].split("```", 2)[1]
    documented = tuple(tuple(n.strip() for n in line.split(None, 1)[1].split(","))
                       for line in block.strip().splitlines())
    assert documented == LAYERS


def test_no_import_cycle():
    found = cycles(import_graph(PACKAGE), KNOWN_EXCEPTIONS)
    assert found == [], "import cycles:\n" + "\n".join(" -> ".join(chain) for chain in found)


def test_no_import_runs_up_the_layers():
    found = upward_imports(import_graph(PACKAGE), LAYERS, KNOWN_EXCEPTIONS)
    assert found == [], "imports up the layers:\n" + "\n".join(found)


def test_every_known_exception_is_still_an_import():
    graph = import_graph(PACKAGE)
    gone = sorted(f"{a} -> {b}" for a, b in KNOWN_EXCEPTIONS if b not in graph.get(a, {}))
    assert gone == [], f"KNOWN_EXCEPTIONS names imports that are gone (remove them): {', '.join(gone)}"


def _write(root: Path, files: dict[str, str]) -> Path:
    for name, text in files.items():
        path = root / name
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text)
    return root / "pkg"


def test_the_checker_finds_a_cycle_and_an_upward_import(tmp_path):
    """On a made-up package: a cycle through a type-only and a function-level import, relative imports,
    and a bottom module that imports the top one."""
    root = _write(tmp_path, {
        "pkg/__init__.py": "",
        "pkg/low.py": "def f():\n    from pkg.top import g\n",
        "pkg/mid/__init__.py": "",
        "pkg/mid/a.py": "from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n    from .b import B\n",
        "pkg/mid/b.py": "from . import c\n",
        "pkg/mid/c.py": "from .. import low\ndef h():\n    from ..mid.a import A\n",
        "pkg/top.py": "g = 1\n",
    })
    graph = import_graph(root)
    assert graph["pkg.mid.a"] == {"pkg.mid.b": 3}
    assert graph["pkg.mid.b"] == {"pkg.mid.c": 1}
    assert graph["pkg.mid.c"] == {"pkg.low": 1, "pkg.mid.a": 3}
    assert cycles(graph) == [["pkg.mid.a", "pkg.mid.b", "pkg.mid.c", "pkg.mid.a"]]
    assert cycles(graph, frozenset({("pkg.mid.c", "pkg.mid.a")})) == []
    layers = (("pkg", "pkg.low"), ("pkg.mid",), ("pkg.top",))
    assert upward_imports(graph, layers) == ["pkg.low:2 -> pkg.top"]
    assert layer_of("pkg.mid.a", layers) == 1 and layer_of("pkg.low", layers) == 0
    assert layer_of("pkg.new", layers) is None  # the top package's name places only its __init__.py
