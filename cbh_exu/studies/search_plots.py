"""Plots of a search (PNG with matplotlib, interactive HTML with plotly), gait shown in each.

- ``search_history``: speed [m/s] of every trial against its number, feasible trials coloured by
  gait (1:1 hop, other hop, shuffle), infeasible ones (fell, failed, yielded, gait limits) grey,
  the best feasible speed so far as a line;
- ``search_parallel``: parallel coordinates of the box's parameters (bottom = lower bound, top =
  upper bound, log axes where the box is log) and of the gait and stress: lift height [mm], slide
  share, stress ratio, speed; feasible trials coloured by speed, the best one thick;
- ``search_importance``: parameter importances (Optuna's fANOVA, seeded) for the score, the lift
  height and the peak bending stress.

The HTML files share one ``plotly.min.js`` written next to them (viewable offline).
"""

from __future__ import annotations

import logging
import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ..analysis.metrics import metric_label

log = logging.getLogger(__name__)

GAIT_STYLE = {"hop_1to1": ("C0", "o", "1:1 hop"), "hop_other": ("C1", "^", "other hop"),
              "shuffle": ("C2", "s", "shuffle")}
#: gait/stress axes of the parallel-coordinates plot: key, label, scale to the shown unit
GAIT_AXES = (("lift_height_median", "lift height [mm]", 1e3),
             ("slide_share", "slide share [-]", 1.0), ("stress_ratio", "stress ratio [-]", 1.0),
             ("speed", "speed [m/s]", 1.0))


def _f(v: Any) -> float:
    try:
        return float(v)
    except (TypeError, ValueError):
        return math.nan


def _plotly() -> Any:
    try:
        import plotly.graph_objects as go
    except ImportError:  # pragma: no cover -- the 'search' extra installs plotly
        log.warning("plotly is not installed: no HTML plots (pip install plotly)")
        return None
    return go


def _html(fig: Any, path: Path) -> Path:
    fig.write_html(str(path), include_plotlyjs="directory", full_html=True)
    return path


def plot_history(rows: Sequence[dict[str, Any]], title: str, path: Path) -> Path:
    from .plots import figure

    fig = figure(figsize=(7.0, 4.2))
    ax = fig.subplots()
    num = np.array([r["number"] for r in rows])
    speed = np.array([_f(r.get("speed")) for r in rows])
    feas = np.array([bool(r.get("feasible")) for r in rows])
    for gait, (color, marker, label) in GAIT_STYLE.items():
        sel = feas & np.array([r.get("gait") == gait for r in rows])
        if sel.any():
            ax.plot(num[sel], speed[sel], marker, color=color, ms=5, ls="none", label=label)
    bad = ~feas
    if bad.any():
        ax.plot(num[bad], np.nan_to_num(speed[bad]), "x", color="0.6", ms=5, ls="none",
                label="infeasible (fell, failed, yielded, gait limit)")
    best = np.maximum.accumulate(np.where(feas & np.isfinite(speed), speed, -np.inf))
    ok = np.isfinite(best)
    if ok.any():
        ax.step(num[ok], best[ok], where="post", color="k", lw=1.5, label="best feasible so far")
    ax.axhline(0.0, color="0.8", lw=0.8)
    ax.set_xlabel("trial number [-]")
    ax.set_ylabel(metric_label("speed"))
    ax.set_title(title)
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize="small", loc="lower right")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    return path


def _axes(rows: Sequence[dict[str, Any]], space: Any) -> list[tuple[str, np.ndarray, Any]]:
    """(label, values scaled to [0, 1], (low, high, log) of the shown unit) per axis."""
    out = []
    for d in space.dims:
        vals = np.array([d.to_unit(_f(r.get(d.path))) for r in rows])
        out.append((f"{d.path}", vals, (d.low, d.high, d.log)))
    for key, label, scale in GAIT_AXES:
        v = np.array([_f(r.get(key)) * scale for r in rows])
        fin = v[np.isfinite(v)]
        lo, hi = (float(fin.min()), float(fin.max())) if fin.size else (0.0, 1.0)
        if hi <= lo:
            hi = lo + 1.0
        out.append((label, (v - lo) / (hi - lo), (lo, hi, False)))
    return out


