"""``task=compare_methods``: the report's procedure against CMA-ES, TPE and random search.

The question the report could not ask: for the same number of simulations, how good is its ε
procedure (``task=optimize``: the initial design, then frequency → stiffness → size → shape, 11
points each: 45 runs) against a sampler that moves all six parameters at once? Every method
starts from the composed design (Table 4.1): the procedure's first run, the samplers' trial 0.

- the procedure runs once (:func:`cbh_exu.studies.optimize.run_optimize`; deterministic) into
  ``report/``;
- each sampler of ``task.samplers`` runs one study of max(``task.budgets``) trials per seed of
  ``task.seeds`` (:func:`cbh_exu.studies.search.run_search` with the box and constraints of the
  search task ``task.search``, plus ``task.search_overrides``) into ``studies/<sampler>_seed<s>/``;
  a study's first B trials are the B-trial study, so one study gives every budget;
- a method's value at budget B is the best **feasible** speed [m/s] among its first B
  simulations (feasible as in :mod:`cbh_exu.studies.constraints`, the same rule for all; the
  procedure's runs in the order it made them, a stage's points in ε order).

Files: ``compare.csv`` (method, seed, budget, best_speed), ``compare_table.csv`` and
``compare_table.md`` (per method and budget: median, min and max over the seeds), ``compare.png``
(best feasible speed against the number of simulations: median and min–max band per sampler, the
procedure's curve), ``compare_summary.json``. Re-running into the same folder resumes every part.
"""

from __future__ import annotations

import json
import logging
import math
from collections.abc import Mapping, Sequence
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from ..files import atomic_write
from ..params import HopperParams
from ..params.models import model_of
from .constraints import Constraints, violation
from .optimize import Stage, run_optimize
from .search import SearchSettings, run_search, settings_from_task
from .store import write_csv
from .sweep_points import row_metrics

log = logging.getLogger(__name__)

TASK_KEYS = ("name", "kind", "samplers", "seeds", "budgets", "search", "search_overrides",
             "optimize", "n_points")
REPORT = "report procedure"


def best_so_far(speeds: Sequence[float], feasible: Sequence[bool]) -> np.ndarray:
    """Best feasible speed [m/s] after each simulation (NaN until the first feasible one)."""
    out, best = [], -math.inf
    for v, ok in zip(speeds, feasible, strict=True):
        if ok and math.isfinite(v):
            best = max(best, v)
        out.append(best if math.isfinite(best) else math.nan)
    return np.array(out)


def at_budget(curve: np.ndarray, budget: int) -> float:
    """The curve's value after ``budget`` simulations (its last value if it ran fewer)."""
    if len(curve) == 0:
        return math.nan
    return float(curve[min(budget, len(curve)) - 1])


#: a method's best feasible design: (speed [m/s], its metrics, its parameters) or None
Best = tuple[float, dict[str, Any], HopperParams] | None


def report_curve(base: HopperParams, outdir: Path, stages: Sequence[Stage], rounds: int,
                 accept: str, n_points: int | None, constraints: Constraints,
                 workers: int | None, progress: bool) -> tuple[np.ndarray, Best]:
    """Run (or resume) the report's procedure; best feasible speed after each of its runs
    (feasible by the same rule as the samplers' trials, on the same metrics), and its best
    feasible design."""
    from .sweep import read_store_rows

    res = run_optimize(base, stages, outdir, rounds=rounds, accept=accept, n=n_points,
                       workers=workers, progress=progress)
    rows = read_store_rows(outdir / "00_initial")
    points = [(r, base) for r in rows]
    for sw in res.sweeps:
        points += [(r, sw.designs.get(r["key"])) for r in sw.rows]
    ms = [row_metrics(r) for r, _ in points]
    ok = [violation(m, constraints) == 0 for m in ms]
    best: Best = None
    for m, good, (_, p) in zip(ms, ok, points, strict=True):
        v = float(m["speed"])
        if good and p is not None and math.isfinite(v) and (best is None or v > best[0]):
            best = (v, m, p)
    return best_so_far([float(m["speed"]) for m in ms], ok), best


def sampler_curve(base: HopperParams, s: SearchSettings, outdir: Path, workers: int | None,
                  progress: bool) -> tuple[np.ndarray, Best]:
    """Run (or resume) one study; best feasible speed after each trial (by trial number), and
    its best feasible design."""
    res = run_search(base, s, outdir, workers=workers, progress=progress, write_outputs=False)
    if res.interrupted:  # end the comparison as the study ended (the CLI reports it)
        from .pool import Interrupted

        raise Interrupted(res.interrupted)
    rows = sorted(res.rows, key=lambda r: r["number"])
    best: Best = None
    if res.best is not None and res.best_params is not None:
        best = (float(res.best["speed"]), dict(res.best), res.best_params)
    return best_so_far([float(r.get("speed", math.nan)) for r in rows],
                       [bool(r.get("feasible")) for r in rows]), best


