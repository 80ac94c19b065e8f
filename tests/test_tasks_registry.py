"""The task registry: a task file's ``kind`` picks its runner; a new kind is a module + a YAML."""

from __future__ import annotations

import sys
import textwrap
from pathlib import Path

import pytest

from cbh_exu import cli, task_registry
from cbh_exu.task_registry import TASKS, TaskUnavailableError, resolve_task, runner_path


def test_built_in_kinds_come_from_the_table_and_cli_sees_the_same_table():
    assert cli.TASKS is TASKS
    assert runner_path("simulate") == "cbh_exu.cli:run_simulate"
    assert runner_path("optimize") == "cbh_exu.studies.optimize:run_optimize_from_config"
    from cbh_exu.studies import optimize, sweep

    assert resolve_task("sweep") is sweep.run_from_config
    assert resolve_task("optimize") is optimize.run_optimize_from_config


def test_other_kinds_are_found_by_their_module_name_under_studies():
    # not in the table: cbh_exu.studies.<kind>:run_from_config
    assert "continuation" not in TASKS
    assert runner_path("continuation") == "cbh_exu.studies.continuation:run_from_config"
    from cbh_exu.studies import continuation

    assert resolve_task("continuation") is continuation.run_from_config
    with pytest.raises(TaskUnavailableError, match=r"cbh_exu.studies.pool has no run_from_config"):
        resolve_task("pool")  # a module without a runner is not a task kind
    for bad in ("no_such_kind", "../pool", "Pool", "", None, 3):
        with pytest.raises(ValueError, match="is unknown.*simulate.*fidelity"):
            runner_path(bad)


RUNNER = '''
CALLS = []


def run_from_config(cfg, params, outdir):
    CALLS.append((cfg.task.name, cfg.task.greeting, params.design.omega, str(outdir)))
    return 0
'''


def test_a_new_kind_is_a_runner_module_and_a_task_file(tmp_path, monkeypatch):
    """End to end in one process: ``kind: hello`` runs ``<package>.hello:run_from_config``."""
    pkg = tmp_path / "src" / "my_studies"
    pkg.mkdir(parents=True)
    (pkg / "__init__.py").write_text("")
    (pkg / "hello.py").write_text(RUNNER)  # file 1: the runner
    conf = tmp_path / "conf" / "task"
    conf.mkdir(parents=True)
    (conf / "hi.yaml").write_text(textwrap.dedent("""\
        name: hi
        kind: hello
        greeting: hello there
    """))  # file 2: the task file (here in a --config-dir folder)
    monkeypatch.syspath_prepend(str(tmp_path / "src"))
    monkeypatch.setattr(task_registry, "STUDIES_PACKAGE", "my_studies")
    run = tmp_path / "run"
    monkeypatch.setattr(sys, "argv", ["cbh_exu", "-cd", str(tmp_path / "conf"), "task=hi",
                                      "design.omega=20.5", f"hydra.run.dir={run}"])
    with pytest.raises(SystemExit) as info:
        cli.main()
    assert info.value.code == 0
    import my_studies.hello as hello

    assert hello.CALLS == [("hi", "hello there", 20.5, str(Path(run)))]
