"""Plots of a search, drawn by ``optuna.visualization`` (HTML, plotly) and its matplotlib twin.

- ``search_history``: Optuna's optimization history of the study: the speed [m/s] of every trial
  that ran, infeasible ones (fell, yielded, gait limits: the trial's Optuna constraints) apart,
  the best feasible speed so far as a line;
- ``search_parallel``: Optuna's parallel coordinates of the box's parameters (log axes where the
  box is log) and of the gait and stress (lift height [mm], slide share, stress ratio, the gait),
  every axis with its unit, coloured by the speed, infeasible trials grey;
- ``search_importance``: Optuna's parameter importances (fANOVA, seeded with ``task.seed``) of
  the box's parameters for the speed, the lift height and the peak bending stress.

The parallel coordinates and the importances are drawn from a *view* of the study
(:func:`view_study`, in memory): the same trials with unit-labelled names and the gait metrics as
axes (Optuna draws parameters and objectives only). ``search_plots.html`` holds every figure in
one file that loads plotly.js from its CDN (about 0.1 MB instead of the 4.8 MB of an embedded
plotly.js in each run folder; the file works wherever it is moved, with a network): offline, the
PNGs and ``optuna-dashboard`` (which ships its own scripts) show the same study.
"""

from __future__ import annotations

import contextlib
import html
import io
import logging
import math
import warnings
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import Any

from ..analysis.metrics import metric_label
from ..files import atomic_write
from ..params import GROUP_CLASSES
from ..params.facts import fact

log = logging.getLogger(__name__)

#: gait and stress axes of the parallel coordinates: (metric, label with unit, scale to it)
GAIT_AXES = (("lift_height_median", "lift height [mm]", 1e3),
             ("slide_share", "slide share [-]", 1.0),
             ("stress_ratio", "stress ratio [-]", 1.0))
GAIT_AXIS = "gait"
#: the objectives of the importance view: (metric, label with unit, scale, direction)
IMPORTANCE_TARGETS = (("speed", "speed [m/s]", 1.0, "maximize"),
                      ("lift_height_median", "lift height [mm]", 1e3, "maximize"),
                      ("max_bending_stress", "peak bending stress [MPa]", 1e-6, "minimize"))


def param_label(path: str) -> str:
    """``design.thickness [m]``: a box parameter with its unit from the parameter's facts."""
    group, key = path.split(".", 1)
    try:
        unit = fact(GROUP_CLASSES[group], key).unit or "-"
    except KeyError:
        unit = "-"
    return f"{path} [{unit}]"


def _f(v: Any) -> float:
    try:
        return float(v)
    except (TypeError, ValueError):
        return math.nan


@contextlib.contextmanager
def _quiet() -> Iterator[None]:
    """Optuna's plotting functions are experimental (a warning per call): silence that."""
    import optuna

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", optuna.exceptions.ExperimentalWarning)
        yield


def view_study(rows: Sequence[dict[str, Any]], space: Any) -> Any:
    """The parallel-coordinates view (module docstring): an in-memory study of the trials that
    ran (a speed), box parameters and gait axes named with their units, their constraints."""
    import optuna
    from optuna.distributions import CategoricalDistribution, FloatDistribution

    from .study import METRIC_NAME

    dists: dict[str, Any] = {param_label(d.path): FloatDistribution(d.low, d.high, log=d.log)
                             for d in space.dims}
    ran = [r for r in rows if math.isfinite(_f(r.get("value")))]
    for key, label, scale in GAIT_AXES:
        vals = [_f(r.get(key)) * scale for r in ran if math.isfinite(_f(r.get(key)))]
        lo, hi = (min(vals), max(vals)) if vals else (0.0, 1.0)
        dists[label] = FloatDistribution(lo, hi if hi > lo else lo + 1.0)
    gaits = sorted({str(r.get("gait")) for r in ran}) or ["undefined"]
    dists[GAIT_AXIS] = CategoricalDistribution(gaits)
    study = optuna.create_study(direction="maximize")
    with _quiet():
        study.set_metric_names([METRIC_NAME])
    trials = []
    for r in ran:
        params = {param_label(d.path): float(r[d.path]) for d in space.dims}
        params.update({label: _f(r.get(key)) * scale for key, label, scale in GAIT_AXES
                       if math.isfinite(_f(r.get(key)))})
        params[GAIT_AXIS] = str(r.get("gait"))
        feasible = bool(r.get("feasible"))
        trials.append(optuna.trial.create_trial(
            params=params, distributions={k: dists[k] for k in params}, value=_f(r["value"]),
            constraints={"violation": 0.0 if feasible else max(_f(r.get("violation")), 1e-12)}))
    study.add_trials(trials)
    return study


