"""Sweep runner: the points of an ε task in parallel, a resumable results table, plots, best design.

``run_sweep(task, base, eps)`` evaluates every point (one :func:`cbh_exu.simulate` each) on a
process pool (spawn start method: nothing is inherited, every worker imports the package anew) and
writes, into the output folder:

- ``results.csv`` -- one row per point, appended as soon as the point finishes (an interrupted sweep
  keeps every finished point), rewritten sorted by ε at the end. Columns: ``task, index, eps``,
  ``xi`` (tasks with ξ couplings), every coupled parameter's value, ``success`` (1 ran to the end
  without falling and the beam did not yield, 0 fell or yielded, -1 failed: solver failure,
  non-finite state or an exception -- the report's -1), ``speed`` [m/s] and the other metrics
  (bending stress and gait among them), ``reason``, ``wall_time`` [s] and ``key``;
- ``speed_vs_eps.png`` -- speed versus ε, fallen and failed points marked (report Fig. 4.1-4.4);
- ``best_design.yaml`` -- the fastest successful point's ``design`` group, and the same file as
  ``conf/design/best.yaml`` so that a later run takes it with
  ``python -m cbh_exu --config-dir <run folder>/conf design=best``.

A point is keyed by the hash of its full parameter set (``key``): re-running a sweep into the same
folder recomputes only the points not yet in ``results.csv``. Ctrl-C cancels the points not started,
lets the running ones finish (a second Ctrl-C ends them at once) and keeps the table.

``run_optimize`` is the report's procedure (chapter 4): a sequence of tasks, each starting from the
previous best design. ``run_from_config`` / ``run_optimize_from_config`` are the CLI's entry points.
"""

from __future__ import annotations

import atexit
import csv
import hashlib
import json
import math
import multiprocessing as mp
import os
import signal
import sys
import time
from collections.abc import Callable, Mapping, Sequence
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from .params import HopperParams
from .simulation import simulate
from .tasks import (
    TaskError,
    TaskSpec,
    check_applicable,
    coupled_point,
    element_length,
    eps_values,
    follow_range,
    get_value,
    task_from_dict,
)

__all__ = [
    "METRIC_COLUMNS",
    "SweepInterrupted",
    "SweepResult",
    "load_task",
    "params_key",
    "plot_sweep",
    "run_from_config",
    "run_optimize",
    "run_optimize_from_config",
    "run_sweep",
]

#: metrics recorded for every point (cbh_exu.metrics), after success and speed
METRIC_COLUMNS = ["ok", "fallen", "t_fall", "distance", "hop_height_mean", "hop_height_max",
                  "hop_frequency", "duty_factor", "omega_error_rms", "omega_error_max",
                  "motor_power_mean", "cost_of_transport", "total_mass", "steps",
                  "newton_iterations", "sim_wall_time", "max_bending_stress", "stress_ratio",
                  "yielded", "gait", "lift_height_median", "slide_share", "flight_share"]
#: columns that differ between two runs of the same point (left out of determinism checks)
TIMING_COLUMNS = ("wall_time", "sim_wall_time")
CONF_DIR = Path(__file__).resolve().parent.parent / "conf"


class SweepInterrupted(KeyboardInterrupt):
    """Ctrl-C during a sweep; the finished points are in results.csv."""


# ------------------------------------------------------------------------------------------------
# points


def params_key(p: HopperParams) -> str:
    """A stable hash of the full parameter set (the resume key of a point)."""
    text = json.dumps(p.to_dict(), sort_keys=True, default=repr)
    return hashlib.sha256(text.encode()).hexdigest()[:20]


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


def _one_line(text: str) -> str:
    lines = [s.strip() for s in str(text).strip().splitlines() if s.strip()]
    return lines[-1] if lines else ""


def evaluate(p: HopperParams) -> dict[str, Any]:
    """Simulate one point; never raises (an exception becomes a failed point with its reason)."""
    t0 = time.perf_counter()
    try:
        m = dict(simulate(p).metrics)
    except Exception as exc:  # noqa: BLE001 -- a failing point must not stop the sweep
        m = {"ok": False, "success": False, "speed": math.nan,
             "reason": f"exception {type(exc).__name__}: {_one_line(exc)}"}
    m["sim_wall_time"] = m.pop("wall_time", math.nan)
    m["wall_time"] = time.perf_counter() - t0
    return m


