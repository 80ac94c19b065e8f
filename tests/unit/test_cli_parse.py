"""The CLI's in-process parts (no subprocess): eps rewriting of argv, a failed build's files,
a missing task module, a runner's ValueError as one line. ``python -m cbh_exu`` itself:
tests/system/test_cli.py."""

from __future__ import annotations

import json
import sys

import numpy as np
import pytest

from cbh_exu.app import cli
from cbh_exu.params import HopperParams

# ------------------------------------------------------------------------------------------------
# the files of a run that failed to build


def test_write_run_of_a_failed_build(tmp_path):
    from omegaconf import OmegaConf

    from cbh_exu.app.outputs import write_run
    from cbh_exu.evaluate import Evaluation

    ev = Evaluation(HopperParams(), {"ok": False, "speed": float("nan"),
                                     "cost_of_transport": float("inf"),
                                     "success": np.bool_(False), "steps": np.int64(0)})
    written = write_run(ev, OmegaConf.create({"animate": True}), tmp_path)
    assert set(written) == {"config", "metrics"}
    text = (tmp_path / "metrics.json").read_text()
    assert json.loads(text) == {"ok": False, "speed": None, "cost_of_transport": "inf",
                                "success": False, "steps": 0}


# ------------------------------------------------------------------------------------------------
# errors inside the process: one line, status 2


def test_missing_task_module_is_reported(monkeypatch):
    from cbh_exu.app.tasks import TASKS, TaskKind

    monkeypatch.setitem(TASKS, "ghost", TaskKind("cbh_exu._no_such_module:run_from_config", ""))
    from cbh_exu.app.tasks import TaskUnavailableError

    with pytest.raises(TaskUnavailableError,
                       match="task kind 'ghost' is not available in this installation"):
        cli.resolve_task("ghost")
    monkeypatch.setitem(TASKS, "ghost", TaskKind("cbh_exu.params:no_such_runner", ""))
    with pytest.raises(ValueError, match="not available in this installation"):
        cli.resolve_task("ghost")


def test_runner_value_error_becomes_one_line(tmp_path, monkeypatch, capsys):
    def bad_runner(cfg, params, outdir):
        raise ValueError("task 'x': eps_range must have two numbers")

    monkeypatch.setattr(cli, "resolve_task", lambda kind: bad_runner)
    monkeypatch.setattr(sys, "argv", ["cbh_exu", f"hydra.run.dir={tmp_path}"])
    monkeypatch.delenv("HYDRA_FULL_ERROR", raising=False)
    monkeypatch.delenv("CBH_EXU_FULL_ERROR", raising=False)
    with pytest.raises(SystemExit) as info:
        cli.main()
    assert info.value.code == 2
    err = [ln for ln in capsys.readouterr().err.splitlines() if ln.strip()]
    assert err == ["error: task 'x': eps_range must have two numbers"]


# ------------------------------------------------------------------------------------------------
# argv rewriting


@pytest.mark.parametrize("argv,expected", [
    (["eps=0.8,1.2"], ["eps=[0.8,1.2]"]),
    (["eps=[0.8,1.2]"], ["eps=[0.8,1.2]"]),
    (["eps=1.1"], ["eps=1.1"]),
    (["task=shape", "eps=0.8,1.2", "n=5"], ["task=shape", "eps=[0.8,1.2]", "n=5"]),
    (["task.eps_range=0.8,1.2"], ["task.eps_range=[0.8,1.2]"]),
    (["+task.extra=1,2"], ["+task.extra=[1,2]"]),
    (["design.omega=18,20"], ["design.omega=18,20"]),
    (["beam=rigid_chain,ancf"], ["beam=rigid_chain,ancf"]),
    (["eps='0.8,1.2'"], ["eps='0.8,1.2'"]),
    (["-m", "eps=0.8,1.2"], ["-m", "eps=0.8,1.2"]),
    (["eps=0.8,1.2", "--multirun"], ["eps=0.8,1.2", "--multirun"]),
    (["hydra.mode=MULTIRUN", "eps=0.8,1.2"], ["hydra.mode=MULTIRUN", "eps=0.8,1.2"]),
    (["--config-dir", "eps=0.8,1.2"], ["--config-dir", "eps=0.8,1.2"]),
])
def test_rewrite_argv(argv, expected):
    assert cli.rewrite_argv(argv) == expected
