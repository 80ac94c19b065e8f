"""The report's procedure (chapter 4, ``task=optimize``): sweeps in turn, each from the last best.

A stage is a sweep task (composed by Hydra: :mod:`cbh_exu.app.task_files`, so a stage file in
a ``--config-dir`` folder is found by its name and overrides reach it) with an optional range,
number of points or explicit ε. :func:`parse_stages` reads ``task.stages``/``rounds``/``accept``
of an optimize config; :func:`run_optimize` runs them: the initial design once
(``00_initial/``), then every stage's sweep (:func:`cbh_exu.studies.sweep.run_sweep`) into
``NN_<task>/`` from the current design, taking its best point by the acceptance rule. It writes
``optimize_summary.csv`` (initial vs final parameters and speed), ``optimize_stages.csv`` (one
row per stage), ``optimize.png`` and the final design (``best_design.yaml``,
``conf/design/best.yaml``). A folder belongs to one optimize config (:func:`optimize_config`);
a re-run resumes every stage. A line per stage goes to the module's logger;
:func:`run_optimize_from_config` (the CLI's runner of ``kind: optimize``) prints the result.

A stage in ``task.stages`` is a task name or a mapping::

    - frequency                          # conf/task/frequency.yaml, its own range
    - task: stiffness                    # the same with another range / number of points
      eps_range: [0.8, 1.8]
      n_points: 9
    - task: frequency                    # Hydra overrides composed with task=frequency (here:
      overrides: [task.follow=none]      #   its range does not follow the current design)
    - task: size
      eps: [0.9, 1.0, 1.1]               # exactly these points
"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..files import atomic_write
from ..params import HopperParams
from .plots import OPTIMIZE_BASE_LABEL, eps_text, plot_optimize
from .store import ResultsStore
from .sweep import SweepResult, edge_note, run_sweep, write_best, write_table
from .task_points import eps_values, follow_range, get_value
from .task_spec import TaskError, TaskSpec, task_from_dict

__all__ = ["DEFAULT_STAGES", "SUMMARY_PARAMS", "OptimizeResult", "Stage", "TaskLoader",
           "optimize_config", "parse_stages", "planned_runs", "run_optimize", "stage_line",
           "write_optimize_outputs"]

#: ``load(name_or_mapping, overrides=())``: a stage's task from its name (with Hydra overrides)
#: or from an inline mapping (the app's :func:`cbh_exu.app.task_files.load_task`)
TaskLoader = Callable[..., TaskSpec]

log = logging.getLogger(__name__)


def _float(v: Any) -> float:
    try:
        return float(v)
    except (TypeError, ValueError):
        return math.nan


DEFAULT_STAGES = ("frequency", "stiffness", "size", "shape")
SUMMARY_PARAMS = ("design.depth", "design.height", "design.thickness", "design.width",
                  "design.omega", "design.offset_angle")


@dataclass
class Stage:
    """One stage: its sweep task and, when given, its exact points."""

    task: TaskSpec
    eps: np.ndarray | None  # None: the task's default range (following the design for values)


STAGE_KEYS = ("task", "eps_range", "n_points", "eps", "overrides")


def _stage_task(s: Mapping[str, Any], load_task: TaskLoader) -> TaskSpec:
    """The task of a stage mapping: its name composed with its ``overrides``, or inline keys."""
    overrides = s.get("overrides") or []
    if isinstance(overrides, str) or not isinstance(overrides, Sequence) or not all(
            isinstance(o, str) for o in overrides):
        raise TaskError(f"optimize: a stage's overrides are a list of KEY=VALUE strings"
                        f" (got {overrides!r})")
    if not isinstance(s["task"], str):
        if overrides:
            raise TaskError("optimize: overrides need the stage's task by name (task: NAME)")
        return load_task(s["task"])
    return load_task(s["task"], overrides)


def parse_stages(spec: Mapping[str, Any] | None, load_task: TaskLoader
                 ) -> tuple[list[Stage], int, str]:
    """Stages, rounds and the acceptance rule of an optimize task config (module docstring).

    ``load_task(name_or_mapping, overrides=())`` makes a stage's task: the app composes a task
    given by name with Hydra (:func:`cbh_exu.app.task_files.load_task`: the running app's search
    path and overrides).
    """
    spec = dict(spec or {})
    raw = spec.get("stages") or list(DEFAULT_STAGES)
    rounds = spec.get("rounds", 1)
    accept = spec.get("accept", "improve")
    if isinstance(rounds, bool) or not isinstance(rounds, int) or rounds < 1:
        raise TaskError(f"optimize: rounds must be an integer >= 1 (got {rounds!r})")
    if accept not in ("improve", "best"):
        raise TaskError(f"optimize: accept must be improve or best (got {accept!r})")
    if not isinstance(raw, list):
        raise TaskError(f"optimize: stages must be a list of task names (got {raw!r})")
    stages = []
    for s in raw:
        if isinstance(s, str):
            stages.append(Stage(load_task(s), None))
            continue
        if not isinstance(s, Mapping) or "task" not in s:
            raise TaskError(f"optimize: a stage is a task name or {{task: NAME, eps_range: ...,"
                            f" n_points: ..., eps: [...], overrides: [...]}} (got {s!r})")
        extra = sorted(set(s) - set(STAGE_KEYS))
        if extra:
            raise TaskError(f"optimize: unknown stage key(s) {', '.join(extra)}")
        t = _stage_task(s, load_task).with_range(s.get("eps_range"), s.get("n_points"))
        stages.append(Stage(t, eps_values(t, s["eps"]) if s.get("eps") is not None else None))
    if any(st.task.kind != "sweep" for st in stages):
        raise TaskError("optimize: every stage must be a sweep task")
    return stages, rounds, accept


def optimize_config(base: HopperParams, stages: Sequence[Stage], rounds: int, accept: str,
                    n: int | None, robust: int | None = None) -> dict[str, Any]:
    """What a task=optimize folder belongs to: the base design and everything that picks points
    (and K, when given)."""
    config = {"kind": "optimize", "base": base.to_dict(), "rounds": rounds, "accept": accept,
              "n": n, "stages": [{**st.task.to_dict(), "description": None,
                                  "eps": None if st.eps is None else [float(e) for e in st.eps]}
                                 for st in stages]}
    return config if robust is None else {**config, "robust": robust}


def planned_runs(stages: Sequence[Stage], rounds: int, n: int | None) -> int:
    """The points an optimize run computes at most: the initial design and every stage's."""
    return 1 + rounds * sum(len(st.eps) if st.eps is not None else (n or st.task.n_points)
                            for st in stages)


