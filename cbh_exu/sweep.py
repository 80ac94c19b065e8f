"""Sweep runner: the points of an ε task in parallel, a resumable results store, plots, best design.

``run_sweep(task, base, eps, outdir)`` evaluates every point (one :func:`cbh_exu.simulate` each) on
a worker pool (:mod:`cbh_exu.studies.pool`: spawned processes that end with their parent) and
writes, into the output folder:

- ``results.db`` -- the results store (:mod:`cbh_exu.studies.store`, SQLite): one row per point,
  committed as soon as the point finishes (an interrupted sweep keeps every finished point; two
  sweeps into one folder store each point once);
- ``results.csv`` -- its export, rewritten atomically after points (at most once a second,
  :data:`EXPORT_EVERY_S`) and at the end, sorted by ε. Columns:
  ``task, index, eps``, ``xi`` (tasks with ξ couplings), every coupled parameter's value,
  ``success`` (1 ran to the end without falling and the beam did not yield, 0 fell or yielded,
  -1 failed: solver failure, non-finite state or an exception -- the report's -1), ``speed``
  [m/s] and the other metrics (gait and bending stress among them), ``reason``, ``wall_time``
  [s] and ``key``;
- ``speed_vs_eps.png`` -- speed versus ε, fallen and failed points marked (report Fig. 4.1-4.4);
- ``best_design.yaml`` -- the fastest successful point's ``design`` group, and the same file as
  ``conf/design/best.yaml`` so that a later run takes it with
  ``python -m cbh_exu --config-dir <run folder>/conf design=best``.

A folder belongs to one sweep config (:func:`study_config`: the task's ε map and the base
parameters); a point is keyed by the hash of its full parameter set (``key``). Re-running a sweep
into the same folder computes only the points not yet stored (more or other ε are fine); a folder
of another config is refused before anything is written (:class:`StoreError`). Ctrl-C cancels the
points not started, lets the running ones finish (a second Ctrl-C ends them at once), keeps the
table and returns 130; SIGTERM ends the running points at once and returns 143.

``run_optimize`` is the report's procedure (chapter 4): a sequence of tasks, each starting from the
previous best design. ``run_from_config`` / ``run_optimize_from_config`` are the CLI's entry points.
"""

from __future__ import annotations

import functools
import hashlib
import logging
import math
import os
import re
import signal
import sys
import tempfile
import time
from collections.abc import Callable, Mapping, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, wait
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from .config import CONF_DIR
from .params import HopperParams
from .simulation import simulate
from .studies import pool as pools
from .studies.evaluate import evaluate as _evaluate
from .studies.evaluate import one_line
from .studies.plots import (
    OPTIMIZE_BASE_LABEL,
    best_row,
    edge_of_range,
    eps_text,
    plot_on,
    plot_optimize,
    plot_sweep,
)
from .studies.store import (
    ResultsStore,
    StoreError,
    config_hash,
    default_sort_key,
    format_value,
    read_csv,
    write_csv,
)
from .tasks import (
    TaskError,
    TaskSpec,
    check_applicable,
    coupled_point,
    element_length,
    eps_values,
    follow_range,
    get_value,
    range_warning,
    task_from_dict,
)

__all__ = [
    "METRIC_COLUMNS",
    "StoreError",
    "SweepInterrupted",
    "SweepResult",
    "best_row",
    "edge_of_range",
    "load_task",
    "params_key",
    "plot_on",
    "plot_sweep",
    "run_from_config",
    "run_optimize",
    "run_optimize_from_config",
    "run_sweep",
    "study_config",
]

log = logging.getLogger(__name__)

#: metrics recorded for every point (cbh_exu.metrics), after success and speed
METRIC_COLUMNS = ["ok", "fallen", "t_fall", "distance", "hop_height_mean", "hop_height_max",
                  "hop_frequency", "duty_factor", "omega_error_rms", "omega_error_max",
                  "motor_power_mean", "cost_of_transport", "total_mass", "steps",
                  "newton_iterations", "sim_wall_time", "gait", "hop_1to1", "lifts_per_turn",
                  "lift_height_median", "slide_share", "flight_share", "max_bending_stress",
                  "stress_ratio", "yielded"]
