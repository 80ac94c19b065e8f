"""Hydra callback: collect the jobs of a multirun sweep into one results table, plot, best design.

``python -m cbh_exu -m task=size eps=0.8,0.9,1.0`` runs one job per ε (through any launcher: the
basic one, joblib, Ray, Slurm); every job writes a one-point sweep into its own folder
(``<sweep dir>/<job number>/results.csv``). At the end of the multirun :class:`CollectSweep` merges
them into ``<sweep dir>/results.csv`` (rows sorted by ε, with a ``job`` column),
``speed_vs_eps.png`` and ``best_design.yaml`` / ``conf/design/best.yaml`` -- the same outputs as a
sweep run in one process. Jobs of several tasks give one plot per task.

Enabled from the primary config (``conf/config.yaml``)::

    hydra:
      callbacks:
        collect_sweep:
          _target_: cbh_exu.hydra_collect.CollectSweep

It does nothing for single runs, and ignores jobs that are not sweeps (no ``results.csv``).
"""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Any

import yaml

from .sweep import (
    TaskSpec,
    best_row,
    columns_for,
    load_task,
    plot_sweep,
    read_table,
    sort_rows,
    write_best,
    write_table,
)

try:  # hydra is a dependency of the CLI; the module still imports without it (for collect())
    from hydra.experimental.callback import Callback
except ImportError:  # pragma: no cover
    Callback = object  # type: ignore[assignment,misc]

__all__ = ["CollectSweep", "collect"]


def _job_task(job_dir: Path) -> TaskSpec | None:
    cfg_path = job_dir / "config.yaml"
    if not cfg_path.exists():
        return None
    try:
        task = (yaml.safe_load(cfg_path.read_text()) or {}).get("task")
        return load_task(task)
    except Exception:  # noqa: BLE001 -- a job of another kind
        return None


def collect(sweep_dir: str | Path, *, plot: bool = True) -> dict[str, Path]:
    """Merge ``<sweep_dir>/*/results.csv`` into ``<sweep_dir>``; returns the files written."""
    from .config import to_params

    sweep_dir = Path(sweep_dir)
    by_task: dict[str, tuple[TaskSpec, list[dict[str, Any]]]] = {}
    job_of: dict[str, Path] = {}
    for csv_path in sorted(sweep_dir.glob("*/results.csv")):
        job_dir = csv_path.parent
        task = _job_task(job_dir)
        if task is None or task.kind != "sweep":
            continue
        rows = read_table(csv_path)
        for r in rows:
            r["job"] = job_dir.name
            job_of[r["key"]] = job_dir
        entry = by_task.setdefault(task.name, (task, []))
        entry[1].extend(rows)
    if not by_task:
        return {}
    files: dict[str, Path] = {}
    all_rows: list[dict[str, Any]] = []
    columns: list[str] = []
    for name, (task, rows) in by_task.items():
        uniq = {r["key"]: r for r in rows}  # the same point in two jobs counts once
        rows = sort_rows(list(uniq.values()))
        for i, r in enumerate(rows):
            r["index"] = i
        all_rows += rows
        columns += [c for c in columns_for(task) + ["job"] if c not in columns]
        if plot:
            png = "speed_vs_eps.png" if len(by_task) == 1 else f"speed_vs_eps_{name}.png"
            files[f"plot_{name}"] = plot_sweep(task, rows, sweep_dir / png)
    write_table(sweep_dir / "results.csv", all_rows, columns)
    files["results"] = sweep_dir / "results.csv"
    best = best_row(all_rows)
    if best is not None:
        job_dir = job_of[best["key"]]
        cfg = yaml.safe_load((job_dir / "config.yaml").read_text()) or {}
        design = yaml.safe_load((job_dir / "best_design.yaml").read_text()) or {}
        params = to_params({**cfg, "design": design})
        files.update(write_best(params, sweep_dir,
                                f"best point of the multirun sweep {sweep_dir}: task"
                                f" {best['task']}, eps={float(best['eps']):.6g},"
                                f" speed={float(best['speed']):.6g} m/s (job {best['job']})"))
    return files


class CollectSweep(Callback):
    """``on_multirun_end``: :func:`collect` the sweep folder of the multirun."""

    def __init__(self, plot: bool = True) -> None:
        self.plot = plot

    def on_multirun_end(self, config: Any, **kwargs: Any) -> None:
        sweep_dir = Path(str(config.hydra.sweep.dir))
        try:
            files = collect(sweep_dir, plot=self.plot)
        except Exception as exc:  # noqa: BLE001 -- never turn a finished multirun into an error
            print(f"cbh_exu: could not collect the sweep in {sweep_dir}: {exc}", file=sys.stderr)
            return
        if files:
            n = len(read_table(files["results"]))
            print(f"cbh_exu: collected {n} points into {files['results']}")