@dataclass
class OptimizeResult:
    """What :func:`run_optimize` gives back: the initial and final designs and speeds [m/s],
    a row per stage, every stage's sweep, and the final design's metrics (its row)."""

    initial: HopperParams
    final: HopperParams
    initial_speed: float
    final_speed: float
    stages: list[dict[str, Any]]
    sweeps: list[SweepResult]
    outdir: Path
    final_metrics: dict[str, Any] | None = None


def run_optimize(base: HopperParams, stages: Sequence[Stage], outdir: str | Path, *,
                 rounds: int = 1, accept: str = "improve", n: int | None = None,
                 workers: int | None = None, progress: bool = True,
                 config_text: str | None = None, robust: int | None = None) -> OptimizeResult:
    """The report's procedure: each stage sweeps from the current design and takes its best point.

    ``robust`` = K scores every point by the median over K rotor phases (see :func:`run_sweep`).

    Scale tasks sweep around the current design (ε = 1 is the current design); value tasks sweep
    their default range moved to the current value (``follow``). ``accept='improve'`` takes a
    stage's best successful point only when it is faster than the current design (the current
    design's speed comes from the initial run and the previous stages), ``'best'`` always takes it.
    ``n`` overrides every stage's number of points. Stage sweeps go to ``outdir/NN_<task>/``; the
    folder belongs to this config (:func:`optimize_config`; another one is refused) and a re-run
    resumes every stage. A line per stage is logged as it ends.
    """
    outdir = Path(outdir)
    config = optimize_config(base, stages, rounds, accept, n, robust)
    with ResultsStore(outdir, config, csv_name=None):
        if config_text is not None:
            atomic_write(outdir / "config.yaml", config_text)
        return _run_stages(base, stages, outdir, rounds, accept, n, workers, progress, robust)