#: columns of a robust=K sweep (cbh_exu.studies.robustness.SUMMARY_KEYS)
ROBUST_COLUMNS = ("speed_median", "speed_min", "speed_max", "hop_fraction", "success_fraction",
                  "n_starts")
#: [s] results.csv is rewritten from the store after a point at most this often (and at the
#: end, also of an interrupted sweep); the store itself commits every point at once. Measured:
#: an export of 100 rows takes ~12 ms, of 1000 rows ~0.1 s (bench/RESULTS.md).
EXPORT_EVERY_S = 1.0
#: columns that differ between two runs of the same point (left out of determinism checks)
TIMING_COLUMNS = ("wall_time", "sim_wall_time")
_KEY = re.compile(r"[0-9a-f]{20}")


class SweepInterrupted(KeyboardInterrupt):
    """Ctrl-C (``signum`` SIGINT) or SIGTERM during a sweep; the finished points are stored."""

    def __init__(self, signum: int = signal.SIGINT) -> None:
        super().__init__(signum)
        self.signum = int(signum)

    @property
    def exit_code(self) -> int:
        """128 + the signal number, as a shell reports a process ended by that signal."""
        return 128 + self.signum


# ------------------------------------------------------------------------------------------------
# points


def params_key(p: HopperParams) -> str:
    """A stable hash of the full parameter set (the resume key of a point)."""
    return config_hash(p.to_dict())


def _task_map(task: TaskSpec) -> dict[str, Any]:
    """The part of a task that makes a point's design from ε (not its default range or text)."""
    d = task.to_dict()
    return {k: d[k] for k in ("name", "mode", "couplings", "xi_couplings", "parameter")}


def study_config(task: TaskSpec, base: HopperParams) -> dict[str, Any]:
    """What a sweep folder belongs to: the task's ε → design map and the base parameters.

    Not the ε values, ``n`` or ``workers`` (a resume may add points or run them elsewhere), nor
    the folder's path.
    """
    return {"kind": "sweep", "task": _task_map(task), "base": base.to_dict()}


@dataclass
class SweepPoint:
    index: int
    eps: float
    params: HopperParams | None  # None when the design cannot be built (failed point)
    info: dict[str, float]
    key: str
    error: str = ""


def plan_points(task: TaskSpec, base: HopperParams, eps: Sequence[float]) -> list[SweepPoint]:
    """The design of every point; a point whose design cannot be made becomes a failed point."""
    check_applicable(task, base)
    l0 = element_length(base) if task.xi_couplings else None
    out = []
    for i, e in enumerate(eps):
        try:
            p, info = coupled_point(task, base, float(e), l_elem0=l0)
            out.append(SweepPoint(i, float(e), p, info, params_key(p)))
        except (TaskError, ValueError) as exc:
            key = hashlib.sha256(f"{task.name}|{e!r}|{params_key(base)}".encode()).hexdigest()[:20]
            out.append(SweepPoint(i, float(e), None, {}, key, str(exc)))
    return out


def row_hash(task: TaskSpec, base: HopperParams, pt: SweepPoint,
             robust: int | None = None) -> str:
    """The hash of the config that produces a point's row: its resolved parameters (the sim
    settings among them), the task and, for ``robust`` = K, the number of rotor phases."""
    made_of = ({"params": pt.params.to_dict()} if pt.params is not None
               else {"base": base.to_dict(), "eps": pt.eps})
    one = config_hash({"task": _task_map(task), **made_of})
    return one if robust is None else config_hash({"row": one, "robust": robust})


