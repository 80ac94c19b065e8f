"""Task kinds and their runners: a task file's ``kind`` picks what ``python -m cbh_exu`` runs.

A runner is ``f(cfg: DictConfig, params: HopperParams, outdir: pathlib.Path) -> int`` (the exit
code; ``outdir`` is Hydra's run folder). The runner of ``kind: K`` is

1. ``TASKS[K]`` (``"module:function"``) for the built-in kinds whose runners live elsewhere
   (``simulate`` in the CLI, ``fidelity``, ``fmu``, ``sweep``/``optimize``, ...), else
2. ``cbh_exu.studies.K:run_from_config`` -- found by the kind's name, so that a new kind of task
   is 2 files: ``cbh_exu/studies/K.py`` with ``run_from_config`` and ``conf/task/<name>.yaml``
   with ``kind: K`` (and whatever keys its runner reads from ``cfg.task``).

Runner modules are imported only when their kind runs (the CLI starts fast; a kind whose optional
dependency is missing fails alone, :class:`TaskUnavailableError`). Imports nothing of the package.
"""

from __future__ import annotations

import importlib
import importlib.util
import re
from collections.abc import Callable

__all__ = ["RECORDING_KINDS", "RESUMABLE", "STUDIES_PACKAGE", "TASKS", "TaskUnavailableError",
           "resolve_task", "runner_path"]

#: built-in task kind → "module:function" of its runner
TASKS: dict[str, str] = {
    "simulate": "cbh_exu.cli:run_simulate",
    "sweep": "cbh_exu.studies.sweep:run_from_config",
    "optimize": "cbh_exu.studies.optimize:run_optimize_from_config",
    "fidelity": "cbh_exu.fidelity:run_from_config",
    "fmu": "cbh_exu.fmu.build:run_from_config",
    "robustness": "cbh_exu.studies.robustness:run_from_config",
    "search": "cbh_exu.studies.search:run_from_config",
    "compare_methods": "cbh_exu.studies.compare:run_from_config",
    "sensitivity": "cbh_exu.studies.sensitivity:run_from_config",
}
#: the package whose module ``<kind>`` runs a kind not in :data:`TASKS`
STUDIES_PACKAGE = "cbh_exu.studies"
#: the function such a module defines
RUNNER_NAME = "run_from_config"
#: task kinds that resume from their run folder (an interrupted run prints the resume command)
RESUMABLE = ("sweep", "optimize", "search", "compare_methods")
#: task kinds whose runs record a trajectory with the config's sim settings (size refused early)
RECORDING_KINDS = ("simulate", "sweep", "optimize", "robustness")

_KIND = re.compile(r"[a-z][a-z0-9_]*")


class TaskUnavailableError(ValueError):
    """The task's runner module is not installed (or lacks the runner)."""


def _unknown(kind: object) -> ValueError:
    return ValueError(f"task.kind '{kind}' is unknown (allowed: {', '.join(TASKS)}, or K with a"
                      f" module cbh_exu/studies/K.py defining {RUNNER_NAME})")


def runner_path(kind: object) -> str:
    """``"module:function"`` of a kind's runner (module docstring); ValueError when unknown."""
    if isinstance(kind, str) and kind in TASKS:
        return TASKS[kind]
    if not isinstance(kind, str) or not _KIND.fullmatch(kind):
        raise _unknown(kind)
    module = f"{STUDIES_PACKAGE}.{kind}"
    if importlib.util.find_spec(module) is None:
        raise _unknown(kind)
    return f"{module}:{RUNNER_NAME}"


def resolve_task(kind: object) -> Callable[..., int]:
    """The runner of a task kind; ValueError for an unknown kind, :class:`TaskUnavailableError`
    when its module cannot be imported for a missing dependency or lacks the runner."""
    module_name, func_name = runner_path(kind).split(":")
    try:
        module = importlib.import_module(module_name)
    except ModuleNotFoundError as exc:
        raise TaskUnavailableError(f"task kind '{kind}' is not available in this installation"
                                   f" (missing module {exc.name})") from exc
    func = getattr(module, func_name, None)
    if func is None:
        raise TaskUnavailableError(f"task kind '{kind}' is not available in this installation"
                                   f" ({module_name} has no {func_name})")
    return func
