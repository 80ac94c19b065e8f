"""Task kinds: the one table of what ``python -m cbh_exu task=NAME`` can run.

A task file's ``kind`` (``conf/task/*.yaml``) picks a :class:`TaskKind` of :data:`TASKS`: its
runner (``"module:function"``, ``f(cfg, params, outdir) -> exit code``, imported only when the
kind runs, so the CLI starts fast and a kind whose optional dependency is missing fails alone:
:class:`TaskUnavailableError`), whether an interrupted run resumes from its folder (the CLI then
prints the command), whether its runs record a trajectory with the config's sim settings (the
run size is checked before work starts), and its one-line description (``--help``). Everything
that lists tasks reads this table: the CLI, ``--help``, the resume message, the run-size check.

A kind not in the table is looked up by its name: ``cbh_exu.studies.K:run_from_config`` (so a
new kind of task is that module and its task file; it gets the composed config, the validated
parameters and the run folder, and plugs into :func:`cbh_exu.evaluate.evaluate` and
:func:`cbh_exu.studies.pool.map` like every study). Imports nothing of the package.
"""

from __future__ import annotations

import importlib
import importlib.util
import re
from collections.abc import Callable
from dataclasses import dataclass

__all__ = ["RECORDING_KINDS", "RESUMABLE", "STUDIES_PACKAGE", "TASKS", "TaskKind",
           "TaskUnavailableError", "resolve_task", "runner_path"]


@dataclass(frozen=True)
class TaskKind:
    """One kind of task (module docstring)."""

    runner: str  # "module:function"
    summary: str  # one line for --help
    resumable: bool = False  # an interrupted run continues in the same folder
    recording: bool = False  # runs record a trajectory at the config's sim settings (fidelity
    # checks its own: its task.t_end replaces sim.t_end)


_R = "cbh_exu.app.runners"
#: every built-in kind (the order of --help)
TASKS: dict[str, TaskKind] = {
    "simulate": TaskKind(f"{_R}:run_simulate", "one simulation (the default): config.yaml,"
                         " metrics.json, trajectory.npz/.csv, summary.png, animation.gif"
                         " (animate=true)", recording=True),
    "sweep": TaskKind(f"{_R}:run_sweep", "an eps-coupled parameter sweep (task=frequency,"
                      " stiffness, size, shape, offset_angle, leg_weight): results.csv,"
                      " speed_vs_eps.png, best_design.yaml", resumable=True, recording=True),
    "optimize": TaskKind(f"{_R}:run_optimize", "the report's procedure: sweeps in turn, each from"
                         " the previous best; optimize_summary.csv, the final design",
                         resumable=True, recording=True),
    "robustness": TaskKind(f"{_R}:run_robustness", "one design from K initial rotor phases:"
                           " robustness.csv, the speed's median and spread", recording=True),
    "lateral": TaskKind(f"{_R}:run_lateral", "the spatial robot (robot=spatial) perturbed out"
                        " of its plane (roll, heading, rotor offset, clamp yaw): heading drift"
                        " per metre, lateral drift, max roll, upright; lateral.csv,"
                        " lateral_path.png", recording=True),
    "search": TaskKind(f"{_R}:run_search", "all design parameters at once with Optuna"
                       " (CMA-ES, TPE, random): trials.csv, best_design.yaml, study.journal",
                       resumable=True, recording=True),
    "compare_methods": TaskKind(f"{_R}:run_compare", "the report's procedure against CMA-ES, TPE"
                                " and random search at equal budgets", resumable=True,
                                recording=True),
    "sensitivity": TaskKind(f"{_R}:run_sensitivity", "which design parameters the speed and"
                            " the gait depend on: Morris screening (task=sensitivity), Sobol"
                            " indices (task=sobol), each index with its interval; task=gait_map:"
                            " speed over omega x stiffness with the modes", resumable=True,
                            recording=True),
    "fidelity": TaskKind(f"{_R}:run_fidelity", "one design with every beam model at several N:"
                         " stiffness, modes, speed (fidelity.csv)"),
    "fmu": TaskKind(f"{_R}:run_fmu", "build the co-simulation FMU"
                    " (CurvedBeamHopper.fmu)"),
}
#: the kind that ``continuation=up|down|both`` turns a frequency sweep into
CONTINUATION = TaskKind(f"{_R}:run_continuation", "a frequency sweep as one run, the state"
                        " carried from point to point", recording=True)
#: the package whose module ``<kind>`` runs a kind not in :data:`TASKS`
STUDIES_PACKAGE = "cbh_exu.studies"
#: the function such a module defines
RUNNER_NAME = "run_from_config"
#: task kinds that resume from their run folder (an interrupted run prints the resume command)
RESUMABLE = tuple(k for k, t in TASKS.items() if t.resumable)
#: task kinds whose runs record a trajectory with the config's sim settings (size refused early)
RECORDING_KINDS = tuple(k for k, t in TASKS.items() if t.recording)

_KIND = re.compile(r"[a-z][a-z0-9_]*")


class TaskUnavailableError(ValueError):
    """The task's runner module is not installed (or lacks the runner)."""


def _unknown(kind: object) -> ValueError:
    return ValueError(f"task.kind '{kind}' is unknown (allowed: {', '.join(TASKS)}, or K with a"
                      f" module cbh_exu/studies/K.py defining {RUNNER_NAME})")


def runner_path(kind: object) -> str:
    """``"module:function"`` of a kind's runner (module docstring); ValueError when unknown."""
    if isinstance(kind, str) and kind in TASKS:
        return TASKS[kind].runner
    if not isinstance(kind, str) or not _KIND.fullmatch(kind):
        raise _unknown(kind)
    module = f"{STUDIES_PACKAGE}.{kind}"
    if importlib.util.find_spec(module) is None:
        raise _unknown(kind)
    return f"{module}:{RUNNER_NAME}"


def resolve_task(kind: object) -> Callable[..., int]:
    """The runner of a task kind; ValueError for an unknown kind, :class:`TaskUnavailableError`
    when its module cannot be imported for a missing dependency or lacks the runner."""
    return _load(runner_path(kind), kind)


def _load(path: str, kind: object) -> Callable[..., int]:
    module_name, func_name = path.split(":")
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


def continuation_runner() -> Callable[..., int]:
    """The runner of ``continuation=up|down|both`` (:data:`CONTINUATION`)."""
    return _load(CONTINUATION.runner, "continuation")


def help_text(width: int = 100) -> str:
    """The task kinds for ``--help``: name and summary, wrapped to ``width``."""
    import textwrap

    lines = []
    for name, t in TASKS.items():
        body = textwrap.wrap(t.summary, width - 21)
        lines.append(f"  {name:<17}  {body[0]}")
        lines += [" " * 21 + b for b in body[1:]]
    return "\n".join(lines)