def _legacy_checks(task: TaskSpec, base: HopperParams, robust: int | None = None
                   ) -> tuple[Callable[[Mapping[str, str]], str | None],
                              Callable[[Mapping[str, str]], str]]:
    """Checks of the rows of a results.csv written before the store (see ResultsStore)."""
    cache: dict[float, SweepPoint] = {}

    def point(eps: float) -> SweepPoint:
        if eps not in cache:
            cache[eps] = plan_points(task, base, [eps])[0]
        return cache[eps]

    def check(row: Mapping[str, str]) -> str | None:
        key = row.get("key", "")
        if not _KEY.fullmatch(key):
            return f"its key {key!r} is cut or missing"
        if row.get("success") not in ("-1", "0", "1"):
            return f"success {row.get('success')!r} is not -1, 0 or 1"
        try:
            eps = float(row.get("eps", ""))
        except ValueError:
            return f"eps {row.get('eps')!r} is not a number"
        if row.get("task") != task.name:
            raise StoreError(f"a row of task {row.get('task')!r} where this sweep is task"
                             f" {task.name!r}; use a new hydra.run.dir, or delete the file to"
                             " start over")
        if point(eps).key != key:
            raise StoreError(f"the row for eps={eps:.6g} was computed with another config (its"
                             " key is not this sweep's point); use a new hydra.run.dir, or delete"
                             " the file to start over")
        return None

    return check, lambda row: row_hash(task, base, point(float(row["eps"])), robust)


_one_line = one_line  # kept for callers of the old name


def evaluate(p: HopperParams) -> dict[str, Any]:
    """:func:`cbh_exu.studies.evaluate.evaluate` with this module's ``simulate`` (looked up at
    call time, so a test may replace ``sweep.simulate``)."""
    return _evaluate(p, simulate)


def _success_code(m: Mapping[str, Any]) -> int:
    if not m.get("ok", False):
        return -1
    return 1 if m.get("success", False) else 0


# ------------------------------------------------------------------------------------------------
# results table


_fmt = format_value  # kept for callers of the old name


def columns_for(task: TaskSpec) -> list[str]:
    cols = ["task", "index", "eps"]
    if task.xi_couplings:
        cols.append("xi")
    cols += task.coupled + ["success", "speed"] + METRIC_COLUMNS + ["reason", "wall_time", "key"]
    return cols


def read_table(path: Path) -> list[dict[str, str]]:
    """Rows of a results table this package wrote (StoreError naming a damaged file)."""
    return read_csv(path)


def write_table(path: Path, rows: Sequence[Mapping[str, Any]], columns: Sequence[str]) -> None:
    """Write all rows atomically (temp file + rename)."""
    write_csv(path, rows, columns)


def _write_text(path: Path, text: str) -> None:
    """A text file written atomically (another writer of the same folder sees old or new)."""
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    with os.fdopen(fd, "w", encoding="utf-8") as fh:
        fh.write(text)
    os.replace(tmp, path)


def _float(v: Any) -> float:
    try:
        return float(v)
    except (TypeError, ValueError):
        return math.nan


def sort_rows(rows: Sequence[Mapping[str, Any]]) -> list[Mapping[str, Any]]:
    return sorted(rows, key=default_sort_key)


def point_row(task: TaskSpec, pt: SweepPoint, m: Mapping[str, Any]) -> dict[str, str]:
    """The row of a finished point, as results.csv shows it."""
    row: dict[str, Any] = {"task": task.name, "index": pt.index, "eps": pt.eps}
    row.update(pt.info)
    row.update({k: m.get(k) for k in METRIC_COLUMNS})
    row.update({k: m[k] for k in ROBUST_COLUMNS if k in m})  # robust=K points
    row.update(success=_success_code(m), speed=m.get("speed", math.nan),
               reason=_one_line(m.get("reason", "")), wall_time=m.get("wall_time"), key=pt.key)
    return {k: format_value(v) for k, v in row.items()}


# ------------------------------------------------------------------------------------------------
# the sweep


@dataclass
class SweepResult:
    task: TaskSpec
    outdir: Path
    rows: list[dict[str, Any]]  # this sweep's points, sorted by eps (values as in results.csv)
    best: dict[str, Any] | None  # the fastest successful row
    best_params: HopperParams | None
    computed: int = 0  # points computed and stored by this call (the others were there)
    failed: int = 0
    wall_time: float = 0.0
    files: dict[str, Path] = field(default_factory=dict)

    @property
    def edge(self) -> str:
        """'lower'/'upper' when the best point is the first/last of 3 or more ε, else ''."""
        return edge_of_range(self.rows, self.best)


def _progress(total: int, initial: int, enabled: bool, desc: str):
    from tqdm.auto import tqdm

    return tqdm(total=total, initial=initial, desc=desc, unit="pt", disable=not enabled,
                dynamic_ncols=True, file=sys.stderr)


