"""``task=sensitivity``: which design parameters the speed, the gait and the cost of transport
depend on over a box around a design — and whether the budget resolves it.

Two methods (SALib), both over the box ``task.params`` (:mod:`cbh_exu.studies.space`, uniform in
each parameter, log-uniform where ``log: true``):

- **Morris screening** (``task.method: morris``, the default; ``SALib.sample.morris``,
  ``SALib.analyze.morris``): ``task.n_trajectories`` = r one-at-a-time trajectories of D + 1 runs
  each (r·(D + 1) runs) on a ``task.num_levels`` grid; per parameter μ* (the mean absolute
  elementary effect, in the output's unit) with its bootstrap interval and σ (its spread: a
  parameter whose effect depends on the others, e.g. across a gait boundary). Cheap: a ranking
  for tens of runs per parameter.
- **Sobol indices** (``task.method: sobol``, ``conf/task/sobol.yaml``; ``SALib.sample.sobol``,
  ``SALib.analyze.sobol``): Saltelli's scheme on a scrambled Sobol' sequence, N·(D + 2) runs for
  N = ``task.n_base`` (a power of 2): first-order S1 and total ST with bootstrap intervals.

The analysed outputs (a failed run keeps the sample complete with the replacement named here and
is counted in the summary): ``speed`` [m/s] (failed: 0), ``hop_1to1`` (the 1:1-hop indicator, 1 or
0: near resonance the response is dominated by switching between hop and shuffle, so the indices
of the indicator say which parameters move the gait boundary), ``lift_height_median`` [m]
(failed: 0) and ``log10_cost_of_transport`` [-] (infinite without net motion: capped at the
largest finite one).

**Resolved or not.** Every index is written with its ``task.conf_level`` interval. The summary
names the most influential parameter of an output only when its interval lies above the next
one's (μ* − c > μ*₂ + c₂, or ST likewise); otherwise it says the ranking is not resolved at this
budget and estimates the budget that would resolve it (intervals shrink as 1/√(runs): r·((c + c₂)
/ (μ* − μ*₂))², for Sobol the next power of 2 of N·(...)²).

**Resumable**: every sample's metrics are stored as they finish (``results.db``, exported as
``sensitivity_samples.csv``: the sample's parameters and every metric); the samples are fixed by
the box, the budget and ``task.seed``, so running the same command into the same folder computes
only the missing ones (Ctrl-C keeps every finished one; another box, budget, seed or base design
is another study, refused before anything is written). A study whose every run failed raises
:class:`SensitivityError` (the CLI: one line, exit 1) instead of writing indices of replacements.

Files: ``sensitivity.csv`` (output, parameter, the method's indices and intervals),
``sensitivity.png`` (one panel per output, the intervals as error bars),
``sensitivity_samples.csv``, ``sensitivity_summary.json`` (settings, runs, failures, indices, the
resolution per output).
:func:`morris_indices` and :func:`sobol_indices` are the machinery on any vectorized function
(tested on analytic functions with known rankings and closed-form indices).
"""

from __future__ import annotations

import json
import logging
import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..analysis.metrics import METRICS, metric_label
from ..evaluate import evaluate, failed_metrics
from ..files import atomic_write
from ..params import HopperParams
from ..params.models import model_of
from . import pool
from .space import Dimension, SearchSpace
from .store import ResultsStore, config_hash
from .task_spec import TaskError

__all__ = ["METHODS", "OUTPUTS", "SensitivityError", "hopper_outputs",
           "morris_indices", "morris_samples", "plot_indices", "resolution", "run_sensitivity",
           "saltelli_samples", "sobol_indices"]

log = logging.getLogger(__name__)

METHODS = ("morris", "sobol")
#: analysed outputs: key → axis label with unit (the module docstring says the replacements)
OUTPUTS: dict[str, str] = {
    "speed": metric_label("speed"),
    "hop_1to1": "1:1 hop indicator [-]",
    "lift_height_median": metric_label("lift_height_median", "hop height (lift)"),
    "log10_cost_of_transport": "log10 cost of transport [-]",
}
#: the index each method ranks by, and its interval
RANK_BY = {"morris": ("mu_star", "mu_star_conf"), "sobol": ("ST", "ST_conf")}
#: the columns of sensitivity.csv per method
INDEX_COLUMNS = {"morris": ("mu_star", "mu_star_conf", "mu", "sigma"),
                 "sobol": ("S1", "S1_conf", "ST", "ST_conf")}
