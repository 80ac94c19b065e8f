"""Hydra callbacks of a multirun: collect the jobs' sweeps into one table; one exit status.

:class:`CollectSweep` -- ``python -m cbh_exu -m task=size eps=0.8,0.9,1.0`` runs one job per ε
(through any launcher: the basic one, joblib, Ray, Slurm); every job writes a one-point sweep into
its own folder (``<sweep dir>/<job number>/results.db`` and its export ``results.csv``). At the end
of the multirun :func:`collect` merges them into ``<sweep dir>/results.csv`` (rows sorted by ε,
with a ``job`` column), ``speed_vs_eps.png`` and ``best_design.yaml`` / ``conf/design/best.yaml``
-- the same outputs as a sweep run in one process. Jobs of several tasks give one plot per task.
Jobs of one task whose configs differ in more than ε (``-m task=size eps=0.9 sim.t_end=2,3``) are
not mixed silently: every row carries the value of each differing key (a column named by the key,
``base.<key>`` where the key is already a column), the plot draws one line per config, and a note
names the keys.

:class:`JobExitStatus` -- the exit status of ``python -m cbh_exu -m ...`` is the largest exit
status of its jobs (0 ok, 2 a job's user error, 130 interrupted, ...), whatever the launcher:
each job writes its status into its own folder (``<job dir>/.exit_status``; jobs of the joblib,
Ray or Slurm launchers run in other processes, where the CLI's in-process list does not reach);
this callback removes old ones when the multirun starts and hands the new ones to
:mod:`cbh_exu.app.cli` when it ends.

:class:`RayTempDir` -- with ``hydra/launcher=ray_local`` the local Ray instance keeps its session
folders (``session_*``: logs, sockets) in a temporary folder of this multirun instead of
``/tmp/ray``, and the callback removes that folder, Ray shut down, when the multirun ends (or the
process exits): nothing is left behind. A folder the user chose (``+hydra.launcher.ray.init.
_temp_dir=...``, ``RAY_TMPDIR``) and a cluster's (``hydra.launcher.ray.init.address``) are left
alone.

All are enabled from the primary config (``conf/config.yaml`` → ``conf/hydra/callbacks/
collect.yaml``). They do nothing for single runs; :func:`collect` ignores jobs that are not sweeps.
"""

from __future__ import annotations

import atexit
import json
import logging
import os
import shutil
import tempfile
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

from ..studies.plots import best_row, plot_sweep
from ..studies.store import default_sort_key, format_value, read_csv, read_store, write_csv
from ..studies.sweep import write_best
from ..studies.sweep_points import columns_for, study_config
from ..studies.task_spec import TaskSpec, task_from_dict
from .console import say
from .exit_status import record_exit_codes
from .task_files import load_task

log = logging.getLogger(__name__)

try:  # hydra is a dependency of the CLI; the module still imports without it (for collect())
    from hydra.experimental.callback import Callback
except ImportError:  # pragma: no cover
    Callback = object  # type: ignore[assignment,misc]

__all__ = ["STATUS_FILE", "CollectSweep", "JobExitStatus", "RayTempDir", "collect",
           "job_exit_codes", "write_job_exit_code"]

#: file in a multirun job's folder with the job's exit status
STATUS_FILE = ".exit_status"


@dataclass
class _Job:
    folder: Path
    task: TaskSpec
    study: dict[str, Any]
    rows: list[dict[str, Any]]


def _job_config(job_dir: Path) -> dict[str, Any]:
    cfg_path = job_dir / "config.yaml"
    return (yaml.safe_load(cfg_path.read_text()) or {}) if cfg_path.exists() else {}