def plot_parallel(rows: Sequence[dict[str, Any]], space: Any, best: dict[str, Any] | None,
                  title: str, path: Path) -> Path:
    from matplotlib import cm, colors

    from .plots import figure

    axes = _axes(rows, space)
    fig = figure(figsize=(max(8.0, 1.2 * len(axes)), 4.6))
    ax = fig.subplots()
    x = np.arange(len(axes))
    ys = np.stack([a[1] for a in axes], axis=1)
    feas = np.array([bool(r.get("feasible")) for r in rows])
    speed = np.array([_f(r.get("speed")) for r in rows])
    for y in ys[~feas]:
        ax.plot(x, y, color="0.85", lw=0.6, zorder=1)
    fin = speed[feas & np.isfinite(speed)]
    norm = colors.Normalize(float(fin.min()) if fin.size else 0.0,
                            float(fin.max()) if fin.size else 1.0)
    cmap = cm.viridis
    for y, v in sorted(zip(ys[feas], speed[feas], strict=True), key=lambda t: t[1]):
        ax.plot(x, y, color=cmap(norm(v)), lw=0.9, alpha=0.8, zorder=2)
    if best is not None:
        i = next(k for k, r in enumerate(rows) if r["number"] == best["number"])
        ax.plot(x, ys[i], color="red", lw=2.5, zorder=3, label=f"best (trial {best['number']})")
        ax.legend(fontsize="small", loc="upper right")
    for k, (_, _, (lo, hi, lg)) in enumerate(axes):
        ax.axvline(k, color="k", lw=0.8)
        ax.text(k, -0.04, f"{lo:.3g}", ha="center", va="top", fontsize=7)
        ax.text(k, 1.04, f"{hi:.3g}" + (" (log)" if lg else ""), ha="center", va="bottom",
                fontsize=7)
    ax.set_xticks(x, [a[0] for a in axes], rotation=25, ha="right", fontsize=8)
    ax.set_yticks([])
    ax.set_ylim(-0.12, 1.12)
    sm = cm.ScalarMappable(norm=norm, cmap=cmap)
    fig.colorbar(sm, ax=ax, label="speed of feasible trials [m/s]")
    ax.set_title(f"{title}: parameters (box bounds) and gait; grey = infeasible")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    return path


IMPORTANCE_TARGETS = (("value", "score (speed; penalty if infeasible)"),
                      ("lift_height_median", "lift height"),
                      ("max_bending_stress", "peak bending stress"))


def importances(rows: Sequence[dict[str, Any]], space: Any, seed: int = 0
                ) -> dict[str, dict[str, float]]:
    """fANOVA importances (normalized to sum 1) of the box's parameters per target; targets with
    fewer than 4 finite trials are left out."""
    import optuna
    from optuna.distributions import FloatDistribution
    from optuna.importance import FanovaImportanceEvaluator

    dists = {d.path: FloatDistribution(d.low, d.high, log=d.log) for d in space.dims}
    out: dict[str, dict[str, float]] = {}
    for key, label in IMPORTANCE_TARGETS:
        good = [r for r in rows if math.isfinite(_f(r.get(key)))
                and (key == "value" or r.get("ok", True))]
        if len(good) < 4 or len({_f(r[key]) for r in good}) < 2:
            continue
        study = optuna.create_study(direction="maximize")
        study.add_trials([optuna.trial.create_trial(
            params={k: float(r[k]) for k in space.names}, distributions=dists,
            value=_f(r[key])) for r in good])
        out[label] = optuna.importance.get_param_importances(
            study, evaluator=FanovaImportanceEvaluator(seed=seed))
    return out


