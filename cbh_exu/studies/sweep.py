"""A sweep: the points of an ε task in parallel, a resumable results store, plots, best design.

``run_sweep(task, base, eps, outdir)`` evaluates every point (one :func:`cbh_exu.simulate` each,
the points planned by :mod:`cbh_exu.studies.sweep_points`) on a worker pool
(:mod:`cbh_exu.studies.pool`: spawned processes that end with their parent) and writes, into the
output folder:

- ``results.db`` -- the results store (:mod:`cbh_exu.studies.store`, SQLite): one row per point,
  committed as soon as the point finishes (an interrupted sweep keeps every finished point; two
  sweeps into one folder store each point once);
- ``results.csv`` -- its export, rewritten atomically after points (at most once a second,
  :data:`EXPORT_EVERY_S`) and at the end, sorted by ε; its columns are
  :func:`~cbh_exu.studies.sweep_points.columns_for`'s;
- ``speed_vs_eps.png`` -- speed versus ε, fallen and failed points marked (report Fig. 4.1-4.4);
- ``best_design.yaml`` -- the fastest successful point's ``design`` group, and the same file as
  ``conf/design/best.yaml`` so that a later run takes it with
  ``python -m cbh_exu --config-dir <run folder>/conf design=best``.

A folder belongs to one sweep config (:func:`~cbh_exu.studies.sweep_points.study_config`: the
task's ε map and the base parameters); a point is keyed by the hash of its full parameter set
(``key``). Re-running a sweep into the same folder computes only the points not yet stored (more
or other ε are fine); a folder of another config is refused before anything is written
(:class:`StoreError`). Ctrl-C cancels the points not started, lets the running ones finish (a
second Ctrl-C ends them at once), keeps the table and returns 130; SIGTERM ends the running
points at once and returns 143.

:func:`run_from_config` is the CLI's runner of ``kind: sweep`` (``cbh_exu.task_registry``);
the report's procedure over several sweeps is :mod:`cbh_exu.studies.optimize`. Progress goes to
the module's logger (and a tqdm bar on stderr); the CLI prints the final summary line.
"""

from __future__ import annotations

import functools
import logging
import math
import os
import signal
import sys
import tempfile
import time
from collections.abc import Callable, Mapping, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, wait
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..console import say
from ..params import HopperParams
from ..simulation import simulate
from . import pool as pools
from .common import cfg_value, config_text, progress_enabled, workers_of
from .evaluate import evaluate as _evaluate
from .evaluate import one_line
from .plots import best_row, edge_of_range, eps_text, plot_sweep
from .store import ResultsStore, StoreError, read_csv, write_csv
from .sweep_points import (
    ROBUST_COLUMNS,
    SweepPoint,
    columns_for,
    legacy_checks,
    plan_points,
    point_row,
    row_hash,
    study_config,
)
from .task_files import load_task
from .task_points import eps_values, range_warning
from .task_spec import TaskError, TaskSpec

__all__ = ["EXPORT_EVERY_S", "StoreError", "SweepInterrupted", "SweepResult", "edge_note",
           "evaluate", "read_table", "run_from_config", "run_sweep", "summary_line", "write_best",
           "write_table", "write_text"]

log = logging.getLogger(__name__)

#: [s] results.csv is rewritten from the store after a point at most this often (and at the
#: end, also of an interrupted sweep); the store itself commits every point at once. An export
#: is cheap next to a point but grows with the rows (bench/RESULTS.md, section "results store,
#: processes, signals (issue 12)", "Store cost").
EXPORT_EVERY_S = 1.0


class SweepInterrupted(KeyboardInterrupt):
    """Ctrl-C (``signum`` SIGINT) or SIGTERM during a sweep; the finished points are stored."""

    def __init__(self, signum: int = signal.SIGINT) -> None:
        super().__init__(signum)
        self.signum = int(signum)

    @property
    def exit_code(self) -> int:
        """128 + the signal number, as a shell reports a process ended by that signal."""
        return 128 + self.signum


def evaluate(p: HopperParams) -> dict[str, Any]:
    """:func:`cbh_exu.studies.evaluate.evaluate` with this module's ``simulate`` (looked up at
    call time, so a test may replace ``cbh_exu.studies.sweep.simulate``)."""
    return _evaluate(p, simulate)


def read_table(path: Path) -> list[dict[str, str]]:
    """Rows of a results table this package wrote (StoreError naming a damaged file)."""
    return read_csv(path)


def write_table(path: Path, rows: Sequence[Mapping[str, Any]], columns: Sequence[str]) -> None:
    """Write all rows atomically (temp file + rename)."""
    write_csv(path, rows, columns)