def _read_job(job_dir: Path) -> _Job | None:
    """A job folder's sweep (its store, or the results.csv of an older version), else None."""
    stored = read_store(job_dir)
    if stored is not None:
        study, rows = stored
        if study.get("kind") != "sweep":
            return None
        return _Job(job_dir, task_from_dict(study["task"]), study, rows)
    if not (job_dir / "results.csv").exists():
        return None
    from .config import to_params

    cfg = _job_config(job_dir)
    try:
        task = load_task(cfg.get("task"))
        params = to_params(cfg)
    except Exception:  # noqa: BLE001 -- a job of another kind
        return None
    if task.kind != "sweep":
        return None
    return _Job(job_dir, task, study_config(task, params), read_csv(job_dir / "results.csv"))


def _job_order(path: Path) -> tuple:
    return (0, int(path.name), "") if path.name.isdigit() else (1, 0, path.name)


def _flat(d: Any, prefix: str = "") -> dict[str, Any]:
    if isinstance(d, Mapping):
        out: dict[str, Any] = {}
        for k, v in d.items():
            out.update(_flat(v, f"{prefix}{k}."))
        return out
    return {prefix[:-1]: d}


def _job_keys(job: _Job) -> dict[str, Any]:
    """A job's config as dotted keys: ``design.depth``, ``sim.t_end``, ``task.couplings...``."""
    return {**_flat(job.study["base"]), **_flat({"task": job.study["task"]})}


def differing_keys(jobs: list[_Job]) -> list[str]:
    """The config keys whose values differ between the jobs (ε is not in the config)."""
    flats = [_job_keys(j) for j in jobs]
    keys = sorted({k for f in flats for k in f})
    return [k for k in keys
            if len({json.dumps(f.get(k), sort_keys=True, default=repr) for f in flats}) > 1]


def collect(sweep_dir: str | Path, *, plot: bool = True) -> dict[str, Path]:
    """Merge the job folders' sweeps of ``sweep_dir`` into it; returns the files written."""
    from .config import to_params

    sweep_dir = Path(sweep_dir)
    by_task: dict[str, list[_Job]] = {}
    for job_dir in sorted((d for d in sweep_dir.iterdir() if d.is_dir()), key=_job_order):
        job = _read_job(job_dir)
        if job is not None:
            by_task.setdefault(job.task.name, []).append(job)
    if not by_task:
        return {}
    files: dict[str, Path] = {}
    all_rows: list[dict[str, Any]] = []
    columns: list[str] = []
    job_of: dict[str, _Job] = {}
    notes: dict[str, str] = {}  # key of a row → the differing values of its job
    for name, jobs in by_task.items():
        task = jobs[0].task
        task_cols = columns_for(task)
        keys = differing_keys(jobs)
        named = {k: (f"base.{k}" if k in task_cols else k) for k in keys}
        uniq: dict[str, dict[str, Any]] = {}  # the same point in two jobs counts once
        for job in jobs:
            flat = _job_keys(job)
            for r in job.rows:
                r = dict(r, job=job.folder.name)
                for k, col in named.items():
                    v = flat.get(k)
                    r[col] = format_value(json.dumps(v) if isinstance(v, (list, dict)) else v)
                uniq[r["key"]] = r
                job_of[r["key"]] = job
                notes[r["key"]] = ", ".join(f"{col}={r[col]}" for col in named.values())
        series = list(named.values())
        rows = sorted(uniq.values(), key=lambda r, s=series: (
            default_sort_key(r)[:3], tuple(str(r.get(c, "")) for c in s), r["key"]))
        for i, r in enumerate(rows):
            r["index"] = i
        if keys:
            log.warning("the jobs of task %s differ in %s besides eps: every row of %s carries"
                        " its job's value (column%s %s) and the plot draws one line per config",
                        name, ", ".join(keys), sweep_dir / "results.csv",
                        "s" if len(keys) > 1 else "", ", ".join(series))
        all_rows += rows
        columns += [c for c in task_cols + ["job"] + series if c not in columns]
        if plot:
            png = "speed_vs_eps.png" if len(by_task) == 1 else f"speed_vs_eps_{name}.png"
            files[f"plot_{name}"] = plot_sweep(task, rows, sweep_dir / png, series=series)
    write_csv(sweep_dir / "results.csv", all_rows, columns)
    files["results"] = sweep_dir / "results.csv"
    best = best_row(all_rows)
    if best is not None:
        job = job_of[best["key"]]
        cfg = _job_config(job.folder)
        design = yaml.safe_load((job.folder / "best_design.yaml").read_text()) or {}
        params = to_params({**cfg, "design": design})
        extra = f", {notes[best['key']]}" if notes.get(best["key"]) else ""
        files.update(write_best(params, sweep_dir,
                                f"best point of the multirun sweep {sweep_dir}: task"
                                f" {best['task']}, eps={float(best['eps']):.6g},"
                                f" speed={float(best['speed']):.6g} m/s (job {best['job']}"
                                f"{extra})"))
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
            log.error("could not collect the sweep in %s: %s", sweep_dir, exc)
            return
        if files:
            n = len(read_csv(files["results"]))
            say(f"cbh_exu: collected {n} points into {files['results']}")


