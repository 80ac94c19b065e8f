"""A sweep: the points of an ε task on the pool, a resumable results store, plots, best design.

``run_sweep(task, base, eps, outdir)`` evaluates every point (:func:`cbh_exu.evaluate.evaluate`,
from one or ``robust`` = K starts; the points planned by :mod:`cbh_exu.studies.sweep_points`) with
the one pool (:func:`cbh_exu.studies.pool.map`) and writes, into the output folder:

- ``results.db`` -- the results store (:mod:`cbh_exu.studies.store`, SQLite): one row per point,
  committed as soon as the point finishes (an interrupted sweep keeps every finished point; two
  sweeps into one folder store each point once);
- ``results.csv`` -- its export, rewritten atomically after points (at most once a second,
  :data:`EXPORT_EVERY_S`) and at the end, sorted by ε; its columns are
  :func:`~cbh_exu.studies.sweep_points.columns_for`'s (every metric of
  :data:`cbh_exu.analysis.metrics.METRICS`);
- ``speed_vs_eps.png`` -- speed versus ε, fallen and failed points marked (report Fig. 4.1-4.4);
- ``best_design.yaml`` -- the fastest successful point's ``design`` group, and the same file as
  ``conf/design/best.yaml`` so that a later run takes it with
  ``python -m cbh_exu --config-dir <run folder>/conf design=best``.

A folder belongs to one sweep config (:func:`~cbh_exu.studies.sweep_points.study_config`: the
task's ε map and the base parameters, and K); a point is keyed by the hash of its full parameter
set. Re-running a sweep into the same folder computes only the points not yet stored (more or
other ε are fine); a folder of another config is refused before anything is written
(:class:`~cbh_exu.studies.store.StoreError`). Ctrl-C lets the running points finish and keeps
every finished one (a second Ctrl-C ends them at once), SIGTERM/SIGHUP end them at once; either
raises :class:`~cbh_exu.studies.pool.Interrupted` after the table is written. A point whose
worker died twice is left unstored (:attr:`SweepResult.lost`): the resume computes it.
"""

from __future__ import annotations

import functools
import logging
import math
import time
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..evaluate import Evaluation, evaluate, failed_metrics
from ..files import atomic_write
from ..params import HopperParams
from ..params.design_files import group_to_yaml, write_design
from . import pool
from .plots import best_row, edge_of_range, eps_text, plot_sweep
from .store import ResultsStore, read_csv, read_store, write_csv
from .sweep_points import (
    SweepPoint,
    columns_for,
    plan_points,
    point_row,
    row_hash,
    study_config,
)
from .task_spec import TaskError, TaskSpec

__all__ = ["EXPORT_EVERY_S", "SweepResult", "edge_note", "read_store_rows", "read_table",
           "run_sweep", "summary_line", "sweep_study", "write_best", "write_table"]

log = logging.getLogger(__name__)

#: [s] results.csv is rewritten from the store after a point at most this often (and at the
#: end, also of an interrupted sweep); the store itself commits every point at once. An export
#: is cheap next to a point but grows with the rows (bench/RESULTS.md, section "results store,
#: processes, signals (issue 12)", "Store cost").
EXPORT_EVERY_S = 1.0

#: an evaluation of one design (default :func:`cbh_exu.evaluate.evaluate` with the sweep's K)
EvaluateFn = Callable[[HopperParams], Evaluation]


def read_table(path: Path) -> list[dict[str, str]]:
    """Rows of a results table this package wrote (StoreError naming a damaged file)."""
    return read_csv(path)


def read_store_rows(folder: str | Path) -> list[dict[str, Any]]:
    """The typed rows of a sweep folder's store (none when it has no store)."""
    got = read_store(folder)
    return got[1] if got else []