def write_text(path: Path, text: str) -> None:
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


@dataclass
class SweepResult:
    """What :func:`run_sweep` gives back: the sweep's rows, its best point and files."""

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


def _progress(total: int, initial: int, enabled: bool, desc: str) -> Any:
    """A tqdm bar on stderr (points of a sweep), disabled when ``enabled`` is false."""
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
        from .robustness import evaluate_robust

        if isinstance(robust, bool) or not isinstance(robust, int) or robust < 1:
            raise TaskError(f"robust must be an integer >= 1 (got {robust!r})")
        evaluate_fn = functools.partial(evaluate_robust, n_phases=robust, evaluate=evaluate_fn)
        columns = columns + list(ROBUST_COLUMNS)
        config = {**config, "robust": robust}
    check, hash_of = legacy_checks(task, base, robust)
    with ResultsStore(outdir, config, columns, check_row=check,
                      row_hash=hash_of) as store:
        if config_text is not None:
            write_text(outdir / "config.yaml", config_text)
        hashes = {pt.key: row_hash(task, base, pt, robust) for pt in points}
        done = store.finished(hashes)
        pending = [pt for pt in points if pt.key not in done]
        computed = 0
        fn = evaluate_fn or evaluate
        log.info("sweep %s: %d point(s) into %s, %d stored, %d to compute", task.name,
                 len(points), outdir, len(points) - len(pending), len(pending))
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
                log.debug("sweep %s: %s success %s speed %s m/s (%s s)%s", task.name,
                          eps_text(task, pt.eps), row["success"], row["speed"],
                          row["wall_time"], f"; {row['reason']}" if row["reason"] else "")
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
    log.debug("%s", summary_line(res))  # the CLI says it; task=optimize logs its stage_line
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
                         "reason": f"worker error {type(exc).__name__}: {one_line(exc)}"}
                record(pt, m)
            fill()
    except KeyboardInterrupt as exc:
        signum = pools.interrupt_signal(exc)
        if signum == signal.SIGINT and running:
            log.warning("interrupted: finishing %d running point(s), Ctrl-C again to end them;"
                        " finished points are kept in results.csv", len(running))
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
    from ..config import group_to_yaml, write_design

    conf = outdir / "conf"
    how = f"run it with: python -m cbh_exu --config-dir {conf.resolve()} design=best"
    text = group_to_yaml(p, "design", f"{header}\n{how}")
    path = outdir / "best_design.yaml"
    write_text(path, text)
    return {"best_design": path, "best_design_conf": write_design(p, conf, "best",
                                                                  f"{header}\n{how}")}


def run_from_config(cfg: Any, params: HopperParams, outdir: str | Path) -> int:
    """``task.kind == sweep``: the sweep of ``cfg.task`` over ``cfg.eps``/``cfg.n`` from ``params``.

    Returns 0 when the sweep ran (failed points are results, not errors), 130 after Ctrl-C, 143
    after SIGTERM (finished points are stored either way). Raises ValueError (one line) for a bad
    task, eps, n or workers, or an ``outdir`` that holds results of another config.
    """
    task = load_task(cfg_value(cfg, "task"))
    if task.kind != "sweep":
        raise TaskError(f"task '{task.name}' has kind '{task.kind}', not sweep")
    eps = eps_values(task, cfg_value(cfg, "eps"), cfg_value(cfg, "n"))
    note = range_warning(task, eps)
    if note:
        say(f"warning: {note}", error=True)
    try:
        res = run_sweep(task, params, eps, outdir, workers=workers_of(cfg),
                        progress=progress_enabled(), config_text=config_text(cfg),
                        robust=cfg_value(cfg, "robust"))
    except SweepInterrupted as exc:
        say(f"sweep interrupted; finished points are kept in {Path(outdir) / 'results.csv'}",
            error=True)
        return exc.exit_code
    say(summary_line(res))
    return 0


def edge_note(res: SweepResult) -> str:
    """`` (at the upper edge of the range: ...)`` when the best point is at an end, else ''."""
    edge = res.edge
    return (f" (at the {edge} edge of the range: the optimum may lie beyond it, widen or move"
            " the range)" if edge else "")


def summary_line(res: SweepResult) -> str:
    """The sweep's one-line result: points, failures, wall time, the best point, the folder."""
    b = res.best
    best = (f"best {eps_text(res.task, _float(b['eps']))} speed={_float(b['speed']):.4g} m/s"
            f"{edge_note(res)}" if b else "no successful point")
    return (f"{res.task.name}: {len(res.rows)} points ({res.computed} computed, {res.failed}"
            f" failed) in {res.wall_time:.1f} s; {best}; results in {res.outdir}")