#: task keys of the two methods
KEYS = {"morris": ("method", "params", "n_trajectories", "num_levels", "seed", "conf_level",
                   "num_resamples", "robust"),
        "sobol": ("method", "params", "n_base", "seed", "conf_level", "num_resamples",
                  "robust")}


class SensitivityError(ValueError):
    """A sensitivity study that cannot give indices (one line)."""


# ------------------------------------------------------------------------------------------------
# the machinery on arrays


def _problem(dims: Sequence[Dimension]) -> dict[str, Any]:
    return {"num_vars": len(dims), "names": [d.path for d in dims],
            "bounds": [[0.0, 1.0]] * len(dims)}


def _to_si(dims: Sequence[Dimension], u: np.ndarray) -> np.ndarray:
    return np.array([[d.from_unit(x) for d, x in zip(dims, row, strict=True)] for row in u])


def saltelli_samples(dims: Sequence[Dimension], n_base: int, seed: int) -> np.ndarray:
    """The N·(D + 2) Saltelli sample points (values in SI units, (M, D))."""
    from SALib.sample import sobol as sobol_sample

    if isinstance(n_base, bool) or not isinstance(n_base, int) or n_base < 2 \
            or n_base & (n_base - 1):
        raise TaskError(f"task.n_base must be a power of 2 >= 2 (Sobol' sequence; got"
                        f" {n_base!r})")
    u = sobol_sample.sample(_problem(dims), n_base, calc_second_order=False, scramble=True,
                            seed=seed)
    return _to_si(dims, u)


def morris_samples(dims: Sequence[Dimension], n_trajectories: int, num_levels: int,
                   seed: int) -> np.ndarray:
    """The r·(D + 1) points of r Morris trajectories (values in SI units, (M, D))."""
    return _to_si(dims, morris_unit_samples(dims, n_trajectories, num_levels, seed))


def morris_unit_samples(dims: Sequence[Dimension], n_trajectories: int, num_levels: int,
                        seed: int) -> np.ndarray:
    """The Morris trajectories on the unit box (M, D): one coordinate changes per step (the
    analysis needs these exact values, not a round trip through SI units)."""
    from SALib.sample import morris as morris_sample

    if isinstance(n_trajectories, bool) or not isinstance(n_trajectories, int) \
            or n_trajectories < 2:
        raise TaskError(f"task.n_trajectories must be an integer >= 2 (got {n_trajectories!r})")
    if isinstance(num_levels, bool) or not isinstance(num_levels, int) or num_levels < 2 \
            or num_levels % 2:
        raise TaskError(f"task.num_levels must be an even integer >= 2 (got {num_levels!r})")
    return morris_sample.sample(_problem(dims), n_trajectories, num_levels=num_levels,
                                seed=seed)


def analyze_morris(dims: Sequence[Dimension], u: np.ndarray, y: np.ndarray, num_levels: int,
                   seed: int, conf_level: float = 0.95,
                   num_resamples: int = 200) -> dict[str, np.ndarray]:
    """mu_star, mu_star_conf, mu, sigma (each (D,)) of the outputs ``y`` (M,) at the unit
    samples ``u`` (M, D); μ* and σ in the output's unit per unit of the box (SALib scales the
    elementary effects by the box, here [0, 1] per parameter: the effect of the whole range)."""
    from SALib.analyze import morris as morris_analyze

    res = morris_analyze.analyze(_problem(dims), u, np.asarray(y, dtype=float),
                                 num_resamples=num_resamples, conf_level=conf_level,
                                 num_levels=num_levels, seed=seed)
    return {k: np.asarray(res[k], dtype=float) for k in INDEX_COLUMNS["morris"]}


def analyze_sobol(dims: Sequence[Dimension], y: np.ndarray, seed: int, conf_level: float = 0.95,
                  num_resamples: int = 200) -> dict[str, np.ndarray]:
    """S1, S1_conf, ST, ST_conf (each (D,)) of the outputs ``y`` (M,) of Saltelli's samples."""
    from SALib.analyze import sobol as sobol_analyze

    res = sobol_analyze.analyze(_problem(dims), np.asarray(y, dtype=float),
                                calc_second_order=False, num_resamples=num_resamples,
                                conf_level=conf_level, seed=seed)
    return {k: np.asarray(res[k], dtype=float) for k in INDEX_COLUMNS["sobol"]}