def run_compare(base: HopperParams, outdir: str | Path, *, search: Mapping[str, Any],
                stages: Sequence[Stage], rounds: int = 1, accept: str = "improve",
                samplers: Sequence[str] = ("cmaes", "tpe", "random"),
                seeds: Sequence[int] = (0, 1, 2), budgets: Sequence[int] = (45, 100, 200),
                n_points: int | None = None, workers: int | None = None,
                progress: bool = True) -> dict[str, Any]:
    """The comparison of the module docstring; returns its summary (also written).

    ``search``: the search task's keys (box, constraints); ``stages``/``rounds``/``accept``: the
    report's procedure (:func:`cbh_exu.studies.optimize.parse_stages`).
    """
    outdir = Path(outdir)
    outdir.mkdir(parents=True, exist_ok=True)
    n_max = int(max(budgets))
    base_settings = replace(settings_from_task(dict(search), base), n_trials=n_max, plots=False,
                            worker=0, storage=None)
    curves: dict[str, list[np.ndarray]] = {}
    bests: list[tuple[str, Best]] = []
    curve, best = report_curve(base, outdir / "report", stages, rounds, accept, n_points,
                               base_settings.constraints, workers, progress)
    curves[REPORT] = [curve]
    bests.append((REPORT, best))
    for name in samplers:
        for seed in seeds:
            s = replace(base_settings, sampler=name, seed=int(seed))
            log.info("compare_methods: %s seed %s", name, seed)
            curve, best = sampler_curve(base, s, outdir / "studies" / f"{name}_seed{seed}",
                                        workers, progress)
            curves.setdefault(name, []).append(curve)
            bests.append((f"{name} seed {seed}", best))
    summary = write_compare(curves, list(budgets), list(seeds), outdir, model=model_of(base))
    found = [(m, b) for m, b in bests if b is not None]
    if found:  # the fastest feasible design of every method: the comparison's recommendation
        from .sweep import write_best

        method, (v, m, p) = max(found, key=lambda x: x[1][0])
        summary["best"] = {"method": method, "speed": v, "gait": m.get("gait"), "params": p,
                           "metrics": m}
        summary["files"] = write_best(p, outdir, f"the fastest feasible design of the"
                                                 f" comparison: {method}, speed {v:.6g} m/s")
    return summary


def write_compare(curves: Mapping[str, Sequence[np.ndarray]], budgets: Sequence[int],
                  seeds: Sequence[int], outdir: Path, model: str = "") -> dict[str, Any]:
    """compare.csv, compare_table.csv/.md, compare.png and compare_summary.json."""
    rows, table = [], []
    n_report = len(curves[REPORT][0])
    for method, cs in curves.items():
        for k, c in enumerate(cs):
            for b in budgets:
                rows.append({"method": method, "seed": "" if method == REPORT else seeds[k],
                             "budget": b, "best_speed": at_budget(c, b),
                             "simulations": min(b, len(c))})
        for b in budgets:
            v = np.array([at_budget(c, b) for c in cs])
            fin = v[np.isfinite(v)]
            table.append({"method": method, "budget": b, "runs": min(b, max(len(c) for c in cs)),
                          "median": float(np.median(fin)) if fin.size else math.nan,
                          "min": float(fin.min()) if fin.size else math.nan,
                          "max": float(fin.max()) if fin.size else math.nan,
                          "seeds": len(cs)})
    write_csv(outdir / "compare.csv", rows, ["method", "seed", "budget", "best_speed",
                                              "simulations"])
    write_csv(outdir / "compare_table.csv", table, ["method", "budget", "runs", "median", "min",
                                                     "max", "seeds"])
    md = markdown_table(table, budgets, n_report)
    atomic_write(outdir / "compare_table.md", md)
    plot_compare(curves, budgets, outdir / "compare.png", model=model)
    summary = {"budgets": list(budgets), "seeds": list(seeds), "report_runs": n_report,
               "table": table}
    atomic_write(outdir / "compare_summary.json", json.dumps(summary, indent=2))
    summary["markdown"] = md
    return summary


def markdown_table(table: Sequence[Mapping[str, Any]], budgets: Sequence[int],
                   n_report: int) -> str:
    """Best feasible speed [m/s] per method (rows) and budget (columns): median [min, max]."""
    head = "| method | " + " | ".join(f"{b} simulations" for b in budgets) + " |"
    lines = [head, "|---" * (len(budgets) + 1) + "|"]
    for method in dict.fromkeys(r["method"] for r in table):
        cells = []
        for b in budgets:
            r = next(x for x in table if x["method"] == method and x["budget"] == b)
            if method == REPORT:
                note = "" if b <= n_report else f" (ends at {n_report})"
                cells.append(f"{r['median']:.4g}{note}")
            else:
                cells.append(f"{r['median']:.4g} [{r['min']:.4g}, {r['max']:.4g}]")
        lines.append(f"| {method} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + ("\n\nbest feasible speed [m/s]; samplers: median [min, max] over"
                               " the seeds\n")


def plot_compare(curves: Mapping[str, Sequence[np.ndarray]], budgets: Sequence[int],
                 path: Path, model: str = "") -> Path:
    """Best feasible speed so far against the simulations; ``model``: the model the speeds
    belong to (:func:`cbh_exu.params.models.model_of`), named in the title."""
    from .plots import figure

    fig = figure(figsize=(7.0, 4.4))
    ax = fig.subplots()
    for k, (method, cs) in enumerate(curves.items()):
        n = max(len(c) for c in cs)
        x = np.arange(1, n + 1)
        if method == REPORT:
            ax.step(x, cs[0], where="post", color="k", lw=2, label=f"{REPORT} ({n} runs)")
            continue
        m = np.array([np.pad(c, (0, n - len(c)), mode="edge") for c in cs])
        color = f"C{k - 1}"
        with np.errstate(all="ignore"):
            ax.step(x, np.nanmedian(m, axis=0), where="post", color=color,
                    label=f"{method} (median of {len(cs)} seeds)")
            ax.fill_between(x, np.nanmin(m, axis=0), np.nanmax(m, axis=0), step="post",
                            color=color, alpha=0.2)
    for b in budgets:
        ax.axvline(b, color="0.7", ls=":", lw=1)
    ax.set_xlabel("number of simulations [-]")
    ax.set_ylabel("best feasible speed so far [m/s]")
    ax.set_title("report procedure vs samplers (band: min-max over seeds)"
                 + (f"\nspeeds in model={model}" if model else ""))
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize="small", loc="best")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    return path
