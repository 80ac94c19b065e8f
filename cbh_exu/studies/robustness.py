"""Robustness of a design's speed to its start: K initial rotor phases (and ω ± δ) of one design.

Near resonance the hopper has coexisting periodic motions (a 1:1 hop, a shuffle) and the initial
state decides which one a run ends in, so a single 10 s run reports a lucky or an unlucky number.
The starts differ only in ``head.initial_angle`` (the rotor's angle at t = 0 relative to the top
element: 2π·j/K for j = 0 … K−1, added to the design's own) and optionally in ``design.omega``
(ω + δ for each δ of ``omega_deltas`` [rad/s]); everything else is the design.

:func:`summarize` reduces the starts' metrics to ``speed_median``, ``speed_min``, ``speed_max``
[m/s], ``hop_fraction`` (share of starts whose gait is a 1:1 hop, see
:func:`cbh_exu.metrics.gait_metrics`) and ``success_fraction``. :func:`evaluate_robust` is the
per-point evaluation of a sweep, optimize or search with ``robust=K``: the metrics of the start
with the median speed (the lower one for even K), plus the summary.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from typing import Any

import numpy as np

from ..console import say
from ..params import HopperParams
from .evaluate import evaluate as evaluate_one

#: keys :func:`summarize` adds (units: m/s for speeds, shares in [0, 1])
SUMMARY_KEYS = ("speed_median", "speed_min", "speed_max", "hop_fraction", "success_fraction",
                "n_starts")


def phase_starts(p: HopperParams, n_phases: int,
                 omega_deltas: Sequence[float] = (0.0,)) -> list[HopperParams]:
    """The starts of ``p``: ``n_phases`` initial rotor phases 2π·j/K [rad] (added to
    ``head.initial_angle``) for each ω + δ [rad/s] of ``omega_deltas``."""
    if not isinstance(n_phases, int) or isinstance(n_phases, bool) or n_phases < 1:
        raise ValueError(f"the number of rotor phases must be an integer >= 1 (got {n_phases!r})")
    out = []
    for delta in omega_deltas:
        omega = p.design.omega + float(delta)
        if not omega > 0:
            raise ValueError(f"omega + delta must be > 0 rad/s (got {p.design.omega} + {delta})")
        for j in range(n_phases):
            phase = p.head.initial_angle + 2.0 * math.pi * j / n_phases
            out.append(p.replace(design={"omega": omega}, head={"initial_angle": phase}))
    return out


def summarize(metrics: Sequence[Mapping[str, Any]]) -> dict[str, Any]:
    """Median, min and max speed [m/s] over the starts that ran, and the hop and success shares
    (over all starts; a start that failed counts as neither). NaN speeds when none ran."""
    speeds = np.array([float(m.get("speed", math.nan)) for m in metrics], dtype=float)
    ran = np.isfinite(speeds) & np.array([bool(m.get("ok", False)) for m in metrics], dtype=bool)
    n = len(metrics)
    good = speeds[ran]
    return {
        "speed_median": float(np.median(good)) if good.size else math.nan,
        "speed_min": float(np.min(good)) if good.size else math.nan,
        "speed_max": float(np.max(good)) if good.size else math.nan,
        "hop_fraction": float(np.mean([bool(m.get("hop_1to1", False)) for m in metrics]))
        if n else math.nan,
        "success_fraction": float(np.mean([bool(m.get("success", False)) for m in metrics]))
        if n else math.nan,
        "n_starts": n,
    }


def median_index(metrics: Sequence[Mapping[str, Any]]) -> int | None:
    """Index of the start with the (lower) median finite speed, None when no start ran."""
    order = [i for i in np.argsort([float(m.get("speed", math.nan)) for m in metrics])
             if math.isfinite(float(metrics[i].get("speed", math.nan)))]
    return int(order[(len(order) - 1) // 2]) if order else None


def evaluate_robust(p: HopperParams, n_phases: int,
                    evaluate: Callable[[HopperParams], dict[str, Any]] | None = None,
                    omega_deltas: Sequence[float] = (0.0,)) -> dict[str, Any]:
    """Evaluate every start of ``p`` (serially) and return the median start's metrics with the
    summary: ``speed`` is then the median speed, ``success`` that of the median start and
    ``wall_time`` the sum over the starts [s]."""
    if evaluate is None:
        evaluate = evaluate_one
    runs = [evaluate(q) for q in phase_starts(p, n_phases, omega_deltas)]
    summary = summarize(runs)
    i = median_index(runs)
    out = dict(runs[i]) if i is not None else dict(runs[0])
    out.update(summary)
    out["speed"] = summary["speed_median"]
    out["wall_time"] = float(sum(float(r.get("wall_time", 0.0) or 0.0) for r in runs))
    if i is None:
        out["success"] = False
    return out


# ------------------------------------------------------------------------------------------------
# task=robustness: one design from K starts

#: columns of robustness.csv (a row per start)
CSV_COLUMNS = ("start", "initial_angle", "omega", "success", "speed", "gait", "hop_1to1",
               "lifts_per_turn", "lift_height_median", "hop_height_max", "slide_share", "reason")


def run_starts(p: HopperParams, n_phases: int, omega_deltas: Sequence[float] = (0.0,),
               workers: int | None = None) -> list[dict[str, Any]]:
    """Every start of ``p`` in parallel (spawned workers, as the sweeps): a row per start."""
    import os

    from . import pool as pools

    starts = phase_starts(p, n_phases, omega_deltas)
    n_workers = max(1, min(workers or os.cpu_count() or 1, len(starts)))
    if n_workers == 1:
        results = [evaluate_one(q) for q in starts]
    else:
        results = pools.map_in_workers(evaluate_one, [(q,) for q in starts], n_workers)
    rows = []
    for j, (q, m) in enumerate(zip(starts, results, strict=True)):
        rows.append({**m, "start": j, "initial_angle": q.head.initial_angle,
                     "omega": q.design.omega})
    return rows


def plot_starts(rows: Sequence[Mapping[str, Any]], summary: Mapping[str, Any], title: str,
                path: Any) -> Any:
    """Speed [m/s] of every start over its initial rotor phase, one marker per gait."""
    from ..outputs import figure

    fig = figure(figsize=(7, 4))
    ax = fig.subplots()
    markers = {"hop_1to1": ("o", "1:1 hop"), "hop_other": ("s", "other hop"),
               "shuffle": ("x", "shuffle"), "undefined": ("^", "failed / undefined")}
    for omega in sorted({float(r["omega"]) for r in rows}):
        sel = [r for r in rows if float(r["omega"]) == omega]
        for gait, (mk, label) in markers.items():
            pts = [r for r in sel if r.get("gait", "undefined") == gait]
            if pts:
                ax.plot([float(r["initial_angle"]) for r in pts],
                        [float(r["speed"]) for r in pts], mk, ms=7,
                        label=f"{label}, ω = {omega:.4g} rad/s")
    ax.axhline(summary["speed_median"], color="k", lw=1, ls="--",
               label=f"median {summary['speed_median']:.4g} m/s")
    ax.set_xlabel("initial rotor phase head.initial_angle [rad]")
    ax.set_ylabel("forward speed [m/s]")
    ax.set_title(f"{title}\nhop fraction {summary['hop_fraction']:.2f} of {summary['n_starts']}"
                 " starts", fontsize=9)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    return path


def design_title(p: HopperParams) -> str:
    """A one-line name of the design for plot titles."""
    d = p.design
    return (f"{d.shape} depth {d.depth:.4g} m, height {d.height:.4g} m, t {d.thickness:.3g} m,"
            f" w {d.width:.3g} m, ω {d.omega:.4g} rad/s; {p.beam.kind} N = {p.beam.n_elements}")


def run_from_config(cfg: Any, params: HopperParams, outdir: Any) -> int:
    """``task.kind == robustness``: ``robustness.csv``, ``robustness.png``, ``metrics.json``."""
    import csv
    import logging
    from pathlib import Path

    from ..outputs import write_metrics

    task = cfg.task
    n_phases = task.get("n_phases", 8)
    deltas = list(task.get("omega_deltas", None) or [0.0])
    if not isinstance(n_phases, int) or isinstance(n_phases, bool) or n_phases < 1:
        raise ValueError(f"task.n_phases must be an integer >= 1 (got {n_phases!r})")
    outdir = Path(outdir)
    outdir.mkdir(parents=True, exist_ok=True)
    logging.getLogger(__name__).info("robustness: %d starts of %s", n_phases * len(deltas),
                                     design_title(params))
    rows = run_starts(params, n_phases, [float(x) for x in deltas], cfg.get("workers"))
    summary = summarize(rows)
    with (outdir / "robustness.csv").open("w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(CSV_COLUMNS), extrasaction="ignore")
        w.writeheader()
        for r in rows:
            w.writerow({k: r.get(k, "") for k in CSV_COLUMNS})
    write_metrics({**summary, "n_phases": n_phases, "omega_deltas": deltas},
                  outdir / "metrics.json")
    plot_starts(rows, summary, design_title(params), outdir / "robustness.png")
    say(f"robustness: speed median {summary['speed_median']:.4g} m/s (min"
        f" {summary['speed_min']:.4g}, max {summary['speed_max']:.4g}), 1:1 hop from"
        f" {summary['hop_fraction']:.0%} of {summary['n_starts']} starts; {outdir}")
    return 0
