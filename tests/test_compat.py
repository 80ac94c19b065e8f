"""The old import paths of version 0.1 (before the robots/, studies/ and fmu/ packages) still
work, give the very objects of their new homes, and say where those are (DeprecationWarning); no
code of the project itself imports them any more."""

from __future__ import annotations

import importlib
import re
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

#: old module → (a name it offered, the module that defines it now)
OLD_PATHS = {
    "cbh_exu.robot": [("Robot", "cbh_exu.robots.chain_tree"),
                      ("build_robot", "cbh_exu.robots.registry"),
                      ("FootContact", "cbh_exu.robots.foot"),
                      ("rotor_properties", "cbh_exu.robots.parts")],
    "cbh_exu.robot_ancf": [("AncfRobot", "cbh_exu.robots.ancf")],
    "cbh_exu.robot_bodies": [("BodyChainRobot", "cbh_exu.robots.chain_bodies")],
    "cbh_exu.contact_symbolic": [("SymbolicContact", "cbh_exu.robots.contact_symbolic"),
                                 ("FOOT_LINK", "cbh_exu.robots.chain_tree")],
    "cbh_exu.sweep": [("run_sweep", "cbh_exu.studies.sweep"),
                      ("run_optimize", "cbh_exu.studies.optimize"),
                      ("load_task", "cbh_exu.studies.task_files"),
                      ("plot_sweep", "cbh_exu.studies.plots"),
                      ("plan_points", "cbh_exu.studies.sweep_points")],
    "cbh_exu.tasks": [("task_from_dict", "cbh_exu.studies.task_spec"),
                      ("coupled_point", "cbh_exu.studies.task_points")],
    "cbh_exu.fmu_build": [("build_fmu", "cbh_exu.fmu.build")],
    "cbh_exu.fmu_slave": [("SlaveModel", "cbh_exu.fmu.slave")],
}


@pytest.mark.parametrize("old", list(OLD_PATHS))
def test_an_old_path_warns_where_to_go_and_gives_the_same_objects(old, monkeypatch):
    monkeypatch.delitem(sys.modules, old, raising=False)
    with pytest.warns(DeprecationWarning, match=f"{re.escape(old)} is an old import path"):
        module = importlib.import_module(old)
    for name, home in OLD_PATHS[old]:
        assert getattr(module, name) is getattr(importlib.import_module(home), name), name


def test_the_fmu_aliases_are_the_modules_themselves(monkeypatch):
    import cbh_exu.fmu.build as build

    monkeypatch.delitem(sys.modules, "cbh_exu.fmu_build", raising=False)
    with pytest.warns(DeprecationWarning):
        alias = importlib.import_module("cbh_exu.fmu_build")
    assert alias is build  # monkeypatching the old name patches the module


def test_no_code_of_the_project_imports_an_old_path():
    olds = "|".join(re.escape(m.split(".")[1]) for m in OLD_PATHS)
    absolute = re.compile(rf"(from|import) cbh_exu\.({olds})\b|from cbh_exu import ({olds})\b")
    relative = re.compile(rf"from \.({olds}) import")  # in cbh_exu/ itself: the old module
    files = [*ROOT.glob("cbh_exu/**/*.py"), *ROOT.glob("tests/*.py"), *ROOT.glob("bench/*.py"),
             *ROOT.glob("examples/*.py"), *ROOT.glob("notebooks/*.ipynb")]
    shims = {ROOT / "cbh_exu" / f"{m.split('.')[1]}.py" for m in OLD_PATHS}
    found = []
    for f in files:
        if f in shims or f.name == "test_compat.py":
            continue
        top = f.parent == ROOT / "cbh_exu"
        found += [f"{f.relative_to(ROOT)}:{i}" for i, line in enumerate(
            f.read_text(encoding="utf-8").splitlines(), 1)
            if absolute.search(line) or (top and relative.search(line))]
    assert not found, found