def write_table(path: Path, rows: Sequence[Mapping[str, Any]], columns: Sequence[str]) -> Path:
    """Write all rows atomically (the one CSV writer: :func:`cbh_exu.studies.store.write_csv`)."""
    return write_csv(path, rows, columns)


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
    rows: list[dict[str, Any]]  # this sweep's points (typed), sorted by eps
    best: dict[str, Any] | None  # the fastest successful row
    best_params: HopperParams | None
    computed: int = 0  # points computed and stored by this call (the others were there)
    failed: int = 0
    lost: int = 0  # points whose worker died twice: not stored, computed on resume
    wall_time: float = 0.0
    designs: dict[str, HopperParams] = field(default_factory=dict)  # a row's key -> its design
    files: dict[str, Path] = field(default_factory=dict)

    @property
    def edge(self) -> str:
        """'lower'/'upper' when the best point is the first/last of 3 or more ε, else ''."""
        return edge_of_range(self.rows, self.best)


def sweep_study(task: TaskSpec, base: HopperParams, robust: int | None = None) -> dict[str, Any]:
    """What a sweep folder belongs to (its store's study config): the task's ε map, the base
    parameters and K (:func:`~cbh_exu.studies.sweep_points.study_config`)."""
    config = study_config(task, base)
    return config if robust is None else {**config, "robust": robust}


def _progress(total: int, initial: int, enabled: bool, desc: str) -> Any:
    """A tqdm bar on stderr (points of a sweep), disabled when ``enabled`` is false."""
    return pool.progress_bar(total=total, initial=initial, desc=desc, unit="pt",
                             disable=not enabled, dynamic_ncols=True)


def run_sweep(task: TaskSpec, base: HopperParams, eps: Sequence[float], outdir: str | Path, *,
              workers: int | None = None, progress: bool = True, plot: bool = True,
              config_text: str | None = None, evaluate_fn: EvaluateFn | None = None,
              base_label: str = "base design", robust: int | None = None) -> SweepResult:
    """Evaluate the task's points (resuming stored ones) and write the outputs into ``outdir``.

    ``base_label`` says in the plot what ε = 1 is (task=optimize: the previous stage's best).
    ``robust`` = K evaluates every point from K initial rotor phases (the one rule of
    :mod:`cbh_exu.evaluate`; a folder of another K is another config). ``evaluate_fn`` replaces
    the evaluation (picklable for ``workers`` > 1; tests stub the physics with it).

    Raises :class:`~cbh_exu.studies.store.StoreError` (before anything is written) when
    ``outdir`` holds results of another config, :class:`~cbh_exu.studies.pool.Interrupted` after
    Ctrl-C, SIGTERM or SIGHUP (finished points stored, ``results.csv`` written).
    """
    t_start = time.perf_counter()
    outdir = Path(outdir)
    if robust is not None and (isinstance(robust, bool) or not isinstance(robust, int)
                               or robust < 1):
        raise TaskError(f"robust must be an integer >= 1 (got {robust!r})")
    points = plan_points(task, base, eps)
    columns, config = columns_for(task), sweep_study(task, base, robust)
    fn = evaluate_fn or functools.partial(evaluate, robust=robust)
    with ResultsStore(outdir, config, columns) as store:
        if config_text is not None:
            atomic_write(outdir / "config.yaml", config_text)
        hashes = {pt.key: row_hash(task, base, pt, robust) for pt in points}
        done = store.finished(hashes)
        pending = [pt for pt in points if pt.key not in done]
        log.info("sweep %s: %d point(s) into %s, %d stored, %d to compute", task.name,
                 len(points), outdir, len(points) - len(pending), len(pending))
        bar = _progress(len(points), len(points) - len(pending), progress, f"{task.name}")
        count = {"computed": 0, "failed": sum(1 for r in done.values() if r.get("success") == -1),
                 "lost": 0}
        bar.set_postfix(failed=count["failed"], refresh=False)
        exported = [-math.inf]  # time.monotonic() of the last export

        def record(pt: SweepPoint, m: Mapping[str, Any] | None) -> None:
            """Store a finished point (None: another writer stored it meanwhile)."""
            if m is not None:
                row = point_row(task, pt, m)
                if store.add(row, hashes[pt.key]):
                    count["computed"] += 1
                    count["failed"] += row["success"] == -1
                log.debug("sweep %s: %s success %s speed %s m/s (%.3g s)%s", task.name,
                          eps_text(task, pt.eps), row["success"], row["speed"],
                          _float(row["wall_time"]), f"; {row['reason']}" if row["reason"] else "")
                if time.monotonic() - exported[0] >= EXPORT_EVERY_S:
                    store.export_csv()
                    exported[0] = time.monotonic()
            bar.update(1)
            bar.set_postfix(failed=count["failed"], refresh=False)

        def runnable() -> Iterator[SweepPoint]:
            """The points to compute, checked against the store when they are taken (another
            writer of the folder may have stored one meanwhile)."""
            for pt in pending:
                if pt.params is None:
                    record(pt, failed_metrics(f"design error: {pt.error}"))
                elif store.has(pt.key):
                    record(pt, None)
                else:
                    yield pt

        def finished(_i: int, pt: SweepPoint, ev: Evaluation | pool.Lost) -> None:
            if isinstance(ev, pool.Lost):
                count["lost"] += 1
                bar.update(1)
                return
            record(pt, ev.metrics)

        try:
            pool.map(_evaluate_point(fn), runnable(), workers=workers, ordered=False,
                     on_result=finished)
        except BaseException:
            bar.close()
            try:  # the table of what was stored; the store itself keeps every point
                store.export_csv()
            except OSError as exc:  # the disk that failed the sweep fails this too
                log.warning("results.csv not rewritten (%s); %s keeps every finished point",
                            exc, store.db_path)
            raise
        bar.close()
        store.export_csv()
        keys = {pt.key for pt in points}
        rows = [r for r in store.rows() if r["key"] in keys]
    by_key = {pt.key: pt for pt in points}
    best = best_row(rows)
    best_params = by_key[best["key"]].params if best else None
    res = SweepResult(task, outdir, rows, best, best_params, computed=count["computed"],
                      failed=sum(1 for r in rows if r.get("success") == -1), lost=count["lost"],
                      wall_time=time.perf_counter() - t_start,
                      designs={k: pt.params for k, pt in by_key.items() if pt.params is not None})
    res.files["results"] = outdir / "results.csv"
    res.files["store"] = store.db_path
    if best_params is not None:
        res.files.update(write_best(best_params, outdir, f"best point of the {task.name} sweep:"
                                    f" {eps_text(task, _float(best['eps']))},"
                                    f" speed={_float(best['speed']):.6g} m/s"))
    if plot:
        res.files["plot"] = plot_sweep(task, rows, outdir / "speed_vs_eps.png",
                                       base_label=base_label)
    log.debug("%s", summary_line(res))
    return res


