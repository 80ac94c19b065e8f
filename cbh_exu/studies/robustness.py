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

from ..params import HopperParams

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
        from ..sweep import evaluate as evaluate_one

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
