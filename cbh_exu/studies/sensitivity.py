"""``task=sensitivity``: which design parameters the speed, hop height and cost of transport
depend on, over a box around a design (Sobol indices), and the gait map over ω × stiffness ε.

**Sobol indices** (``task.method: sobol``; SALib): Saltelli's sampling scheme on a scrambled
Sobol' sequence (``SALib.sample.sobol``, N·(D + 2) runs for D parameters, N = ``task.n_base``, a
power of 2) in the box ``task.params`` (:mod:`cbh_exu.studies.space`: ``rel``/``abs`` boxes around
the composed design), uniform in each parameter (log-uniform where ``log: true``); then
first-order S1 and total ST indices with bootstrap confidence intervals
(``SALib.analyze.sobol``, ``task.conf_level``). Outputs analysed (a failed run has no metrics: the
replacement keeps the sample matrix complete and is counted in the summary):

- ``speed`` [m/s] (failed runs: 0);
- ``lift_height_median`` [m], the hop height of the lifting foot edge (no lift / failed: 0);
- ``log10_cost_of_transport`` [-] (CoT is infinite without net motion: non-finite values are
  capped at the largest finite one).

Files: ``sensitivity.csv`` (output, parameter, S1, S1_conf, ST, ST_conf), ``sensitivity.png``
(bars with confidence intervals), ``sensitivity_samples.csv`` (every run), and
``sensitivity_summary.json``. :func:`sobol_indices` is the machinery on any vectorized function
(``tests/test_search.py`` checks it against the Ishigami function's closed-form indices).

**Gait map** (``task.method: gait_map``, ``conf/task/gait_map.yaml``): a grid of runs over the
rotor speed ω [rad/s] and the stiffness ε of ``conf/task/stiffness.yaml`` (its couplings without
the ω one: ω is the other axis), speed as a heat map with the gait marked, and on it the
eigenfrequencies ω_i(ε) [rad/s] of the clamped structure (:func:`cbh_exu.analysis.structure.modes`:
foot fixed, head and rotor as rigid masses) — where the hop band meets a mode. Files:
``gait_map.csv``, ``gait_map_modes.csv``, ``gait_map.png``.
"""

from __future__ import annotations

import json
import logging
import math
import sys
from collections.abc import Callable, Mapping, Sequence
from dataclasses import replace
from functools import partial
from pathlib import Path
from typing import Any

import numpy as np

from ..analysis.metrics import metric_label
from ..evaluate import evaluate
from ..files import atomic_write
from ..params import HopperParams
from . import pool
from .space import Dimension, SearchSpace
from .store import write_csv
from .task_spec import TaskError, TaskSpec
from .trials import write_trials

log = logging.getLogger(__name__)

#: analysed outputs: key, label with unit
OUTPUTS = (("speed", metric_label("speed")),
           ("lift_height_median", metric_label("lift_height_median", "hop height (lift)")),
           ("log10_cost_of_transport", "log10 cost of transport [-]"))
SOBOL_KEYS = ("name", "kind", "method", "params", "n_base", "seed", "conf_level",
              "num_resamples", "robust")
MAP_KEYS = ("name", "kind", "method", "omega_range", "n_omega", "eps_range", "n_eps",
            "stiffness_task", "n_modes", "robust")


# ------------------------------------------------------------------------------------------------
# the machinery


def _problem(dims: Sequence[Dimension]) -> dict[str, Any]:
    return {"num_vars": len(dims), "names": [d.path for d in dims],
            "bounds": [[0.0, 1.0]] * len(dims)}


def saltelli_samples(dims: Sequence[Dimension], n_base: int, seed: int) -> np.ndarray:
    """The N·(D + 2) Saltelli sample points (values in SI units, (M, D))."""
    from SALib.sample import sobol as sobol_sample

    if n_base < 2 or n_base & (n_base - 1):
        raise TaskError(f"task.n_base must be a power of 2 >= 2 (Sobol' sequence; got"
                               f" {n_base!r})")
    u = sobol_sample.sample(_problem(dims), n_base, calc_second_order=False, scramble=True,
                            seed=seed)
    return np.array([[d.from_unit(x) for d, x in zip(dims, row, strict=True)] for row in u])


