"""The gait map (``task=gait_map``): speed over the rotor speed ω × the stiffness ε, with the modes.

A grid of runs over the rotor speed ω [rad/s] and the stiffness ε of ``conf/task/stiffness.yaml``
(its couplings without the ω one: ω is the other axis), speed as a heat map with the gait
marked, and on it the eigenfrequencies ω_i(ε) [rad/s] of the clamped structure
(:func:`cbh_exu.analysis.structure.modes`: foot fixed, head and rotor as rigid masses) — where the
hop band meets a mode. Every run is :func:`cbh_exu.evaluate.evaluate` on the one pool. Files:
``gait_map.csv`` (every metric of METRICS per grid point), ``gait_map_modes.csv``,
``gait_map.png``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from ..analysis.metrics import METRICS, metric_label
from ..params import HopperParams
from ..params.models import model_of
from .runs import metrics_of
from .store import write_csv
from .task_spec import TaskError, TaskSpec

__all__ = ["MAP_KEYS", "plot_gait_map", "run_gait_map"]

MAP_KEYS = ("name", "kind", "method", "omega_range", "n_omega", "eps_range", "n_eps",
            "stiffness_task", "n_modes", "robust")


def run_gait_map(base: HopperParams, outdir: Path, *, omega_range: Sequence[float] = (14.0, 30.0),
                 n_omega: int = 17, eps_range: Sequence[float] = (0.6, 1.8), n_eps: int = 11,
                 stiffness_task: TaskSpec, n_modes: int = 3, robust: int | None = None,
                 workers: int | None = None, progress: bool = True) -> dict[str, Any]:
    """Speed over ω × stiffness ε and the clamped structure's eigenfrequencies (module doc);
    ``stiffness_task``: the stiffness sweep task (the app composes ``task.stiffness_task``)."""
    from ..analysis.structure import modes
    from .task_points import coupled_point, element_length

    task = stiffness_task
    if task.kind != "sweep" or task.mode != "scale":
        raise TaskError(f"task.stiffness_task must be a scale sweep task (got"
                               f" {task.name!r}: kind {task.kind}, mode {task.mode})")
    task = replace(task, couplings={k: v for k, v in task.couplings.items()
                                    if k != "design.omega"})
    omegas = np.linspace(float(omega_range[0]), float(omega_range[1]), int(n_omega))
    epss = np.linspace(float(eps_range[0]), float(eps_range[1]), int(n_eps))
    l0 = element_length(base) if task.xi_couplings else None
    structures = [coupled_point(task, base, float(e), l_elem0=l0)[0] for e in epss]
    points = [p.replace(design={"omega": float(w)}) for p in structures for w in omegas]
    runs = metrics_of(points, robust, workers, "gait map" if progress else None)
    rows = [{"eps": float(e), "omega": float(w), **m} for (e, w), m in
            zip(((e, w) for e in epss for w in omegas), runs, strict=True)]
    write_csv(outdir / "gait_map.csv", rows, ["eps", "omega", *METRICS])
    mode_rows = []
    for e, p in zip(epss, structures, strict=True):
        om = modes(p, n_modes).omegas
        mode_rows.append({"eps": float(e), **{f"omega_{i + 1}": float(o)
                                              for i, o in enumerate(om)}})
    write_csv(outdir / "gait_map_modes.csv", mode_rows, list(mode_rows[0]))
    plot_gait_map(rows, mode_rows, omegas, epss, task.name, outdir / "gait_map.png",
                  model=model_of(base))
    return {"points": len(rows), "modes": mode_rows}


def plot_gait_map(rows: Sequence[Mapping[str, Any]], mode_rows: Sequence[Mapping[str, Any]],
                  omegas: np.ndarray, epss: np.ndarray, task_name: str, path: Path,
                  model: str = "") -> Path:
    """Heat map of speed [m/s] over (ε, ω) with 1:1 hops, falls/failures and the modes;
    ``model``: the model the speeds belong to, named in the title."""
    from matplotlib import colors

    from .plots import figure

    speed = np.array([float(r["speed"]) if r["speed"] is not None else math.nan for r in rows])
    grid = speed.reshape(len(epss), len(omegas)).T
    fig = figure(figsize=(7.2, 5.0))
    ax = fig.subplots()
    lim = float(np.nanmax(np.abs(grid))) if np.isfinite(grid).any() else 1.0
    mesh = ax.pcolormesh(epss, omegas, grid, shading="nearest", cmap="RdBu_r",
                         norm=colors.TwoSlopeNorm(0.0, -lim or -1.0, lim or 1.0))
    fig.colorbar(mesh, ax=ax, label=metric_label("speed"))
    e = np.array([r["eps"] for r in rows])
    w = np.array([r["omega"] for r in rows])
    hop = np.array([bool(r.get("hop_1to1")) for r in rows])
    bad = np.array([not bool(r.get("success")) for r in rows])
    if hop.any():
        ax.plot(e[hop], w[hop], "o", mfc="none", mec="k", ms=5, ls="none", label="1:1 hop")
    if bad.any():
        ax.plot(e[bad], w[bad], "x", color="0.3", ms=5, ls="none",
                label="fell / failed / yielded")
    me = [r["eps"] for r in mode_rows]
    for i in range(1, len(mode_rows[0])):
        om = [r[f"omega_{i}"] for r in mode_rows]
        ax.plot(me, om, "-", lw=2, color=f"C{i + 1}",
                label=f"clamped mode {i}: ω_{i}(ε) = {om[0]:.3g} … {om[-1]:.3g} rad/s")
    ax.set_ylim(omegas[0] - 0.5 * (omegas[1] - omegas[0]) if len(omegas) > 1 else 0,
                omegas[-1] + 0.5 * (omegas[1] - omegas[0]) if len(omegas) > 1 else 1)
    ax.set_xlabel(f"stiffness ε [-] (task {task_name} without its ω coupling)")
    ax.set_ylabel("rotor speed ω [rad/s]")
    ax.set_title("gait map: speed over rotor speed and stiffness"
                 + (f" (model={model})" if model else ""))
    ax.legend(fontsize="small", loc="upper left")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    return path