def _worker_init() -> None:
    # Ctrl-C goes to the whole process group: the parent decides, workers finish their point
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    import exudyn  # noqa: F401 -- pay the import (~1 s) once per worker, not per point


#: Worker pools kept for the next sweep of this process (task=optimize runs several sweeps; a
#: new pool would start every worker and import exudyn again, ~1 s each).
_POOLS: dict[int, ProcessPoolExecutor] = {}


def _pool(n_workers: int) -> ProcessPoolExecutor:
    ex = _POOLS.get(n_workers)
    if ex is None:
        ex = ProcessPoolExecutor(max_workers=n_workers, mp_context=mp.get_context("spawn"),
                                 initializer=_worker_init)
        _POOLS[n_workers] = ex
    return ex


def _drop_pool(n_workers: int, ex: ProcessPoolExecutor) -> None:
    if _POOLS.get(n_workers) is ex:
        del _POOLS[n_workers]


@atexit.register
def _shutdown_pools() -> None:
    for ex in list(_POOLS.values()):
        ex.shutdown(wait=True, cancel_futures=True)
    _POOLS.clear()


def _success_code(m: Mapping[str, Any]) -> int:
    if not m.get("ok", False):
        return -1
    return 1 if m.get("success", False) else 0


# ------------------------------------------------------------------------------------------------
# results table


def _fmt(v: Any) -> str:
    if v is None:
        return ""
    if isinstance(v, bool):
        return "1" if v else "0"
    if isinstance(v, float):
        return repr(v)
    if isinstance(v, np.floating):
        return repr(float(v))
    return str(v).replace("\n", " ")


def columns_for(task: TaskSpec) -> list[str]:
    cols = ["task", "index", "eps"]
    if task.xi_couplings:
        cols.append("xi")
    cols += task.coupled + ["success", "speed"] + METRIC_COLUMNS + ["reason", "wall_time", "key"]
    return cols


def read_table(path: Path) -> list[dict[str, str]]:
    """Rows of a results.csv (complete rows only: a line cut by an interruption is dropped)."""
    if not path.exists():
        return []
    with path.open(newline="") as fh:
        reader = csv.DictReader(fh)
        rows = [r for r in reader if r.get("key") and None not in r.values()
                and None not in r]
    return rows