def analyze(dims: Sequence[Dimension], y: np.ndarray, seed: int, conf_level: float = 0.95,
            num_resamples: int = 200) -> dict[str, np.ndarray]:
    """S1, S1_conf, ST, ST_conf (each (D,)) of the outputs ``y`` (M,) of the samples."""
    from SALib.analyze import sobol as sobol_analyze

    res = sobol_analyze.analyze(_problem(dims), np.asarray(y, dtype=float),
                                calc_second_order=False, num_resamples=num_resamples,
                                conf_level=conf_level, seed=seed)
    return {k: np.asarray(res[k], dtype=float) for k in ("S1", "S1_conf", "ST", "ST_conf")}


def sobol_indices(dims: Sequence[Dimension], func: Callable[[np.ndarray], Mapping[str, Any]],
                  n_base: int, seed: int = 0, conf_level: float = 0.95,
                  num_resamples: int = 200) -> tuple[dict[str, dict[str, np.ndarray]],
                                                     np.ndarray, dict[str, np.ndarray]]:
    """Sobol indices of every output of ``func`` (samples (M, D) → {output: (M,)}) over the box
    ``dims``; returns (indices per output, samples, outputs)."""
    x = saltelli_samples(dims, n_base, seed)
    ys = {k: np.asarray(v, dtype=float) for k, v in func(x).items()}
    return ({k: analyze(dims, v, seed, conf_level, num_resamples) for k, v in ys.items()}, x, ys)


def hopper_outputs(metrics: Sequence[Mapping[str, Any]]) -> dict[str, np.ndarray]:
    """The analysed outputs of runs' metrics, non-finite values replaced (module docstring)."""
    def col(key: str) -> np.ndarray:
        return np.array([float(m.get(key, math.nan)) for m in metrics], dtype=float)

    speed = np.nan_to_num(col("speed"), nan=0.0, posinf=0.0, neginf=0.0)
    lift = np.nan_to_num(col("lift_height_median"), nan=0.0, posinf=0.0, neginf=0.0)
    cot = col("cost_of_transport")
    with np.errstate(divide="ignore", invalid="ignore"):
        lc = np.log10(cot)
    fin = lc[np.isfinite(lc)]
    lc = np.where(np.isfinite(lc), lc, fin.max() if fin.size else 0.0)
    return {"speed": speed, "lift_height_median": lift, "log10_cost_of_transport": lc}


# ------------------------------------------------------------------------------------------------
# Sobol on the hopper


def evaluate_all(base_designs: Sequence[HopperParams], robust: int | None, workers: int | None,
                 desc: str, progress: bool = True) -> list[dict[str, Any]]:
    """The metrics of every design (:func:`cbh_exu.evaluate.evaluate` on the one pool), in
    order, with a progress bar of the runs."""
    from tqdm.auto import tqdm

    out: dict[int, dict[str, Any]] = {}
    with tqdm(total=len(base_designs), desc=desc, unit="design", dynamic_ncols=True,
              file=sys.stderr, disable=not progress) as bar:
        def done(i: int, _p: HopperParams, ev: Any) -> None:
            out[i] = (ev.metrics if not isinstance(ev, pool.Lost) else
                      {"ok": False, "success": False, "reason": f"lost: {ev.reason}"})
            bar.update(1)

        pool.map(partial(evaluate, robust=robust), base_designs, workers=workers,
                 on_result=done)
    return [out[i] for i in range(len(base_designs))]