@dataclass(frozen=True)
class _evaluate_point:  # noqa: N801 -- a picklable function of a sweep point
    """``fn(point.params)``: what the pool runs for a sweep point."""

    fn: EvaluateFn

    def __call__(self, pt: SweepPoint) -> Evaluation:
        return self.fn(pt.params)  # type: ignore[arg-type]


def write_best(p: HopperParams, outdir: Path, header: str) -> dict[str, Path]:
    """``best_design.yaml`` and ``conf/design/best.yaml`` (``-cd <outdir>/conf design=best``)."""
    conf = outdir / "conf"
    how = f"run it with: python -m cbh_exu --config-dir {conf.resolve()} design=best"
    path = atomic_write(outdir / "best_design.yaml",
                        group_to_yaml(p, "design", f"{header}\n{how}"))
    return {"best_design": path, "best_design_conf": write_design(p, conf, "best",
                                                                  f"{header}\n{how}")}


def edge_note(res: SweepResult) -> str:
    """`` (at the upper edge of the range: ...)`` when the best point is at an end, else ''."""
    edge = res.edge
    return (f" (at the {edge} edge of the range: the optimum may lie beyond it, widen or move"
            " the range)" if edge else "")


def summary_line(res: SweepResult) -> str:
    """The sweep's one-line result: points, failures, lost points, wall time, the best point,
    the folder."""
    b = res.best
    best = (f"best {eps_text(res.task, _float(b['eps']))} speed={_float(b['speed']):.4g} m/s"
            f"{edge_note(res)}" if b else "no successful point")
    lost = (f"; {res.lost} point(s) LOST with their workers (each crashed twice, not stored):"
            " the resume computes them" if res.lost else "")
    return (f"{res.task.name}: {len(res.rows)} points ({res.computed} computed, {res.failed}"
            f" failed) in {res.wall_time:.1f} s; {best}; results in {res.outdir}{lost}")