OutputsFn = Callable[[np.ndarray], Mapping[str, Any]]


def sobol_indices(dims: Sequence[Dimension], func: OutputsFn, n_base: int, seed: int = 0,
                  conf_level: float = 0.95, num_resamples: int = 200
                  ) -> tuple[dict[str, dict[str, np.ndarray]], np.ndarray, dict[str, np.ndarray]]:
    """Sobol indices of every output of ``func`` (samples (M, D) → {output: (M,)}) over the box
    ``dims``; returns (indices per output, samples, outputs)."""
    x = saltelli_samples(dims, n_base, seed)
    ys = {k: np.asarray(v, dtype=float) for k, v in func(x).items()}
    return ({k: analyze_sobol(dims, v, seed, conf_level, num_resamples) for k, v in ys.items()},
            x, ys)


def morris_indices(dims: Sequence[Dimension], func: OutputsFn, n_trajectories: int,
                   num_levels: int = 4, seed: int = 0, conf_level: float = 0.95,
                   num_resamples: int = 200
                   ) -> tuple[dict[str, dict[str, np.ndarray]], np.ndarray, dict[str, np.ndarray]]:
    """Morris screening of every output of ``func`` over the box ``dims``; returns (indices per
    output, samples, outputs)."""
    u = morris_unit_samples(dims, n_trajectories, num_levels, seed)
    x = _to_si(dims, u)
    ys = {k: np.asarray(v, dtype=float) for k, v in func(x).items()}
    return ({k: analyze_morris(dims, u, v, num_levels, seed, conf_level, num_resamples)
             for k, v in ys.items()}, x, ys)


@dataclass(frozen=True)
class Resolution:
    """Whether the budget separates an output's most influential parameter from the next."""

    resolved: bool
    top: str  # the parameter with the largest index
    runner_up: str
    needed: int  # the budget (trajectories r, or Sobol's N) estimated to separate them; 0: no

    def text(self, output: str, method: str, budget_key: str, index: str, unit: str) -> str:
        """One sentence for the summary."""
        u = f" {unit}" if unit and unit != "-" else ""
        if self.resolved:
            return (f"{output}: most influential {self.top} (by {index}{u}, ahead of"
                    f" {self.runner_up} beyond the intervals)")
        more = (f"; task.{budget_key} >= {self.needed} needed (estimate)" if self.needed
                else "; the two may be equal")
        return (f"{output}: not resolved at this budget: {self.top} and {self.runner_up} overlap"
                f" within the {index} intervals{more}")


def resolution(index: np.ndarray, conf: np.ndarray, names: Sequence[str], budget: int,
               power_of_2: bool = False) -> Resolution:
    """Does ``index`` ± ``conf`` separate the largest from the second largest (module doc)?"""
    idx = np.nan_to_num(np.asarray(index, dtype=float), nan=-math.inf)
    c = np.nan_to_num(np.abs(np.asarray(conf, dtype=float)), nan=math.inf)
    if len(idx) < 2:
        return Resolution(True, names[0], "", 0)
    order = np.argsort(-idx, kind="stable")
    a, b = int(order[0]), int(order[1])
    gap, half = idx[a] - idx[b], c[a] + c[b]
    if idx[a] - c[a] > idx[b] + c[b]:
        return Resolution(True, names[a], names[b], 0)
    needed = 0
    if gap > 0 and math.isfinite(half):
        needed = math.ceil(budget * (half / gap) ** 2)
        if power_of_2:
            needed = 1 << max(1, math.ceil(math.log2(max(needed, 2))))
    return Resolution(False, names[a], names[b], needed)