def plot_importance(imp: dict[str, dict[str, float]], space: Any, title: str, path: Path
                    ) -> Path:
    from .plots import figure

    fig = figure(figsize=(7.0, 0.5 * len(space) + 2.0))
    ax = fig.subplots()
    names = space.names
    h = 0.8 / max(1, len(imp))
    for k, (label, vals) in enumerate(imp.items()):
        ax.barh(np.arange(len(names)) + k * h, [vals.get(n, 0.0) for n in names], height=h,
                label=label)
    ax.set_yticks(np.arange(len(names)) + 0.4 - h / 2, names)
    ax.invert_yaxis()
    ax.set_xlabel("importance (fANOVA, share of variance) [-]")
    ax.set_title(title)
    ax.grid(True, axis="x", alpha=0.3)
    if imp:
        ax.legend(fontsize="small", loc="lower right")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    return path


def html_plots(rows: Sequence[dict[str, Any]], space: Any, imp: dict[str, dict[str, float]],
               title: str, outdir: Path) -> dict[str, Path]:
    go = _plotly()
    if go is None:
        return {}
    files = {}
    hover = [f"trial {r['number']}<br>gait {r.get('gait')}<br>feasible {bool(r.get('feasible'))}"
             + "".join(f"<br>{k} = {_f(r.get(k)):.4g}" for k in space.names)
             + f"<br>stress {_f(r.get('max_bending_stress')) / 1e6:.1f} MPa" for r in rows]
    fig = go.Figure()
    for gait, (_, _, label) in {**GAIT_STYLE, "infeasible": (None, None, "infeasible")}.items():
        sel = [i for i, r in enumerate(rows) if (not r.get("feasible")) == (gait == "infeasible")
               and (gait == "infeasible" or r.get("gait") == gait)]
        if sel:
            fig.add_scatter(x=[rows[i]["number"] for i in sel],
                            y=[_f(rows[i].get("speed")) for i in sel], mode="markers",
                            name=label, text=[hover[i] for i in sel], hoverinfo="text")
    fig.update_layout(title=f"{title}: history", xaxis_title="trial number [-]",
                      yaxis_title="speed [m/s]")
    files["history_html"] = _html(fig, outdir / "search_history.html")
    dims = [{"label": d.path, "values": [_f(r.get(d.path)) for r in rows],
             "range": [d.low, d.high]} for d in space.dims]
    dims += [{"label": label, "values": [_f(r.get(key)) * scale for r in rows]}
             for key, label, scale in GAIT_AXES]
    color = [_f(r.get("speed")) if r.get("feasible") else math.nan for r in rows]
    fin = [c for c in color if math.isfinite(c)]
    lo = min(fin) if fin else 0.0
    fig = go.Figure(go.Parcoords(dimensions=dims, line={
        "color": [c if math.isfinite(c) else lo for c in color], "colorscale": "Viridis",
        "showscale": True, "colorbar": {"title": "speed [m/s]"}}))
    fig.update_layout(title=f"{title}: parameters and gait (colour: speed; infeasible at the"
                            " lowest colour)")
    files["parallel_html"] = _html(fig, outdir / "search_parallel.html")
    fig = go.Figure()
    for label, vals in imp.items():
        fig.add_bar(y=space.names, x=[vals.get(n, 0.0) for n in space.names], name=label,
                    orientation="h")
    fig.update_layout(title=f"{title}: parameter importances (fANOVA)",
                      xaxis_title="importance [-]", barmode="group")
    files["importance_html"] = _html(fig, outdir / "search_importance.html")
    return files


def plot_search(res: Any, study: Any = None) -> dict[str, Path]:
    """Every plot of a :class:`~cbh_exu.studies.search.SearchResult` (module docstring)."""
    s, out, rows = res.settings, res.outdir, res.rows
    title = f"search {s.sampler} (seed {s.seed}, {len(rows)} trials)"
    files = {"history": plot_history(rows, title, out / "search_history.png"),
             "parallel": plot_parallel(rows, s.space, res.best, title,
                                       out / "search_parallel.png")}
    try:
        imp = importances(rows, s.space, s.seed)
    except Exception as exc:  # noqa: BLE001 -- a degenerate study: no importances, no crash
        log.warning("no parameter importances: %s", exc)
        imp = {}
    files["importance"] = plot_importance(imp, s.space, f"{title}: parameter importances",
                                          out / "search_importance.png")
    files.update(html_plots(rows, s.space, imp, title, out))
    return files