def run_sweep(task: TaskSpec, base: HopperParams, eps: Sequence[float], outdir: str | Path, *,
              workers: int | None = None, progress: bool = True, plot: bool = True,
              config_text: str | None = None,
              evaluate_fn: Callable[[HopperParams], dict[str, Any]] | None = None,
              base_label: str = "base design", robust: int | None = None) -> SweepResult:
    """Evaluate the task's points (resuming stored ones) and write the outputs into ``outdir``.

    ``base_label`` says in the plot what ε = 1 is (task=optimize: the previous stage's best).
    ``robust`` = K scores every point by the median speed over K initial rotor phases
    (:func:`cbh_exu.studies.robustness.evaluate_robust`; its summary columns are added; a
    folder of another K is another config).

    Raises :class:`StoreError` (before anything is written) when ``outdir`` holds results of
    another config, :class:`SweepInterrupted` after Ctrl-C or SIGTERM (finished points stored).
    """
    t_start = time.perf_counter()
    outdir = Path(outdir)
    points = plan_points(task, base, eps)
    columns, config = columns_for(task), study_config(task, base)
    if robust is not None:
        from .studies.robustness import evaluate_robust

        if isinstance(robust, bool) or not isinstance(robust, int) or robust < 1:
            raise TaskError(f"robust must be an integer >= 1 (got {robust!r})")
        evaluate_fn = functools.partial(evaluate_robust, n_phases=robust, evaluate=evaluate_fn)
        columns = columns + list(ROBUST_COLUMNS)
        config = {**config, "robust": robust}
    check, hash_of = _legacy_checks(task, base, robust)
    with ResultsStore(outdir, config, columns, check_row=check,
                      row_hash=hash_of) as store:
        if config_text is not None:
            _write_text(outdir / "config.yaml", config_text)
        hashes = {pt.key: row_hash(task, base, pt, robust) for pt in points}
        done = store.finished(hashes)
        pending = [pt for pt in points if pt.key not in done]
        computed = 0
        fn = evaluate_fn or evaluate
        bar = _progress(len(points), len(points) - len(pending), progress, f"{task.name}")
        failures = sum(1 for r in done.values() if r.get("success") == "-1")
        bar.set_postfix(failed=failures, refresh=False)

        exported = [-math.inf]  # time.monotonic() of the last export

        def record(pt: SweepPoint, m: Mapping[str, Any] | None) -> None:
            """Store a finished point (None: another writer stored it meanwhile)."""
            nonlocal computed, failures
            if m is not None:
                row = point_row(task, pt, m)
                lost = row["reason"].startswith("worker error")
                if store.add(row, hashes[pt.key], final=not lost):
                    computed += 1
                    failures += row["success"] == "-1"
                if time.monotonic() - exported[0] >= EXPORT_EVERY_S:
                    store.export_csv()
                    exported[0] = time.monotonic()
            bar.update(1)
            bar.set_postfix(failed=failures, refresh=False)

        try:
            with pools.sigterm_as_interrupt():
                runnable = []
                for pt in pending:
                    if pt.params is None:
                        record(pt, {"ok": False, "reason": f"design error: {pt.error}",
                                    "speed": math.nan, "wall_time": 0.0})
                    else:
                        runnable.append(pt)
                n_workers = max(1, min(workers or os.cpu_count() or 1, len(runnable)))
                if n_workers <= 1 or len(runnable) <= 1:
                    try:
                        for pt in runnable:
                            record(pt, None if store.has(pt.key) else fn(pt.params))
                    except KeyboardInterrupt as exc:
                        raise SweepInterrupted(pools.interrupt_signal(exc)) from None
                else:
                    _run_parallel(runnable, fn, n_workers, record, store.has)
        finally:
            bar.close()
            store.export_csv()
        keys = {pt.key for pt in points}
        rows = [r for r in store.rows() if r["key"] in keys]
    by_key = {pt.key: pt for pt in points}
    best = best_row(rows)
    best_params = by_key[best["key"]].params if best else None
    res = SweepResult(task, outdir, rows, best, best_params, computed=computed,
                      failed=sum(1 for r in rows if r.get("success") == "-1"),
                      wall_time=time.perf_counter() - t_start)
    res.files["results"] = outdir / "results.csv"
    res.files["store"] = store.db_path
    if best_params is not None:
        res.files.update(write_best(best_params, outdir, f"best point of the {task.name} sweep:"
                                    f" {eps_text(task, _float(best['eps']))},"
                                    f" speed={_float(best['speed']):.6g} m/s"))
    if plot:
        res.files["plot"] = plot_sweep(task, rows, outdir / "speed_vs_eps.png",
                                       base_label=base_label)
    return res


