"""Continuation of a frequency sweep: the state carried from one ω to the next in one long run.

Near resonance the hopper's gait depends on its start (a 1:1 hop and a shuffle coexist), so a
sweep whose every point starts from rest draws one branch by chance. Here ω is stepped through the
sweep's values in one continuous simulation (:class:`cbh_exu.simulation.stepper.Stepper`, the
rotor command changed between segments of ``sim.t_end`` each): upward from the lowest ω (``up``),
downward from the highest (``down``), or both. Each point's metrics are those of its segment's
last ``sim.speed_window`` seconds (:func:`cbh_exu.analysis.metrics.compute_metrics` over that
window of the one trajectory: the report's speed criterion, the gait, the stress, per segment).
Plotting both branches over ω shows the hysteresis of the gait.

Only tasks that sweep ``design.omega`` alone can be continued (a structure cannot change in the
middle of a run).
"""

from __future__ import annotations

import logging
import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from ..analysis.metrics import compute_metrics, metric_label, window_start
from ..evaluate import failed_metrics, summarize
from ..params import HopperParams
from ..simulation.recording import Result
from . import pool

log = logging.getLogger(__name__)

__all__ = ["CSV_HEAD", "DIRECTIONS", "branch", "plot_branches", "run_continuation"]

DIRECTIONS = ("up", "down", "both")
#: the leading columns of continuation.csv (then every metric of METRICS)
CSV_HEAD = ("branch", "omega")


def branch(p: HopperParams, omegas: Sequence[float]) -> list[dict[str, Any]]:
    """One continuation run through ``omegas`` [rad/s] in the given order: a row per ω (its
    segment's metrics, module docstring)."""
    from ..simulation.stepper import Stepper

    seg = p.sim.t_end
    window = min(p.sim.speed_window, seg)
    run = p.replace(design={"omega": float(omegas[0])}, sim={"t_end": seg * len(omegas)})
    st = Stepper(run).initialize()
    rows: list[dict[str, Any]] = []
    try:
        t = 0.0
        for w in omegas:
            st.set_omega_command(float(w))
            ok = st.do_step(t, seg)
            t0 = t + (seg - window if seg > window else window_start(seg, window))
            t += seg
            if not ok:
                rows.append({"omega": float(w), **failed_metrics(st.failure)})
                break
            # the segment as a run of its own ω (the command the metrics compare against)
            res = Result(p.replace(design={"omega": float(w)}), True, "", st.trajectory(),
                         st.robot, math.nan)
            m = compute_metrics(res, window=(t0, t))
            m.update(summarize([m]))
            log.info("continuation ω = %.4g rad/s: %.4g m/s, %s", w, m["speed"], m["gait"])
            rows.append({"omega": float(w), **m})
    finally:
        st.close()
    return rows


def _branch(args: tuple[HopperParams, list[float]]) -> list[dict[str, Any]]:
    return branch(*args)


def run_continuation(p: HopperParams, omegas: Sequence[float], direction: str = "both",
                     workers: int | None = None, progress: bool = False) -> list[dict[str, Any]]:
    """The ``up`` and/or ``down`` branches over the sorted ``omegas`` (on the pool: the two
    branches in parallel; ``progress``: a bar of the finished branches on stderr)."""
    if direction not in DIRECTIONS:
        raise ValueError(f"continuation must be one of {', '.join(DIRECTIONS)}"
                         f" (got {direction!r})")
    w = sorted(float(x) for x in omegas)
    plans = {"up": w, "down": w[::-1]}
    names = ["up", "down"] if direction == "both" else [direction]
    results = pool.map(_branch, [(p, plans[n]) for n in names], workers=workers,
                       progress="continuation branches" if progress else None)
    out = []
    for n, rows in zip(names, results, strict=True):
        if isinstance(rows, pool.Lost):  # its worker died twice: one failed row says so
            rows = [{"omega": plans[n][0], **failed_metrics(f"lost: {rows.reason}")}]
        out += [{"branch": n, **r} for r in rows]
    return out


def plot_branches(rows: Sequence[Mapping[str, Any]], title: str, path: Path) -> Path:
    """Speed [m/s] over ω [rad/s] of each branch; filled markers = 1:1 hop."""
    from .plots import figure

    fig = figure(figsize=(7, 4))
    ax = fig.subplots()
    for name, style in (("up", ("C0", "^", "upward (from the lowest ω)")),
                        ("down", ("C3", "v", "downward (from the highest ω)"))):
        sel = sorted((r for r in rows if r["branch"] == name), key=lambda r: r["omega"])
        if not sel:
            continue
        color, mk, label = style
        om = [r["omega"] for r in sel]
        ax.plot(om, [r["speed"] for r in sel], "-", color=color, lw=1, label=label)
        for r in sel:
            ax.plot(r["omega"], r["speed"], mk, color=color, ms=7,
                    mfc=color if r.get("hop_1to1") else "none")
    ax.plot([], [], "o", color="gray", label="filled: 1:1 hop, open: other gait")
    ax.set_xlabel("rotor speed ω [rad/s]")
    ax.set_ylabel(metric_label("speed", "forward speed"))
    ax.set_title(f"Gait continuation over ω (state carried between points)\n{title}", fontsize=9)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    return path