def hopper_outputs(metrics: Sequence[Mapping[str, Any]]) -> dict[str, np.ndarray]:
    """The analysed outputs of runs' metrics, non-finite values replaced (module docstring)."""
    def col(key: str) -> np.ndarray:
        return np.array([float(m.get(key, math.nan)) for m in metrics], dtype=float)

    speed = np.nan_to_num(col("speed"), nan=0.0, posinf=0.0, neginf=0.0)
    hop = np.array([1.0 if m.get("hop_1to1") else 0.0 for m in metrics])
    lift = np.nan_to_num(col("lift_height_median"), nan=0.0, posinf=0.0, neginf=0.0)
    cot = col("cost_of_transport")
    with np.errstate(divide="ignore", invalid="ignore"):
        lc = np.log10(cot)
    fin = lc[np.isfinite(lc)]
    lc = np.where(np.isfinite(lc), lc, fin.max() if fin.size else 0.0)
    return {"speed": speed, "hop_1to1": hop, "lift_height_median": lift,
            "log10_cost_of_transport": lc}


# ------------------------------------------------------------------------------------------------
# the hopper



def _key(values: Sequence[float]) -> str:
    return config_hash([repr(float(v)) for v in values])


def run_sensitivity(base: HopperParams, space: SearchSpace, outdir: str | Path, *,
                    method: str = "morris", n_trajectories: int = 20, num_levels: int = 4,
                    n_base: int = 64, seed: int = 0, conf_level: float = 0.95,
                    num_resamples: int = 200, robust: int | None = None,
                    workers: int | None = None, progress: bool = True) -> dict[str, Any]:
    """The indices of the hopper's outputs over ``space`` around ``base`` (module docstring);
    returns the summary (also written). Raises :class:`SensitivityError` when every run failed,
    :class:`~cbh_exu.studies.pool.Interrupted` after Ctrl-C/SIGTERM (finished runs stored)."""
    if method not in METHODS:
        raise TaskError(f"task.method must be one of {', '.join(METHODS)} or gait_map"
                        f" (got {method!r})")
    outdir = Path(outdir)
    dims = space.dims
    if method == "morris":
        u = morris_unit_samples(dims, n_trajectories, num_levels, seed)
        x = _to_si(dims, u)
        budget = {"n_trajectories": n_trajectories, "num_levels": num_levels}
    else:
        x = saltelli_samples(dims, n_base, seed)
        budget = {"n_base": n_base}
    study = {"kind": "sensitivity", "method": method, **budget, "seed": seed,
             "space": space.describe(), "robust": robust, "base": base.to_dict()}
    keys = [_key(row) for row in x]
    columns = ["index", *space.names, *METRICS, "key"]
    designs = [space.apply(base, dict(zip(space.names, row, strict=True))) for row in x]
    with ResultsStore(outdir, study, columns, csv_name="sensitivity_samples.csv") as store:
        done = store.finished()
        todo = [i for i, k in enumerate(keys) if k not in done]
        log.info("sensitivity (%s): %d runs, %d stored, %d to compute", method, len(x),
                 len(x) - len(todo), len(todo))
        bar = pool.progress_bar(total=len(x), initial=len(x) - len(todo),
                                desc=f"sensitivity ({method})", unit="design",
                                dynamic_ncols=True, disable=not progress)

        def finished(_j: int, item: tuple[int, HopperParams], ev: Any) -> None:
            i = item[0]
            m = (failed_metrics(f"lost: {ev.reason}") if isinstance(ev, pool.Lost)
                 else ev.metrics)
            if not isinstance(ev, pool.Lost):  # a lost run is computed on resume
                store.add({"index": i, **dict(zip(space.names, map(float, x[i]), strict=True)),
                           **m, "key": keys[i]}, keys[i])
            bar.update(1)

        try:
            pool.map(_Evaluate(robust), [(i, designs[i]) for i in todo], workers=workers,
                     ordered=False, on_result=finished)
        finally:
            bar.close()
            store.export_csv()
        stored = store.finished()
    missing = [i for i, k in enumerate(keys) if k not in stored]
    if missing:
        raise SensitivityError(f"{len(missing)} of {len(x)} runs are missing (their workers died"
                               " twice): run the same command again to compute them")
    runs = [stored[k] for k in keys]
    n_failed = sum(1 for m in runs if not m.get("ok", False))
    if n_failed == len(runs):
        reasons = sorted({str(m.get("reason", "")) for m in runs})
        raise SensitivityError(f"every one of the {len(runs)} runs failed ({reasons[0]}"
                               + (f"; and {len(reasons) - 1} other reasons" if len(reasons) > 1
                                  else "") + "): no indices to report")
    ys = hopper_outputs(runs)
    if method == "morris":
        indices = {k: analyze_morris(dims, u, v, num_levels, seed, conf_level, num_resamples)
                   for k, v in ys.items()}
    else:
        indices = {k: analyze_sobol(dims, v, seed, conf_level, num_resamples)
                   for k, v in ys.items()}
    index, conf = RANK_BY[method]
    n_budget = n_trajectories if method == "morris" else n_base
    budget_key = "n_trajectories" if method == "morris" else "n_base"
    resolved = {}
    for out, idx in indices.items():
        r = resolution(idx[index], idx[conf], space.names, n_budget, method == "sobol")
        unit = OUTPUTS[out].rsplit("[", 1)[-1].rstrip("]") if method == "morris" else ""
        resolved[out] = {"resolved": r.resolved, "top": r.top, "runner_up": r.runner_up,
                         "needed": r.needed,
                         "text": r.text(out, method, budget_key, index, unit)}
    rows = [{"output": out, "parameter": name, **{k: float(v[j]) for k, v in idx.items()}}
            for out, idx in indices.items() for j, name in enumerate(space.names)]
    from .store import write_csv

    write_csv(outdir / "sensitivity.csv", rows, ["output", "parameter", *INDEX_COLUMNS[method]])
    summary = {"method": method, **budget, "runs": len(runs), "failed_runs": n_failed,
               "seed": seed, "conf_level": conf_level, "robust": robust,
               "space": space.describe(), "indices": rows, "resolution": resolved}
    atomic_write(outdir / "sensitivity_summary.json", json.dumps(summary, indent=2))
    plot_indices(indices, method, space.names, conf_level, len(runs), n_failed,
                 outdir / "sensitivity.png", model=model_of(base))
    return summary