def _run_stages(base: HopperParams, stages: Sequence[Stage], outdir: Path, rounds: int,
                accept: str, n: int | None, workers: int | None,
                progress: bool, robust: int | None = None) -> OptimizeResult:
    init_sweep = run_sweep(_identity_task(), base, [1.0], outdir / "00_initial", workers=1,
                           progress=False, plot=False, robust=robust)
    r0 = init_sweep.rows[0]
    final_row: dict[str, Any] = dict(r0)
    current, speed = base, (_float(r0["speed"]) if r0["success"] == 1 else -math.inf)
    initial_speed = _float(r0["speed"])
    log.info("optimize: initial design speed %.4g m/s (success %s)", initial_speed,
             r0["success"])
    log_rows: list[dict[str, Any]] = [{"stage": 0, "round": 0, "task": "initial", "eps": 1.0,
                                       "speed": initial_speed, "success": r0["success"],
                                       "accepted": 1}]
    sweeps: list[SweepResult] = []
    k = 0
    total = rounds * len(stages)
    for rnd in range(1, rounds + 1):
        for st in stages:
            k += 1
            task = st.task
            if st.eps is not None:
                eps = st.eps
            else:
                lo, hi = follow_range(task, current)
                eps = eps_values(task.with_range((lo, hi)), None, n)
            res = run_sweep(task, current, eps, outdir / f"{k:02d}_{task.name}", workers=workers,
                            progress=progress, base_label=OPTIMIZE_BASE_LABEL, robust=robust)
            sweeps.append(res)
            b = res.best
            take = b is not None and (accept == "best" or _float(b["speed"]) > speed)
            if take:
                current, speed = res.best_params, _float(b["speed"])
                final_row = dict(b)
            log_rows.append({"stage": k, "round": rnd, "task": task.name,
                             "eps": _float(b["eps"]) if b else math.nan,
                             "speed": _float(b["speed"]) if b else math.nan,
                             "success": b["success"] if b else "", "accepted": int(take),
                             "current_speed": speed, "failed": res.failed,
                             "points": len(res.rows)})
            log.info("%s", stage_line(k, total, res, take, speed))
    out = OptimizeResult(base, current, initial_speed, speed, log_rows, sweeps, outdir,
                         final_metrics=final_row)
    write_optimize_outputs(out)
    return out


def stage_line(k: int, total: int, res: SweepResult, taken: bool, current_speed: float) -> str:
    """One line per optimize stage: its best point, whether it was taken, the edge warning."""
    b = res.best
    if b is None:
        best = "no successful point; kept the current design"
    else:
        verdict = ("taken" if taken else
                   f"not faster than the current design ({current_speed:.4g} m/s): kept it")
        best = (f"best {eps_text(res.task, _float(b['eps']))} speed {_float(b['speed']):.4g}"
                f" m/s, {verdict}{edge_note(res)}")
    lost = f", {res.lost} LOST with their workers (the resume computes them)" if res.lost else ""
    return (f"optimize stage {k}/{total} {res.task.name}: {best}; {res.failed} failed of"
            f" {len(res.rows)}{lost}")


def _identity_task() -> TaskSpec:
    return task_from_dict({"name": "initial", "couplings": {"design.omega": 0}})


def write_optimize_outputs(res: OptimizeResult) -> None:
    """optimize_summary.csv, optimize_stages.csv, optimize.png and the final design files."""
    rows = [{"quantity": path, "initial": get_value(res.initial, path),
             "final": get_value(res.final, path),
             "ratio": (get_value(res.final, path) / get_value(res.initial, path)
                       if get_value(res.initial, path) else math.nan)}
            for path in SUMMARY_PARAMS]
    rows.append({"quantity": "speed", "initial": res.initial_speed, "final": res.final_speed,
                 "ratio": res.final_speed / res.initial_speed if res.initial_speed else math.nan})
    write_table(res.outdir / "optimize_summary.csv", rows, ["quantity", "initial", "final",
                                                          "ratio"])
    write_table(res.outdir / "optimize_stages.csv", res.stages,
                ["stage", "round", "task", "eps", "speed", "success", "accepted",
                 "current_speed", "failed", "points"])
    write_best(res.final, res.outdir, f"final design of task=optimize: speed"
                                      f" {res.final_speed:.6g} m/s (initial"
                                      f" {res.initial_speed:.6g} m/s)")
    plot_optimize(res, res.outdir / "optimize.png")