def _run_parallel(points: list[SweepPoint], fn: Callable, n_workers: int,
                  record: Callable[[SweepPoint, Mapping[str, Any] | None], None],
                  stored: Callable[[str], bool]) -> None:
    """The points on the worker pool, at most ``n_workers`` submitted at a time.

    A point is submitted only when a worker is free and no other writer has stored it yet.
    Ctrl-C: let the running points finish (a second Ctrl-C ends them); SIGTERM: end them now.
    """
    pool = pools.get_pool(n_workers)
    queue = list(points)
    running: dict[Future, SweepPoint] = {}

    def fill() -> None:
        nonlocal pool
        while queue and len(running) < n_workers:
            pt = queue.pop(0)
            if stored(pt.key):
                record(pt, None)
                continue
            try:
                fut = pool.submit(fn, pt.params)
            except RuntimeError:  # a pool broken by a worker that died: start a new one
                pools.drop(pool)
                pool = pools.get_pool(n_workers, fresh=True)
                fut = pool.submit(fn, pt.params)
            running[fut] = pt

    try:
        fill()
        while running:
            finished, _ = wait(list(running), return_when=FIRST_COMPLETED)
            for fut in finished:
                pt = running.pop(fut)
                try:
                    m = fut.result()
                except Exception as exc:  # noqa: BLE001 -- e.g. a worker that died
                    m = {"ok": False, "speed": math.nan, "wall_time": math.nan,
                         "reason": f"worker error {type(exc).__name__}: {_one_line(exc)}"}
                record(pt, m)
            fill()
    except KeyboardInterrupt as exc:
        signum = pools.interrupt_signal(exc)
        if signum == signal.SIGINT and running:
            print(f"\ninterrupted: finishing {len(running)} running point(s), Ctrl-C again to"
                  " end them; finished points are kept in results.csv", file=sys.stderr)
            try:
                for fut, pt in list(running.items()):
                    try:
                        m = fut.result()
                    except Exception:  # noqa: BLE001 -- a point lost now is computed on resume
                        continue
                    record(pt, m)
            except KeyboardInterrupt as again:
                signum = pools.interrupt_signal(again)
                pools.drop(pool)
                pool.terminate()
                raise SweepInterrupted(signum) from None
        else:
            pools.drop(pool)
            pool.terminate()
        raise SweepInterrupted(signum) from None
    finally:
        pools.release(pool)


def write_best(p: HopperParams, outdir: Path, header: str) -> dict[str, Path]:
    """``best_design.yaml`` and ``conf/design/best.yaml`` (``-cd <outdir>/conf design=best``)."""
    from .config import group_to_yaml, write_design

    conf = outdir / "conf"
    how = f"run it with: python -m cbh_exu --config-dir {conf.resolve()} design=best"
    text = group_to_yaml(p, "design", f"{header}\n{how}")
    path = outdir / "best_design.yaml"
    _write_text(path, text)
    return {"best_design": path, "best_design_conf": write_design(p, conf, "best",
                                                                  f"{header}\n{how}")}


# ------------------------------------------------------------------------------------------------
# tasks from configs


def task_dirs() -> list[Path]:
    return [CONF_DIR / "task"]


def load_task(spec: Any) -> TaskSpec:
    """A task from a name (``conf/task/<name>.yaml``), a mapping or a DictConfig."""
    if isinstance(spec, str):
        for d in task_dirs():
            path = d / f"{spec}.yaml"
            if path.exists():
                return task_from_dict(yaml.safe_load(path.read_text()) or {})
        names = sorted({p.stem for d in task_dirs() if d.is_dir() for p in d.glob("*.yaml")})
        raise TaskError(f"unknown task '{spec}' (available: {', '.join(names)})")
    try:
        from omegaconf import DictConfig, OmegaConf

        if isinstance(spec, DictConfig):
            spec = OmegaConf.to_container(spec, resolve=True)
    except ImportError:  # pragma: no cover
        pass
    return task_from_dict(spec, extra_ok=("stages", "rounds", "accept"))


