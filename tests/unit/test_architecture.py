"""The package's architecture: no import cycle, and layers that only import downwards.

Every module of ``cbh_exu`` is parsed with :mod:`ast` (nothing is imported or run); an edge
A -> B is any ``import``/``from ... import`` of B in A, at module level or inside a function (a
lazy import closes a cycle all the same: the two modules still depend on each other), and the
imports under ``if TYPE_CHECKING:`` too (a type lives below its users: an annotation is a
dependency). ``from pkg import name`` is an edge to ``pkg.name`` when that is a module, else to
``pkg``. Importing ``a.b.c`` runs ``a/__init__`` and ``a/b/__init__`` too, but those implicit
parent edges are not counted (they would make every package ``__init__`` that re-exports a
submodule a "cycle").

The *rooms* are the top-level modules and packages of ``cbh_exu``; :data:`LAYERS` orders them,
and a room imports only rooms of lower layers (ARCHITECTURE.md draws it). The counts of issue 18
(rooms, floors: the longest chain of room dependencies) are checked on the graph itself.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

PACKAGE = "cbh_exu"
ROOT = Path(__file__).resolve().parents[2] / PACKAGE


def _module_name(path: Path, root: Path = ROOT) -> str:
    parts = [root.name, *path.relative_to(root).with_suffix("").parts]
    if parts[-1] == "__init__":
        parts = parts[:-1]
    return ".".join(parts)


def _is_type_checking(test: ast.expr) -> bool:
    return ((isinstance(test, ast.Name) and test.id == "TYPE_CHECKING")
            or (isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING"))


def _imports(tree: ast.AST, module: str, is_package: bool, modules: set[str],
             type_checking: bool = True) -> set[str]:
    """Modules of the package that ``tree`` (the source of ``module``) imports (with
    ``type_checking`` also those under ``if TYPE_CHECKING:``)."""
    out: set[str] = set()
    package = module if is_package else module.rpartition(".")[0]

    def visit(node: ast.AST) -> None:
        if not type_checking and isinstance(node, ast.If) and _is_type_checking(node.test):
            for child in node.orelse:
                visit(child)
            return
        if isinstance(node, ast.Import):
            for alias in node.names:
                if alias.name in modules:
                    out.add(alias.name)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")
                base = base[:len(base) - (node.level - 1)]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module or ""
            for alias in node.names:
                sub = f"{target}.{alias.name}"
                if sub in modules:
                    out.add(sub)
                elif target in modules:
                    out.add(target)
        for child in ast.iter_child_nodes(node):
            visit(child)

    visit(tree)
    out.discard(module)
    return out


def import_graph(root: Path = ROOT, type_checking: bool = True) -> dict[str, set[str]]:
    """{module: modules of the package it imports} for every ``.py`` file under ``root``."""
    files = {_module_name(f, root): f for f in sorted(root.rglob("*.py"))}
    modules = set(files)
    return {m: _imports(ast.parse(f.read_text(encoding="utf-8")), m, f.name == "__init__.py",
                        modules, type_checking) for m, f in files.items()}


def find_cycle(graph: dict[str, set[str]]) -> list[str] | None:
    """One cycle [a, b, ..., a] of ``graph`` (depth-first search), or None."""
    state: dict[str, int] = {}  # 1: on the current path, 2: done
    path: list[str] = []

    def dfs(u: str) -> list[str] | None:
        state[u] = 1
        path.append(u)
        for v in sorted(graph.get(u, ())):
            if state.get(v) == 1:
                return path[path.index(v):] + [v]
            if v not in state:
                found = dfs(v)
                if found:
                    return found
        path.pop()
        state[u] = 2
        return None

    for u in sorted(graph):
        if u not in state:
            found = dfs(u)
            if found:
                return found
    return None


def test_cycle_finder_finds_a_planted_cycle(tmp_path):
    """The checker can fail: a lazy import inside a function closes a cycle; so does a
    TYPE_CHECKING import (a type in the wrong room)."""
    pkg = tmp_path / "pkg"
    pkg.mkdir()
    (pkg / "__init__.py").write_text("")
    (pkg / "a.py").write_text("from .b import f\n")
    (pkg / "b.py").write_text("from typing import TYPE_CHECKING\n"
                              "if TYPE_CHECKING:\n    from .c import C\n"
                              "def f():\n    from . import c\n")
    (pkg / "c.py").write_text("from typing import TYPE_CHECKING\n"
                              "if TYPE_CHECKING:\n    from .a import f\n")
    graph = import_graph(pkg, type_checking=False)
    assert graph["pkg.b"] == {"pkg.c"} and graph["pkg.c"] == set()
    assert find_cycle(graph) is None
    assert find_cycle(import_graph(pkg)) == ["pkg.a", "pkg.b", "pkg.c", "pkg.a"]
    (pkg / "c.py").write_text("def g():\n    from .a import f\n")
    assert find_cycle(import_graph(pkg)) == ["pkg.a", "pkg.b", "pkg.c", "pkg.a"]


def test_no_import_cycle_in_the_package():
    graph = import_graph()
    assert len(graph) > 20 and "cbh_exu.simulation.run" in graph
    cycle = find_cycle(graph)
    if cycle:
        pytest.fail("import cycle: " + " -> ".join(cycle))


# ------------------------------------------------------------------------------------------------
# rooms and layers

#: the rooms of the package from the bottom up; a room imports only rooms of lower layers
LAYERS: tuple[tuple[str, ...], ...] = (
    ("files", "signals", "geometry"),  # writing a file safely; the signal guard; centre curves
    ("params",),  # typed parameters, their facts, design files
    ("beams", "contact"),  # the beam models (one record per kind); the contact law and points
    ("robots", "checks"),  # one hopper as one Exudyn system; is it a robot that can be?
    ("simulation",),  # a run: whole or step by step, contact update, recording
    ("analysis",),  # a run's metrics, stress, the clamped structure
    ("evaluate",),  # the one evaluation of a design (one or K starts)
    ("studies", "fmu"),  # many evaluations on the one pool; the co-simulation FMU
    ("app",),  # the command line, Hydra configs, run folders, exit statuses
    ("__main__",),
)
#: what no room below the app may import (the app edge's own libraries)
EDGE_LIBRARIES = ("hydra", "omegaconf")
#: issue 18's limits on the house
MAX_ROOMS, MAX_FLOORS = 26, 10


def room(module: str) -> str:
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else parts[0]


def room_graph(root: Path = ROOT) -> dict[str, set[str]]:
    """{room: the other rooms it imports} (type-only imports included)."""
    out: dict[str, set[str]] = {}
    for module, targets in import_graph(root).items():
        if module == root.name:
            continue
        out.setdefault(room(module), set()).update(
            room(t) for t in targets if t != root.name and room(t) != room(module))
    return out


def layer_of(name: str) -> int:
    for i, names in enumerate(LAYERS):
        if name in names:
            return i
    raise KeyError(name)


def layer_violations(root: Path = ROOT) -> list[str]:
    """'room -> room' for every import that does not go downwards, 'module -> hydra' for an
    edge library below the app, and 'room: not in LAYERS' for a room nobody placed."""
    found = []
    graph = room_graph(root)
    for r in sorted(graph):
        try:
            layer = layer_of(r)
        except KeyError:
            found.append(f"{r}: not in LAYERS (place the new room in"
                         " tests/unit/test_architecture.py and ARCHITECTURE.md)")
            continue
        found += [f"{r} -> {t}" for t in sorted(graph[r])
                  if t in {n for names in LAYERS for n in names} and layer_of(t) >= layer]
    app = layer_of("app")
    for f in sorted(root.rglob("*.py")):
        module = _module_name(f, root)
        if module != root.name and room(module) in {n for names in LAYERS[:app] for n in names}:
            libs = _external_imports(ast.parse(f.read_text(encoding="utf-8")))
            found += [f"{module} -> {lib}" for lib in sorted(libs & set(EDGE_LIBRARIES))]
    return found


def _external_imports(tree: ast.AST) -> set[str]:
    """Top-level names of the absolute imports in ``tree`` (any depth, TYPE_CHECKING included:
    an annotation naming a Hydra type is a dependency too)."""
    out: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out |= {a.name.split(".")[0] for a in node.names}
        elif isinstance(node, ast.ImportFrom) and not node.level and node.module:
            out.add(node.module.split(".")[0])
    return out


def floors(graph: dict[str, set[str]]) -> dict[str, int]:
    """The floor of every room: 1 + the highest floor it imports (1: imports no room)."""
    memo: dict[str, int] = {}

    def floor(r: str) -> int:
        if r not in memo:
            memo[r] = 1 + max((floor(t) for t in graph.get(r, ())), default=0)
        return memo[r]

    return {r: floor(r) for r in graph}


def test_layer_checker_finds_rooms_reaching_up(tmp_path):
    pkg = tmp_path / PACKAGE
    (pkg / "studies").mkdir(parents=True)
    (pkg / "app").mkdir()
    for f in ("__init__.py", "studies/__init__.py", "studies/sweep.py", "app/__init__.py",
              "app/config.py", "params.py"):
        (pkg / f).write_text("")
    (pkg / "simulation.py").write_text("def f():\n    from .studies import sweep\n")
    (pkg / "analysis.py").write_text("from omegaconf import DictConfig\n")
    (pkg / "evaluate.py").write_text("from typing import TYPE_CHECKING\n"
                                     "if TYPE_CHECKING:\n    from .app import config\n")
    (pkg / "geometry.py").write_text("import numpy\nfrom . import params\n")
    (pkg / "attic.py").write_text("")
    assert layer_violations(pkg) == [
        "attic: not in LAYERS (place the new room in tests/unit/test_architecture.py and"
        " ARCHITECTURE.md)",
        "evaluate -> app", "geometry -> params", "simulation -> studies",
        f"{PACKAGE}.analysis -> omegaconf"]


def test_every_room_imports_only_downwards_and_no_hydra_below_the_app():
    assert not layer_violations(), "\n".join(layer_violations())


def test_the_house_has_at_most_26_rooms_on_at_most_10_floors():
    graph = room_graph()
    rooms = {room(m) for m in import_graph()} - {PACKAGE}
    assert set(graph) == rooms
    assert len(rooms) <= MAX_ROOMS, sorted(rooms)
    assert rooms == {n for names in LAYERS for n in names}, "LAYERS lists every room, no other"
    top = max(floors(graph).values())
    assert top <= MAX_FLOORS, floors(graph)
