"""Continuation of a frequency sweep: the state carried from one ω to the next in one long run.

Near resonance the hopper's gait depends on its start (a 1:1 hop and a shuffle coexist), so a
sweep whose every point starts from rest draws one branch by chance. Here ω is stepped through the
sweep's values in one continuous simulation (:class:`cbh_exu.stepper.Stepper`, the rotor command
changed between segments of ``sim.t_end`` each): upward from the lowest ω (``up``), downward from
the highest (``down``), or both. Each point's speed [m/s] is the forward distance over the last
``sim.speed_window`` of its segment divided by that window (the report's criterion, per segment),
its gait from the same window (:func:`cbh_exu.metrics.gait_metrics`). Plotting both branches over ω
shows the hysteresis of the gait.

Only tasks that sweep ``design.omega`` alone can be continued (a structure cannot change in the
middle of a run).
"""

from __future__ import annotations

import csv
import logging
import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ..console import say
from ..params import HopperParams

log = logging.getLogger(__name__)

DIRECTIONS = ("up", "down", "both")
CSV_COLUMNS = ("branch", "omega", "speed", "gait", "hop_1to1", "lifts_per_turn",
               "lift_height_median", "ok", "reason")


def branch(p: HopperParams, omegas: Sequence[float]) -> list[dict[str, Any]]:
    """One continuation run through ``omegas`` [rad/s] in the given order: a row per ω."""
    from ..metrics import gait_metrics, window_start
    from ..stepper import Stepper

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
            t += seg
            row: dict[str, Any] = {"omega": float(w), "ok": ok, "reason": st.failure}
            if not ok:
                rows.append({**row, "speed": math.nan, "gait": "undefined", "hop_1to1": False})
                break
            tr = st.trajectory()
            t0 = t - window if seg > window else t - seg + window_start(seg, window)
            sl = slice(int(np.searchsorted(tr.t, t0 - 1e-9)), len(tr.t))
            kin = st.robot.kinematics(tr.q[sl], tr.qt[sl])
            foot = kin["foot"]
            z_pts = np.stack([foot[:, 1] + pt.local_x * np.sin(foot[:, 2])
                              for pt in st.robot.points], axis=1)
            dur = float(tr.t[sl][-1] - tr.t[sl][0])
            row["speed"] = float(foot[-1, 0] - foot[0, 0]) / dur if dur > 0 else math.nan
            row.update(gait_metrics(tr.contact_state[sl], z_pts, kin["rotor_rel_angle"]))
            log.info("continuation ω = %.4g rad/s: %.4g m/s, %s", w, row["speed"], row["gait"])
            rows.append(row)
    finally:
        st.close()
    return rows


def run_continuation(p: HopperParams, omegas: Sequence[float], direction: str = "both",
                     workers: int | None = None) -> list[dict[str, Any]]:
    """The ``up`` and/or ``down`` branches over the sorted ``omegas`` (both in parallel)."""
    if direction not in DIRECTIONS:
        raise ValueError(f"continuation must be one of {', '.join(DIRECTIONS)}"
                         f" (got {direction!r})")
    w = sorted(float(x) for x in omegas)
    plans = {"up": w, "down": w[::-1]}
    names = ["up", "down"] if direction == "both" else [direction]
    if len(names) == 2 and (workers or 2) > 1:
        from .pool import map_in_workers

        results = map_in_workers(branch, [(p, plans[n]) for n in names], 2)
    else:
        results = [branch(p, plans[n]) for n in names]
    return [{**r, "branch": n} for n, rows in zip(names, results, strict=True) for r in rows]


def plot_branches(rows: Sequence[Mapping[str, Any]], title: str, path: Path) -> Path:
    """Speed [m/s] over ω [rad/s] of each branch; filled markers = 1:1 hop."""
    from ..outputs import figure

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
    ax.set_ylabel("forward speed [m/s]")
    ax.set_title(f"Gait continuation over ω (state carried between points)\n{title}", fontsize=9)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    return path


def run_from_config(cfg: Any, params: HopperParams, outdir: Any) -> int:
    """``task=frequency continuation=up|down|both``: ``continuation.csv``, ``continuation.png``."""
    from .robustness import design_title
    from .task_files import load_task
    from .task_points import eps_values
    from .task_spec import TaskError

    task = load_task(cfg.get("task"))
    if task.kind != "sweep" or task.coupled != ["design.omega"] or task.mode != "value":
        raise TaskError(f"continuation needs a task that sweeps design.omega alone (value mode,"
                        f" e.g. task=frequency); task '{task.name}' couples {task.coupled}")
    omegas = eps_values(task, cfg.get("eps"), cfg.get("n"))
    outdir = Path(outdir)
    outdir.mkdir(parents=True, exist_ok=True)
    rows = run_continuation(params, omegas, str(cfg.get("continuation")), cfg.get("workers"))
    with (outdir / "continuation.csv").open("w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(CSV_COLUMNS), extrasaction="ignore")
        w.writeheader()
        for r in rows:
            w.writerow({k: r.get(k, "") for k in CSV_COLUMNS})
    plot_branches(rows, design_title(params), outdir / "continuation.png")
    hops = {b: [r["omega"] for r in rows if r["branch"] == b and r.get("hop_1to1")]
            for b in ("up", "down")}
    span = "; ".join(f"{b}: 1:1 hop at {len(v)} of the points"
                     + (f" ({min(v):.4g}-{max(v):.4g} rad/s)" if v else "")
                     for b, v in hops.items() if any(r["branch"] == b for r in rows))
    say(f"continuation: {span}; {outdir / 'continuation.csv'}")
    return 0