def _to_plain(value: Any) -> Any:
    from omegaconf import OmegaConf

    if OmegaConf.is_config(value):
        return OmegaConf.to_container(value, resolve=True)
    return value


def _cfg_get(cfg: Any, key: str, default: Any = None) -> Any:
    try:
        return _to_plain(cfg.get(key, default))
    except AttributeError:
        return default


def _workers(cfg: Any) -> int | None:
    w = _cfg_get(cfg, "workers")
    if w is None:
        return None
    if isinstance(w, bool) or not isinstance(w, int) or w < 1:
        raise TaskError(f"workers must be an integer >= 1 or null for all cores (got {w!r})")
    return w


def _config_text(cfg: Any) -> str | None:
    try:
        from omegaconf import OmegaConf

        return OmegaConf.to_yaml(cfg, resolve=True)
    except Exception:  # noqa: BLE001 -- a plain dict or an unresolvable interpolation
        return yaml.safe_dump(_to_plain(cfg), sort_keys=False)


def _progress_enabled() -> bool:
    return os.environ.get("CBH_PROGRESS", "1") != "0"


def run_from_config(cfg: Any, params: HopperParams, outdir: str | Path) -> int:
    """``task.kind == sweep``: the sweep of ``cfg.task`` over ``cfg.eps``/``cfg.n`` from ``params``.

    Returns 0 when the sweep ran (failed points are results, not errors), 130 after Ctrl-C, 143
    after SIGTERM (finished points are stored either way). Raises ValueError (one line) for a bad
    task, eps, n or workers, or an ``outdir`` that holds results of another config.
    """
    task = load_task(_cfg_get(cfg, "task"))
    if task.kind != "sweep":
        raise TaskError(f"task '{task.name}' has kind '{task.kind}', not sweep")
    eps = eps_values(task, _cfg_get(cfg, "eps"), _cfg_get(cfg, "n"))
    note = range_warning(task, eps)
    if note:
        print(f"warning: {note}", file=sys.stderr)
    try:
        res = run_sweep(task, params, eps, outdir, workers=_workers(cfg),
                        progress=_progress_enabled(), config_text=_config_text(cfg),
                        robust=_cfg_get(cfg, "robust"))
    except SweepInterrupted as exc:
        print(f"sweep interrupted; finished points are kept in {Path(outdir) / 'results.csv'}",
              file=sys.stderr)
        return exc.exit_code
    print(summary_line(res))
    return 0


def _edge_note(res: SweepResult) -> str:
    edge = res.edge
    return (f" (at the {edge} edge of the range: the optimum may lie beyond it, widen or move"
            " the range)" if edge else "")


def summary_line(res: SweepResult) -> str:
    b = res.best
    best = (f"best {eps_text(res.task, _float(b['eps']))} speed={_float(b['speed']):.4g} m/s"
            f"{_edge_note(res)}" if b else "no successful point")
    return (f"{res.task.name}: {len(res.rows)} points ({res.computed} computed, {res.failed}"
            f" failed) in {res.wall_time:.1f} s; {best}; results in {res.outdir}")


# ------------------------------------------------------------------------------------------------
# the report's procedure


DEFAULT_STAGES = ("frequency", "stiffness", "size", "shape")
SUMMARY_PARAMS = ("design.depth", "design.height", "design.thickness", "design.width",
                  "design.omega", "design.offset_angle")


@dataclass
class Stage:
    task: TaskSpec
    eps: np.ndarray | None  # None: the task's default range (following the design for values)


