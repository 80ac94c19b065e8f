"""The task registry: a task file's ``kind`` picks its runner; a new kind is a module + a YAML."""

from __future__ import annotations

import sys
import textwrap
from pathlib import Path

import pytest

from cbh_exu.app import tasks as task_registry
from cbh_exu.app.tasks import TASKS, TaskUnavailableError, resolve_task, runner_path


def test_built_in_kinds_come_from_the_one_table():
    from cbh_exu.app import runners

    assert runner_path("simulate") == "cbh_exu.app.runners:run_simulate"
    assert resolve_task("sweep") is runners.run_sweep
    assert resolve_task("optimize") is runners.run_optimize
    # the lists the CLI reads are views of the table
    assert set(task_registry.RESUMABLE) == {k for k, t in TASKS.items() if t.resumable}
    # every kind whose runs record at the config's sim settings (their run size is refused up
    # front); the FMU records nothing, fidelity checks its own task.t_end
    assert {"robustness", "search", "sensitivity"} <= set(task_registry.RECORDING_KINDS)
    assert not {"fmu", "fidelity"} & set(task_registry.RECORDING_KINDS)
    text = task_registry.help_text()
    for kind in TASKS:  # --help lists every kind (robustness too)
        assert f"  {kind} " in text, kind


def test_other_kinds_are_found_by_their_module_name_under_studies():
    # not in the table: cbh_exu.studies.<kind>:run_from_config
    assert "pool" not in TASKS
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
        from cbh_exu.app import cli

        cli.main()
    assert info.value.code == 0
    import my_studies.hello as hello

    assert hello.CALLS == [("hi", "hello there", 20.5, str(Path(run)))]