def run_sobol(base: HopperParams, space: SearchSpace, outdir: Path, *, n_base: int = 64,
              seed: int = 0, conf_level: float = 0.95, num_resamples: int = 200,
              robust: int | None = None, workers: int | None = None,
              progress: bool = True) -> dict[str, Any]:
    """Sobol indices of the hopper's outputs over ``space`` around ``base`` (module docstring)."""
    runs: list[dict[str, Any]] = []

    def func(x: np.ndarray) -> dict[str, np.ndarray]:
        designs = [space.apply(base, dict(zip(space.names, row, strict=True))) for row in x]
        runs.extend(evaluate_all(designs, robust, workers, "sensitivity", progress))
        return hopper_outputs(runs)

    indices, x, _ = sobol_indices(space.dims, func, n_base, seed, conf_level, num_resamples)
    rows = [{"output": out, "parameter": name, **{k: float(v[j]) for k, v in idx.items()}}
            for out, idx in indices.items() for j, name in enumerate(space.names)]
    write_csv(outdir / "sensitivity.csv", rows,
               ["output", "parameter", "S1", "S1_conf", "ST", "ST_conf"])
    samples = [{"number": i, **dict(zip(space.names, map(float, row), strict=True)), **m,
                "feasible": bool(m.get("success", False))} for i, (row, m) in
               enumerate(zip(x, runs, strict=True))]
    write_trials(samples, space, outdir / "sensitivity_samples.csv")
    failed = sum(1 for m in runs if not m.get("ok", False))
    summary = {"n_base": n_base, "runs": len(runs), "failed_runs": failed, "seed": seed,
               "conf_level": conf_level, "space": space.describe(), "indices": rows}
    atomic_write(outdir / "sensitivity_summary.json", json.dumps(summary, indent=2))
    plot_sobol(indices, space.names, conf_level, len(runs), outdir / "sensitivity.png")
    return summary


def plot_sobol(indices: Mapping[str, Mapping[str, np.ndarray]], names: Sequence[str],
               conf_level: float, runs: int, path: Path) -> Path:
    """One panel per output: S1 and ST per parameter with their confidence intervals."""
    from .plots import figure

    labels = dict(OUTPUTS)
    fig = figure(figsize=(4.2 * len(indices), 4.0))
    axes = np.atleast_1d(fig.subplots(1, len(indices)))
    x = np.arange(len(names))
    for ax, (out, idx) in zip(axes, indices.items(), strict=True):
        ax.bar(x - 0.2, idx["S1"], 0.4, yerr=idx["S1_conf"], capsize=3, label="first order S1")
        ax.bar(x + 0.2, idx["ST"], 0.4, yerr=idx["ST_conf"], capsize=3, label="total ST")
        ax.set_xticks(x, [n.split(".")[-1] for n in names], rotation=30, ha="right")
        ax.set_ylabel("Sobol index [-]")
        ax.set_title(labels.get(out, out), fontsize="medium")
        ax.axhline(0.0, color="0.6", lw=0.8)
        ax.grid(True, axis="y", alpha=0.3)
        ax.legend(fontsize="small")
    fig.suptitle(f"Sobol indices ({runs} runs; bars: {100 * conf_level:.0f} % confidence)")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    return path


# ------------------------------------------------------------------------------------------------
# the gait map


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
    runs = evaluate_all(points, robust, workers, "gait map", progress)
    rows = [{"eps": float(e), "omega": float(w), **{k: m.get(k) for k in (
        "success", "speed", "gait", "hop_1to1", "lift_height_median", "slide_share",
        "stress_ratio", "reason")}} for (e, w), m in
        zip(((e, w) for e in epss for w in omegas), runs, strict=True)]
    write_csv(outdir / "gait_map.csv", rows, list(rows[0]))
    mode_rows = []
    for e, p in zip(epss, structures, strict=True):
        om = modes(p, n_modes).omegas
        mode_rows.append({"eps": float(e), **{f"omega_{i + 1}": float(o)
                                              for i, o in enumerate(om)}})
    write_csv(outdir / "gait_map_modes.csv", mode_rows, list(mode_rows[0]))
    plot_gait_map(rows, mode_rows, omegas, epss, task.name, outdir / "gait_map.png")
    return {"points": len(rows), "modes": mode_rows}


def plot_gait_map(rows: Sequence[Mapping[str, Any]], mode_rows: Sequence[Mapping[str, Any]],
                  omegas: np.ndarray, epss: np.ndarray, task_name: str, path: Path) -> Path:
    """Heat map of speed [m/s] over (ε, ω) with 1:1 hops, falls/failures and the modes."""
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
    ax.set_title("gait map: speed over rotor speed and stiffness")
    ax.legend(fontsize="small", loc="upper left")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    return path