def parse_stages(spec: Any) -> tuple[list[Stage], int, str]:
    """Stages, rounds and the acceptance rule of an optimize task config."""
    spec = _to_plain(spec) or {}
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
                            f" n_points: ..., eps: [...]}} (got {s!r})")
        extra = sorted(set(s) - {"task", "eps_range", "n_points", "eps"})
        if extra:
            raise TaskError(f"optimize: unknown stage key(s) {', '.join(extra)}")
        base = load_task(s["task"]) if isinstance(s["task"], str) else load_task(s["task"])
        t = base.with_range(s.get("eps_range"), s.get("n_points"))
        stages.append(Stage(t, eps_values(t, s["eps"]) if s.get("eps") is not None else None))
    if any(st.task.kind != "sweep" for st in stages):
        raise TaskError("optimize: every stage must be a sweep task")
    return stages, rounds, accept


def optimize_config(base: HopperParams, stages: Sequence[Stage], rounds: int, accept: str,
                    n: int | None) -> dict[str, Any]:
    """What a task=optimize folder belongs to: the base design and everything that picks points."""
    return {"kind": "optimize", "base": base.to_dict(), "rounds": rounds, "accept": accept,
            "n": n, "stages": [{**st.task.to_dict(), "description": None,
                                "eps": None if st.eps is None else [float(e) for e in st.eps]}
                               for st in stages]}


@dataclass
class OptimizeResult:
    initial: HopperParams
    final: HopperParams
    initial_speed: float
    final_speed: float
    stages: list[dict[str, Any]]
    sweeps: list[SweepResult]
    outdir: Path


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
    config = optimize_config(base, stages, rounds, accept, n)
    if robust is not None:
        config = {**config, "robust": robust}
    with ResultsStore(outdir, config, csv_name=None):
        if config_text is not None:
            _write_text(outdir / "config.yaml", config_text)
        return _run_stages(base, stages, outdir, rounds, accept, n, workers, progress, robust)


def _run_stages(base: HopperParams, stages: Sequence[Stage], outdir: Path, rounds: int,
                accept: str, n: int | None, workers: int | None,
                progress: bool, robust: int | None = None) -> OptimizeResult:
    init_sweep = run_sweep(_identity_task(), base, [1.0], outdir / "00_initial", workers=1,
                           progress=False, plot=False, robust=robust)
    r0 = init_sweep.rows[0]
    current, speed = base, (_float(r0["speed"]) if r0["success"] == "1" else -math.inf)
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
            log_rows.append({"stage": k, "round": rnd, "task": task.name,
                             "eps": _float(b["eps"]) if b else math.nan,
                             "speed": _float(b["speed"]) if b else math.nan,
                             "success": b["success"] if b else "", "accepted": int(take),
                             "current_speed": speed, "failed": res.failed,
                             "points": len(res.rows)})
            log.info("%s", stage_line(k, total, res, take, speed))
    out = OptimizeResult(base, current, initial_speed, speed, log_rows, sweeps, outdir)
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
                f" m/s, {verdict}{_edge_note(res)}")
    return (f"optimize stage {k}/{total} {res.task.name}: {best}; {res.failed} failed of"
            f" {len(res.rows)}")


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


def run_optimize_from_config(cfg: Any, params: HopperParams, outdir: str | Path) -> int:
    """``task.kind == optimize``: the stages of ``cfg.task`` from ``params`` (``n`` = points).

    Returns 0, or 130/143 after Ctrl-C/SIGTERM (finished points are stored; a re-run resumes).
    """
    stages, rounds, accept = parse_stages(_cfg_get(cfg, "task"))
    n = _cfg_get(cfg, "n")
    if n is not None and (isinstance(n, bool) or not isinstance(n, int) or n < 2):
        raise TaskError(f"n must be an integer >= 2 for task=optimize (got {n!r})")
    if _cfg_get(cfg, "eps") is not None:
        raise TaskError("task=optimize takes no eps (set the stages' eps_range in"
                        " conf/task/optimize.yaml or task.stages=...)")
    try:
        res = run_optimize(params, stages, outdir, rounds=rounds, accept=accept, n=n,
                           workers=_workers(cfg), progress=_progress_enabled(),
                           config_text=_config_text(cfg), robust=_cfg_get(cfg, "robust"))
    except SweepInterrupted as exc:
        print(f"optimize interrupted; finished points are kept under {outdir}", file=sys.stderr)
        return exc.exit_code
    print(f"optimize: speed {res.initial_speed:.4g} -> {res.final_speed:.4g} m/s;"
          f" summary in {Path(outdir) / 'optimize_summary.csv'}")
    return 0
