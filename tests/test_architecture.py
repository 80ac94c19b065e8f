"""The package's module import graph has no cycle.

Every module of ``cbh_exu`` is parsed with :mod:`ast` (nothing is imported or run); an edge
A -> B is any ``import``/``from ... import`` of B in A, at module level or inside a function (a
lazy import closes a cycle all the same: the two modules still depend on each other), except the
imports under ``if TYPE_CHECKING:`` (annotations only, never executed). ``from pkg import name``
is an edge to ``pkg.name`` when that is a module, else to ``pkg``. Importing ``a.b.c`` runs
``a/__init__`` and ``a/b/__init__`` too, but those implicit parent edges are not counted (they
would make every package ``__init__`` that re-exports a submodule a "cycle").
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

PACKAGE = "cbh_exu"
ROOT = Path(__file__).resolve().parents[1] / PACKAGE


def _module_name(path: Path, root: Path = ROOT) -> str:
    parts = [root.name, *path.relative_to(root).with_suffix("").parts]
    if parts[-1] == "__init__":
        parts = parts[:-1]
    return ".".join(parts)


def _is_type_checking(test: ast.expr) -> bool:
    return ((isinstance(test, ast.Name) and test.id == "TYPE_CHECKING")
            or (isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING"))


def _imports(tree: ast.AST, module: str, is_package: bool, modules: set[str]) -> set[str]:
    """Modules of the package that ``tree`` (the source of ``module``) imports."""
    out: set[str] = set()
    package = module if is_package else module.rpartition(".")[0]

    def visit(node: ast.AST) -> None:
        if isinstance(node, ast.If) and _is_type_checking(node.test):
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


def import_graph(root: Path = ROOT) -> dict[str, set[str]]:
    """{module: modules of the package it imports} for every ``.py`` file under ``root``."""
    files = {_module_name(f, root): f for f in sorted(root.rglob("*.py"))}
    modules = set(files)
    return {m: _imports(ast.parse(f.read_text(encoding="utf-8")), m, f.name == "__init__.py",
                        modules) for m, f in files.items()}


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
    """The checker can fail: a lazy import inside a function closes a cycle; TYPE_CHECKING
    imports do not."""
    pkg = tmp_path / "pkg"
    pkg.mkdir()
    (pkg / "__init__.py").write_text("")
    (pkg / "a.py").write_text("from .b import f\n")
    (pkg / "b.py").write_text("from typing import TYPE_CHECKING\n"
                              "if TYPE_CHECKING:\n    from .c import C\n"
                              "def f():\n    from . import c\n")
    (pkg / "c.py").write_text("from typing import TYPE_CHECKING\n"
                              "if TYPE_CHECKING:\n    from .a import f\n")
    graph = import_graph(pkg)
    assert graph["pkg.b"] == {"pkg.c"} and graph["pkg.c"] == set()
    assert find_cycle(graph) is None
    (pkg / "c.py").write_text("def g():\n    from .a import f\n")
    assert find_cycle(import_graph(pkg)) == ["pkg.a", "pkg.b", "pkg.c", "pkg.a"]


def test_no_import_cycle_in_the_package():
    graph = import_graph()
    assert len(graph) > 20 and "cbh_exu.simulation" in graph
    cycle = find_cycle(graph)
    if cycle:
        pytest.fail("import cycle: " + " -> ".join(cycle))


# ------------------------------------------------------------------------------------------------
# layers: the physics knows nothing of Hydra, the files or the studies

#: the physics core: parameters, geometry, beams, contact, robots, simulation, metrics, analyses
PHYSICS = ("params", "geometry", "beams", "contact", "contact_symbolic", "robots", "robot",
           "robot_ancf", "robot_bodies", "contact_update", "recording", "simulation", "stepper",
           "metrics", "structure", "analysis")
#: what the physics must not import: studies and outputs, the FMU, the Hydra edge
ABOVE_PHYSICS = ("studies", "sweep", "tasks", "fidelity", "outputs", "console", "fmu",
                 "fmu_build", "fmu_slave", "config", "cli", "task_registry", "hydra_collect",
                 "exit_status", "__main__")
#: third-party packages of the edge (configs, CLI)
EDGE_LIBRARIES = ("hydra", "omegaconf")


def _in(module: str, names: tuple[str, ...]) -> bool:
    rest = module.removeprefix(f"{PACKAGE}.")
    return rest.split(".")[0] in names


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


def layer_violations(root: Path = ROOT) -> list[str]:
    """'module -> imported' for every physics module importing above the physics or Hydra."""
    found = []
    for module, targets in import_graph(root).items():
        if not _in(module, PHYSICS):
            continue
        found += [f"{module} -> {t}" for t in sorted(targets) if _in(t, ABOVE_PHYSICS)]
    for f in sorted(root.rglob("*.py")):
        module = _module_name(f, root)
        if _in(module, PHYSICS):
            libs = _external_imports(ast.parse(f.read_text(encoding="utf-8")))
            found += [f"{module} -> {lib}" for lib in sorted(libs & set(EDGE_LIBRARIES))]
    return found


def test_layer_checker_finds_a_physics_module_reaching_up(tmp_path):
    pkg = tmp_path / PACKAGE
    (pkg / "studies").mkdir(parents=True)
    for f in ("__init__.py", "studies/__init__.py", "studies/sweep.py", "config.py"):
        (pkg / f).write_text("")
    (pkg / "simulation.py").write_text("def f():\n    from .studies import sweep\n")
    (pkg / "metrics.py").write_text("from omegaconf import DictConfig\n")
    (pkg / "geometry.py").write_text("import numpy\n")
    assert layer_violations(pkg) == [f"{PACKAGE}.simulation -> {PACKAGE}.studies.sweep",
                                     f"{PACKAGE}.metrics -> omegaconf"]


def test_the_physics_imports_neither_hydra_nor_the_layers_above_it():
    assert not layer_violations(), "\n".join(layer_violations())