# ------------------------------------------------------------------------------------------------
# exit status of a multirun


def write_job_exit_code(job_dir: str | Path, code: int) -> None:
    """A multirun job's exit status into ``<job_dir>/.exit_status`` (any process, any host)."""
    Path(job_dir).mkdir(parents=True, exist_ok=True)
    (Path(job_dir) / STATUS_FILE).write_text(f"{int(code)}\n")


def job_exit_codes(sweep_dir: str | Path) -> dict[str, int]:
    """``{job folder: exit status}`` of the jobs under ``sweep_dir`` that reported one."""
    out = {}
    for f in sorted(Path(sweep_dir).rglob(STATUS_FILE)):
        try:
            out[str(f.parent)] = int(f.read_text().strip())
        except (OSError, ValueError):  # unreadable: count it as a failed job
            out[str(f.parent)] = 1
    return out


class JobExitStatus(Callback):
    """Removes old job statuses when a multirun starts, hands the new ones to the CLI at its end."""

    def on_multirun_start(self, config: Any, **kwargs: Any) -> None:
        for f in Path(str(config.hydra.sweep.dir)).rglob(STATUS_FILE):
            f.unlink(missing_ok=True)

    def on_multirun_end(self, config: Any, **kwargs: Any) -> None:
        sweep_dir = Path(str(config.hydra.sweep.dir))
        record_exit_codes(job_exit_codes(sweep_dir).values(), str(sweep_dir))


# ------------------------------------------------------------------------------------------------
# Ray's temporary files


class RayTempDir(Callback):
    """Ray's session folders in a temporary folder of the multirun, removed at its end (module
    docstring). The folder is short (``/tmp/cbh_ray_XXXX``): Ray's socket paths must stay
    below ~107 characters."""

    def __init__(self) -> None:
        self.made: str | None = None

    def on_multirun_start(self, config: Any, **kwargs: Any) -> None:
        from omegaconf import open_dict, read_write

        launcher = config.hydra.get("launcher") or {}
        if "hydra_ray_launcher" not in str(launcher.get("_target_", "")):
            return
        init = (launcher.get("ray") or {}).get("init") or {}
        if init.get("address") or init.get("_temp_dir") or os.environ.get("RAY_TMPDIR"):
            return  # a cluster's, or a folder the user chose: theirs
        self.made = tempfile.mkdtemp(prefix="cbh_ray_")
        atexit.register(self._clean)  # after Ray's own exit handler (registered later)
        with read_write(config), open_dict(config):
            config.hydra.launcher.ray.init._temp_dir = self.made

    def on_multirun_end(self, config: Any, **kwargs: Any) -> None:
        self._clean()

    def _clean(self) -> None:
        if self.made is None:
            return
        try:
            import ray

            if ray.is_initialized():
                ray.shutdown()  # the local instance's processes end before their folder goes
        except Exception as exc:  # noqa: BLE001 -- never fail a finished multirun on cleanup
            log.warning("could not shut Ray down: %s", exc)
        shutil.rmtree(self.made, ignore_errors=True)
        self.made = None
