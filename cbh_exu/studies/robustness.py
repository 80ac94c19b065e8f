"""Robustness of a design's speed to its start: K initial rotor phases (and ω ± δ) of one design.

Near resonance the hopper has coexisting periodic motions (a 1:1 hop, a shuffle) and the initial
state decides which one a run ends in, so a single 10 s run reports a lucky or an unlucky number.
The starts differ only in ``head.initial_angle`` (the rotor's angle at t = 0 relative to the top
element: 2π·j/K for j = 0 … K−1, added to the design's own) and optionally in ``design.omega``
(ω + δ for each δ of ``omega_deltas`` [rad/s]); everything else is the design
(:func:`cbh_exu.evaluate.starts`, the same starts every study's ``robust`` = K uses).

:func:`run_starts` evaluates every start on the pool (a row per start: every metric, the start's
phase and ω); :func:`cbh_exu.evaluate.summarize` reduces them to ``speed_median``, ``speed_min``,
``speed_max`` [m/s], ``hop_fraction`` and ``success_fraction``; :func:`plot_starts` draws them.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

from ..analysis.metrics import metric_label
from ..evaluate import starts
from ..params import HopperParams
from .runs import metrics_of

__all__ = ["CSV_HEAD", "plot_starts", "run_starts"]

#: the leading columns of robustness.csv (then every metric of cbh_exu.analysis.metrics.METRICS)
CSV_HEAD = ("start", "initial_angle", "omega")


def run_starts(p: HopperParams, n_phases: int, omega_deltas: Sequence[float] = (0.0,),
               workers: int | None = None, progress: bool = False) -> list[dict[str, Any]]:
    """Every start of ``p`` on the pool (:func:`cbh_exu.studies.pool.map`): a row per start (a
    start whose worker died twice: a failed row with the reason "lost: ..."); ``progress``: a bar
    of the starts on stderr."""
    qs = starts(p, n_phases, omega_deltas)
    runs = metrics_of(qs, None, workers, "robustness" if progress else None)
    return [{"start": j, "initial_angle": q.head.initial_angle, "omega": q.design.omega, **m}
            for j, (q, m) in enumerate(zip(qs, runs, strict=True))]


def plot_starts(rows: Sequence[Mapping[str, Any]], summary: Mapping[str, Any], title: str,
                path: Any) -> Any:
    """Speed [m/s] of every start over its initial rotor phase, one marker per gait."""
    from .plots import figure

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
    ax.set_ylabel(metric_label("speed", "forward speed"))
    ax.set_title(f"{title}\nhop fraction {summary['hop_fraction']:.2f} of {summary['n_starts']}"
                 " starts", fontsize=9)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    return path