def write_table(path: Path, rows: Sequence[Mapping[str, Any]], columns: Sequence[str]) -> None:
    """Write all rows atomically (temp file + rename)."""
    cols = list(columns) + sorted({k for r in rows for k in r} - set(columns))
    tmp = path.with_suffix(".csv.tmp")
    with tmp.open("w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=cols, restval="", extrasaction="ignore")
        w.writeheader()
        for r in rows:
            w.writerow({k: _fmt(v) for k, v in r.items()})
    os.replace(tmp, path)


def _float(v: Any) -> float:
    try:
        return float(v)
    except (TypeError, ValueError):
        return math.nan


def sort_rows(rows: Sequence[Mapping[str, Any]]) -> list[Mapping[str, Any]]:
    return sorted(rows, key=lambda r: (str(r.get("task", "")), _float(r.get("eps")),
                                       str(r.get("key", ""))))


# ------------------------------------------------------------------------------------------------
# the sweep


@dataclass
class SweepResult:
    task: TaskSpec
    outdir: Path
    rows: list[dict[str, Any]]  # this sweep's points, sorted by eps (values as in results.csv)
    best: dict[str, Any] | None  # the fastest successful row
    best_params: HopperParams | None
    computed: int = 0  # points computed in this call (the others were resumed)
    failed: int = 0
    wall_time: float = 0.0
    files: dict[str, Path] = field(default_factory=dict)


def _progress(total: int, initial: int, enabled: bool, desc: str):
    from tqdm.auto import tqdm

    return tqdm(total=total, initial=initial, desc=desc, unit="pt", disable=not enabled,
                dynamic_ncols=True, file=sys.stderr)


def run_sweep(task: TaskSpec, base: HopperParams, eps: Sequence[float], outdir: str | Path, *,
              workers: int | None = None, progress: bool = True, plot: bool = True,
              config_text: str | None = None,
              evaluate_fn: Callable[[HopperParams], dict[str, Any]] | None = None) -> SweepResult:
    """Evaluate the task's points (resuming finished ones) and write the outputs into ``outdir``."""
    t_start = time.perf_counter()
    outdir = Path(outdir)
    outdir.mkdir(parents=True, exist_ok=True)
    if config_text is not None:
        (outdir / "config.yaml").write_text(config_text)
    points = plan_points(task, base, eps)
    columns = columns_for(task)
    csv_path = outdir / "results.csv"
    old = read_table(csv_path)
    # a point lost with its worker process (not its own failure) is computed again
    old = [r for r in old if not r.get("reason", "").startswith("worker error")]
    done = {r["key"]: r for r in old}
    write_table(csv_path, old, columns)  # normalise header, drop a cut last line
    pending = [pt for pt in points if pt.key not in done]
    fn = evaluate_fn or evaluate
    n_workers = max(1, min(workers or os.cpu_count() or 1, len(pending)))
    failures = sum(1 for pt in points if pt.key in done and done[pt.key].get("success") == "-1")
    new_rows: dict[str, dict[str, Any]] = {}

    fh = csv_path.open("a", newline="")
    writer = csv.DictWriter(fh, fieldnames=read_columns(csv_path, columns), restval="",
                            extrasaction="ignore")

    def record(pt: SweepPoint, m: Mapping[str, Any]) -> None:
        nonlocal failures
        row: dict[str, Any] = {"task": task.name, "index": pt.index, "eps": pt.eps}
        row.update(pt.info)
        row.update({k: m.get(k) for k in METRIC_COLUMNS})
        row.update(success=_success_code(m), speed=m.get("speed", math.nan),
                   reason=_one_line(m.get("reason", "")), wall_time=m.get("wall_time"),
                   key=pt.key)
        failures += row["success"] == -1
        new_rows[pt.key] = {k: _fmt(v) for k, v in row.items()}
        writer.writerow(new_rows[pt.key])
        fh.flush()
        bar.update(1)
        bar.set_postfix(failed=failures, refresh=False)

    bar = _progress(len(points), len(points) - len(pending), progress, f"{task.name}")
    bar.set_postfix(failed=failures, refresh=False)
    try:
        runnable = []
        for pt in pending:
            if pt.params is None:
                record(pt, {"ok": False, "reason": f"design error: {pt.error}",
                            "speed": math.nan, "wall_time": 0.0})
            else:
                runnable.append(pt)
        if n_workers <= 1 or len(runnable) <= 1:
            try:
                for pt in runnable:
                    record(pt, fn(pt.params))
            except KeyboardInterrupt:
                raise SweepInterrupted() from None
        else:
            _run_parallel(runnable, fn, n_workers, record)
    finally:
        bar.close()
        fh.close()

    all_rows = read_table(csv_path)
    write_table(csv_path, sort_rows(all_rows), columns)
    keys = {pt.key for pt in points}
    rows = [r for r in sort_rows(read_table(csv_path)) if r["key"] in keys]
    by_key = {pt.key: pt for pt in points}
    best = best_row(rows)
    best_params = by_key[best["key"]].params if best else None
    res = SweepResult(task, outdir, rows, best, best_params, computed=len(new_rows),
                      failed=sum(1 for r in rows if r.get("success") == "-1"),
                      wall_time=time.perf_counter() - t_start)
    res.files["results"] = csv_path
    if best_params is not None:
        res.files.update(write_best(best_params, outdir, f"best point of the {task.name} sweep:"
                                    f" eps={_float(best['eps']):.6g},"
                                    f" speed={_float(best['speed']):.6g} m/s"))
    if plot:
        res.files["plot"] = plot_sweep(task, rows, outdir / "speed_vs_eps.png")
    return res


def read_columns(path: Path, default: Sequence[str]) -> list[str]:
    with path.open(newline="") as fh:
        header = next(csv.reader(fh), None)
    return list(header) if header else list(default)


def _run_parallel(points: list[SweepPoint], fn: Callable, n_workers: int,
                  record: Callable[[SweepPoint, Mapping[str, Any]], None]) -> None:
    ex = _pool(n_workers)
    try:
        futures = {ex.submit(fn, pt.params): pt for pt in points}
    except RuntimeError:  # a pool broken by a worker that died: start a new one
        _drop_pool(n_workers, ex)
        ex = _pool(n_workers)
        futures = {ex.submit(fn, pt.params): pt for pt in points}
    pending = set(futures)
    try:
        while pending:
            finished, pending = wait(pending, return_when=FIRST_COMPLETED)
            for fut in finished:
                pt = futures[fut]
                try:
                    m = fut.result()
                except Exception as exc:  # noqa: BLE001 -- e.g. a worker that died
                    m = {"ok": False, "speed": math.nan, "wall_time": math.nan,
                         "reason": f"worker error {type(exc).__name__}: {_one_line(exc)}"}
                record(pt, m)
    except KeyboardInterrupt:
        for fut in pending:
            fut.cancel()
        running = [f for f in pending if not f.cancelled()]
        print(f"\ninterrupted: finishing {len(running)} running point(s), Ctrl-C again to"
              " abort them; finished points are kept in results.csv", file=sys.stderr)
        try:
            for fut in running:
                try:
                    record(futures[fut], fut.result())
                except Exception:  # noqa: BLE001, S110
                    pass
        except KeyboardInterrupt:
            for proc in list(getattr(ex, "_processes", {}).values()):
                proc.terminate()
        _drop_pool(n_workers, ex)
        ex.shutdown(wait=False, cancel_futures=True)
        raise SweepInterrupted() from None


def best_row(rows: Sequence[Mapping[str, Any]]) -> dict[str, Any] | None:
    """The fastest row with success == 1 (None when no point succeeded)."""
    ok = [r for r in rows if str(r.get("success")) == "1" and math.isfinite(_float(r["speed"]))]
    return dict(max(ok, key=lambda r: _float(r["speed"]))) if ok else None


def write_best(p: HopperParams, outdir: Path, header: str) -> dict[str, Path]:
    """``best_design.yaml`` and ``conf/design/best.yaml`` (``-cd <outdir>/conf design=best``)."""
    from .config import group_to_yaml, write_design

    conf = outdir / "conf"
    how = f"run it with: python -m cbh_exu --config-dir {conf.resolve()} design=best"
    text = group_to_yaml(p, "design", f"{header}\n{how}")
    path = outdir / "best_design.yaml"
    path.write_text(text)
    return {"best_design": path, "best_design_conf": write_design(p, conf, "best",
                                                                  f"{header}\n{how}")}


# ------------------------------------------------------------------------------------------------
# plots


def _rows_xy(rows: Sequence[Mapping[str, Any]]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    eps = np.array([_float(r["eps"]) for r in rows])
    speed = np.array([_float(r["speed"]) for r in rows])
    succ = np.array([int(_float(r["success"])) if math.isfinite(_float(r["success"])) else -1
                     for r in rows])
    return eps, speed, succ


def plot_on(ax: Any, task: TaskSpec, rows: Sequence[Mapping[str, Any]], title: str = "") -> None:
    """Speed versus eps on ``ax``: successful points joined, fallen ones open, failed ones x."""
    eps, speed, succ = _rows_xy(rows)
    ok = succ == 1
    ax.plot(eps[ok], speed[ok], "o-", color="C0", label="success")
    if np.any(succ == 0):
        ax.plot(eps[succ == 0], np.nan_to_num(speed[succ == 0]), "o", mfc="none", color="C1",
                label="fell (speed up to the fall)")
    if np.any(succ == -1):
        y = np.where(np.isfinite(speed[succ == -1]), speed[succ == -1], 0.0)
        ax.plot(eps[succ == -1], y, "x", color="C3", ms=9, mew=2, label="failed (-1)")
    best = best_row(rows)
    if best:
        ax.plot([_float(best["eps"])], [_float(best["speed"])], "*", color="gold", ms=16,
                mec="k", label=f"best: eps={_float(best['eps']):.4g}")
    ax.axhline(0.0, color="0.7", lw=0.8)
    ax.set_xlabel(task.eps_label)
    ax.set_ylabel("speed [m/s]")
    ax.set_title(title or f"task {task.name}")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize="small")


def plot_sweep(task: TaskSpec, rows: Sequence[Mapping[str, Any]], path: str | Path) -> Path:
    from .outputs import figure

    fig = figure(figsize=(6.4, 4.2))
    plot_on(fig.subplots(), task, rows)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    return Path(path)


# ------------------------------------------------------------------------------------------------
# tasks from configs


def task_dirs() -> list[Path]:
    return [CONF_DIR / "task", Path(__file__).resolve().parent / "conf" / "task"]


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

    Returns 0 when the sweep ran (failed points are results, not errors), 130 after Ctrl-C.
    Raises ValueError (one line) for a bad task, eps, n or workers.
    """
    task = load_task(_cfg_get(cfg, "task"))
    if task.kind != "sweep":
        raise TaskError(f"task '{task.name}' has kind '{task.kind}', not sweep")
    eps = eps_values(task, _cfg_get(cfg, "eps"), _cfg_get(cfg, "n"))
    try:
        res = run_sweep(task, params, eps, outdir, workers=_workers(cfg),
                        progress=_progress_enabled(), config_text=_config_text(cfg))
    except SweepInterrupted:
        print(f"sweep interrupted; finished points are in {Path(outdir) / 'results.csv'}"
              " (run the same command again to resume)", file=sys.stderr)
        return 130
    print(summary_line(res))
    return 0


def summary_line(res: SweepResult) -> str:
    b = res.best
    best = (f"best eps={_float(b['eps']):.6g} speed={_float(b['speed']):.4g} m/s" if b
            else "no successful point")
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
                 config_text: str | None = None) -> OptimizeResult:
    """The report's procedure: each stage sweeps from the current design and takes its best point.

    Scale tasks sweep around the current design (ε = 1 is the current design); value tasks sweep
    their default range moved to the current value (``follow``). ``accept='improve'`` takes a
    stage's best successful point only when it is faster than the current design (the current
    design's speed comes from the initial run and the previous stages), ``'best'`` always takes it.
    ``n`` overrides every stage's number of points. Stage sweeps go to ``outdir/NN_<task>/``.
    """
    outdir = Path(outdir)
    outdir.mkdir(parents=True, exist_ok=True)
    if config_text is not None:
        (outdir / "config.yaml").write_text(config_text)
    init_sweep = run_sweep(_identity_task(), base, [1.0], outdir / "00_initial", workers=1,
                           progress=False, plot=False)
    r0 = init_sweep.rows[0]
    current, speed = base, (_float(r0["speed"]) if r0["success"] == "1" else -math.inf)
    initial_speed = _float(r0["speed"])
    log: list[dict[str, Any]] = [{"stage": 0, "round": 0, "task": "initial", "eps": 1.0,
                                  "speed": initial_speed, "success": r0["success"],
                                  "accepted": 1}]
    sweeps: list[SweepResult] = []
    k = 0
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
                            progress=progress)
            sweeps.append(res)
            b = res.best
            take = b is not None and (accept == "best" or _float(b["speed"]) > speed)
            if take:
                current, speed = res.best_params, _float(b["speed"])
            log.append({"stage": k, "round": rnd, "task": task.name,
                        "eps": _float(b["eps"]) if b else math.nan,
                        "speed": _float(b["speed"]) if b else math.nan,
                        "success": b["success"] if b else "", "accepted": int(take),
                        "current_speed": speed, "failed": res.failed, "points": len(res.rows)})
    out = OptimizeResult(base, current, initial_speed, speed, log, sweeps, outdir)
    write_optimize_outputs(out)
    return out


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


def plot_optimize(res: OptimizeResult, path: Path) -> Path:
    from .outputs import figure

    n = max(1, len(res.sweeps))
    cols = min(n, 4)
    nrows = math.ceil(n / cols)
    fig = figure(figsize=(4.2 * cols, 3.4 * nrows))
    axes = fig.subplots(nrows, cols, squeeze=False)
    for i, sw in enumerate(res.sweeps):
        st = res.stages[i + 1]
        plot_on(axes.flat[i], sw.task, sw.rows,
                f"{st['stage']}. {sw.task.name}" + ("" if st["accepted"] else " (kept)"))
    for ax in list(axes.flat)[n:]:
        ax.axis("off")
    fig.suptitle(f"optimize: speed {res.initial_speed:.4g} → {res.final_speed:.4g} m/s")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    return path


def run_optimize_from_config(cfg: Any, params: HopperParams, outdir: str | Path) -> int:
    """``task.kind == optimize``: the stages of ``cfg.task`` from ``params`` (``n`` = points)."""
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
                           config_text=_config_text(cfg))
    except SweepInterrupted:
        print(f"optimize interrupted; finished points are kept under {outdir} (run the same"
              " command into the same folder to resume)", file=sys.stderr)
        return 130
    print(f"optimize: speed {res.initial_speed:.4g} -> {res.final_speed:.4g} m/s;"
          f" summary in {Path(outdir) / 'optimize_summary.csv'}")
    return 0