@dataclass(frozen=True)
class _Evaluate:
    """The evaluation of a sample ``(index, design)`` (picklable)."""

    robust: int | None

    def __call__(self, item: tuple[int, HopperParams]) -> Any:
        return evaluate(item[1], self.robust)


def plot_indices(indices: Mapping[str, Mapping[str, np.ndarray]], method: str,
                 names: Sequence[str], conf_level: float, runs: int, failed: int,
                 path: Path, model: str = "") -> Path:
    """One panel per output: Morris μ* (and σ) or Sobol S1 and ST per parameter, with their
    ``conf_level`` intervals as error bars; ``model``: the model of the runs, in the title."""
    from .plots import figure

    fig = figure(figsize=(4.2 * len(indices), 4.2))
    axes = np.atleast_1d(fig.subplots(1, len(indices)))
    x = np.arange(len(names))
    for ax, (out, idx) in zip(axes, indices.items(), strict=True):
        if method == "morris":
            unit = OUTPUTS[out].rsplit("[", 1)[-1].rstrip("]")
            ax.bar(x - 0.2, idx["mu_star"], 0.4, yerr=idx["mu_star_conf"], capsize=3,
                   label="μ* (mean |elementary effect|)")
            ax.bar(x + 0.2, idx["sigma"], 0.4, color="C2", alpha=0.7,
                   label="σ (spread: interactions)")
            ax.set_ylabel(f"Morris index [{unit}]")
        else:
            ax.bar(x - 0.2, idx["S1"], 0.4, yerr=idx["S1_conf"], capsize=3,
                   label="first order S1")
            ax.bar(x + 0.2, idx["ST"], 0.4, yerr=idx["ST_conf"], capsize=3, label="total ST")
            ax.set_ylabel("Sobol index [-]")
        ax.set_xticks(x, [n.split(".")[-1] for n in names], rotation=30, ha="right")
        ax.set_title(OUTPUTS.get(out, out), fontsize="medium")
        ax.axhline(0.0, color="0.6", lw=0.8)
        ax.grid(True, axis="y", alpha=0.3)
        ax.legend(fontsize="small")
    what = "Morris screening" if method == "morris" else "Sobol indices"
    fig.suptitle(f"{what} ({runs} runs, {failed} failed; bars: {100 * conf_level:.0f} %"
                 " intervals" + (f"; model={model})" if model else ")"))
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    return path