def importance_study(rows: Sequence[dict[str, Any]], space: Any) -> Any | None:
    """The importance view: a multi-objective in-memory study (speed, lift height, peak stress,
    :data:`IMPORTANCE_TARGETS`) of the trials where all three are finite; None below 4 trials
    or when a target does not vary."""
    import optuna
    from optuna.distributions import FloatDistribution

    dists = {param_label(d.path): FloatDistribution(d.low, d.high, log=d.log)
             for d in space.dims}
    good = [r for r in rows if all(math.isfinite(_f(r.get(k))) for k, *_ in IMPORTANCE_TARGETS)]
    if len(good) < 4 or any(len({_f(r.get(k)) for r in good}) < 2
                            for k, *_ in IMPORTANCE_TARGETS):
        return None
    study = optuna.create_study(directions=[t[3] for t in IMPORTANCE_TARGETS])
    with _quiet():
        study.set_metric_names([t[1] for t in IMPORTANCE_TARGETS])
    study.add_trials([optuna.trial.create_trial(
        params={param_label(d.path): float(r[d.path]) for d in space.dims}, distributions=dists,
        values=[_f(r.get(k)) * scale for k, _, scale, _ in IMPORTANCE_TARGETS]) for r in good])
    return study


def _figures(res: Any, study: Any, backend: Any) -> dict[str, Any]:
    """The figures of :mod:`optuna.visualization` (``backend``: it or its ``matplotlib``)."""
    from optuna.importance import FanovaImportanceEvaluator

    from .study import METRIC_NAME

    s, rows = res.settings, res.rows
    out: dict[str, Any] = {}
    with _quiet():
        out["history"] = backend.plot_optimization_history(study, target_name=METRIC_NAME)
        view = view_study(rows, s.space)
        if view.trials:
            names = [param_label(d.path) for d in s.space.dims]
            names += [label for _, label, _ in GAIT_AXES] + [GAIT_AXIS]
            # an axis on which every trial has the same value says nothing (and has no range)
            varied = [n for n in names
                      if len({t.params[n] for t in view.trials if n in t.params}) > 1]
            if varied:
                out["parallel"] = backend.plot_parallel_coordinate(
                    view, params=varied, target_name=METRIC_NAME)
        imp = importance_study(rows, s.space)
        if imp is not None:
            try:
                out["importance"] = backend.plot_param_importances(
                    imp, evaluator=FanovaImportanceEvaluator(seed=s.seed))
            except (ValueError, RuntimeError) as exc:  # a degenerate study: no importances
                log.warning("no parameter importances: %s", exc)
    return out


def write_html(res: Any, figures: dict[str, Any], path: Path) -> Path:
    """All plotly ``figures`` in one HTML file, plotly.js from its CDN (module docstring)."""
    s, b = res.settings, res.best
    best = (f"best feasible trial {b['number']}: {metric_label('speed')} {b['speed']:.4g}"
            if b else "no feasible design")
    parts = []
    for i, (name, fig) in enumerate(figures.items()):
        fig.update_layout(title=f"{name}: search {s.sampler} (seed {s.seed}, {len(res.rows)}"
                                f" trials)")
        parts.append(fig.to_html(full_html=False, include_plotlyjs="cdn" if i == 0 else False))
    title = html.escape(f"task=search {s.sampler}, seed {s.seed}: {len(res.rows)} trials; {best}")
    text = (f"<!DOCTYPE html>\n<html><head><meta charset=\"utf-8\"><title>{title}</title></head>"
            f"<body><h3>{title}</h3>\n" + "\n".join(parts) + "\n</body></html>\n")
    return atomic_write(path, text)


def plot_search(res: Any, study: Any) -> dict[str, Path]:
    """Every plot of a :class:`~cbh_exu.studies.search.SearchResult` (module docstring)."""
    import matplotlib.pyplot as plt  # Optuna's matplotlib plots draw through pyplot
    import optuna.visualization as vis
    import optuna.visualization.matplotlib as vis_mpl

    out = res.outdir
    files: dict[str, Path] = {}
    s = res.settings
    for name, ax in _figures(res, study, vis_mpl).items():
        fig = getattr(ax, "figure", None) or ax.flat[0].figure
        fig.suptitle(f"search {s.sampler} (seed {s.seed}, {len(res.rows)} trials)",
                     fontsize="small")
        n_axes = len(res.settings.space) + len(GAIT_AXES) + 2 if name == "parallel" else 5
        fig.set_size_inches(max(7.0, 1.3 * n_axes + 1.5), 5.0)
        fig.tight_layout()
        buf = io.BytesIO()
        fig.savefig(buf, format="png", dpi=120)
        plt.close(fig)
        files[name] = atomic_write(out / f"search_{name}.png", buf.getvalue())
    figs = _figures(res, study, vis)
    if figs:
        files["html"] = write_html(res, figs, out / "search_plots.html")
    return files
