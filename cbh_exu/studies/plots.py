"""Plots and the rows' summary of a sweep: speed versus ε, the best point, the edge of the range.

:func:`plot_on` draws one sweep on a matplotlib axis (successful points joined, fallen ones open,
failed ones x, the best one a star; a failed point breaks the line, and a point without a speed
is marked at the bottom of the axis, not drawn at 0); :func:`plot_sweep` writes
``speed_vs_eps.png``; :func:`plot_optimize` draws every stage of task=optimize into
``optimize.png``. The x axis is the swept value with its SI unit (value tasks, e.g.
``design.omega [rad/s]``) or ε with what ε = 1 is (the base design of a sweep, the previous
stage's best in task=optimize). A best point at the first or last of three or more ε
(:func:`edge_of_range`) is labelled so: the optimum may lie beyond the range. Rows are dicts of
strings, as ``results.csv`` holds them.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ..analysis.metrics import metric_label
from ..params import parameter_facts
from .task_spec import TaskSpec

__all__ = ["best_row", "design_label", "edge_of_range", "eps_axis_label", "eps_text", "figure",
           "optimize_figure", "param_unit", "plot_on", "plot_optimize", "plot_sweep"]

#: what ε = 1 is in the sweeps of task=optimize (each stage starts from the previous best)
OPTIMIZE_BASE_LABEL = "previous stage's best"


def _float(v: Any) -> float:
    try:
        return float(v)
    except (TypeError, ValueError):
        return math.nan


def best_row(rows: Sequence[Mapping[str, Any]]) -> dict[str, Any] | None:
    """The fastest row with success == 1 (None when no point succeeded)."""
    ok = [r for r in rows if str(r.get("success")) == "1" and math.isfinite(_float(r["speed"]))]
    return dict(max(ok, key=lambda r: _float(r["speed"]))) if ok else None


def edge_of_range(rows: Sequence[Mapping[str, Any]], best: Mapping[str, Any] | None) -> str:
    """'lower' or 'upper' when ``best`` is at that end of the rows' ε range (3 or more points).

    The optimum of such a sweep may lie beyond its range: widen or move the range to see it.
    """
    eps = sorted({_float(r["eps"]) for r in rows if math.isfinite(_float(r["eps"]))})
    if best is None or len(eps) < 3:
        return ""
    b = _float(best["eps"])
    return "lower" if b == eps[0] else "upper" if b == eps[-1] else ""



def param_unit(path: str) -> str:
    """The SI unit of a parameter path (``design.omega`` → ``rad/s``; '' when not known or
    dimensionless), from the parameters' facts."""
    found = parameter_facts().get(path)
    unit = found[1].unit if found else ""
    return "" if unit == "-" else unit


def eps_axis_label(task: TaskSpec, base_label: str = "base design") -> str:
    """The x-axis label of a sweep: the swept value with its unit, or ε with what ε = 1 is."""
    if task.mode == "value":
        unit = param_unit(task.parameter or "")
        return f"{task.parameter} [{unit}] (swept value)" if unit else f"{task.parameter}"
    return f"ε (scale factor, 1 = {base_label})"


def eps_text(task: TaskSpec, eps: float) -> str:
    """``design.omega=20 rad/s`` for a value task, ``eps=1.1`` for a scale task."""
    if task.mode == "value":
        unit = param_unit(task.parameter or "")
        return f"{task.parameter}={eps:.4g}" + (f" {unit}" if unit else "")
    return f"eps={eps:.4g}"


def figure(**kwargs: Any) -> Any:
    """A matplotlib Figure on an Agg canvas: draws without pyplot or a global backend change."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(**kwargs)
    FigureCanvasAgg(fig)
    return fig


def design_label(p: Any, *, model: bool = True) -> str:
    """One line naming a run's design for plot titles: shape and size, beam section, material,
    offset, ω and (``model``) the beam model, in SI units (mm for the section)."""
    d = p.design
    if d.shape == "ellipse":
        shape = f"ellipse a/2 = {d.depth:.4g} m, b = {d.height:.4g} m"
    elif d.shape == "circle":
        shape = f"circle R = {d.radius:.4g} m"
    elif d.shape in ("ellipse_trim", "triangle"):
        shape = (f"{d.shape} length {d.total_length:.4g} m to ({d.end_x:.4g}, {d.end_z:.4g}) m")
    else:
        shape = f"polyline of {len(d.points)} points"
    material = (d.material if d.youngs_modulus is None and d.density is None
                else f"E = {d.E:.3g} Pa, rho = {d.rho:.4g} kg/m^3")
    parts = [shape, f"t = {d.thickness * 1e3:.3g} mm, w = {d.width * 1e3:.3g} mm", material]
    if d.offset_angle:
        parts.append(f"offset {d.offset_angle:.4g} rad")
    parts.append(f"ω = {d.omega:.4g} rad/s")
    if model:
        parts.append(f"{p.beam.kind} N = {p.beam.n_elements}")
    return ", ".join(parts)


def _rows_xy(rows: Sequence[Mapping[str, Any]]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    eps = np.array([_float(r["eps"]) for r in rows])
    speed = np.array([_float(r["speed"]) for r in rows])
    succ = np.array([int(_float(r["success"])) if math.isfinite(_float(r["success"])) else -1
                     for r in rows])
    return eps, speed, succ


#: [axes fraction] height of the marks of points without a speed: on the bottom spine
NO_SPEED_Y = 0.0


def _with_gaps(x: np.ndarray, y: np.ndarray, gaps: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``x, y`` (sorted by x) with a NaN between two points that a ``gaps`` value lies between,
    so that a joined line breaks there instead of bridging a failed point."""
    if len(x) < 2 or len(gaps) == 0:
        return x, y
    xs, ys = [x[0]], [y[0]]
    for i in range(1, len(x)):
        if np.any((gaps > x[i - 1]) & (gaps < x[i])):
            xs.append(0.5 * (x[i - 1] + x[i]))
            ys.append(np.nan)
        xs.append(x[i])
        ys.append(y[i])
    return np.array(xs), np.array(ys)


def _no_speed(ax: Any, x: np.ndarray, marker: str, color: str, label: str, **kw: Any) -> None:
    """Points without a speed: marks on the bottom spine (x in data, y in axes fraction: they do
    not stretch the speed axis to a made-up 0) and a dotted line through the plot at each."""
    ax.plot(x, np.full(len(x), NO_SPEED_Y), marker, color=color, label=label,
            transform=ax.get_xaxis_transform(), clip_on=False, **kw)
    for xi in x:
        ax.axvline(xi, color=color, ls=":", lw=1.0, alpha=0.7)


def plot_on(ax: Any, task: TaskSpec, rows: Sequence[Mapping[str, Any]], title: str = "", *,
            base_label: str = "base design", series: Sequence[str] = ()) -> None:
    """Speed versus eps on ``ax``: successful points joined, fallen ones open, failed ones x.

    ``base_label`` names what ε = 1 is (scale tasks); ``series`` are columns whose values split
    the rows into separately joined lines (rows of jobs with different configs). The line of
    successful points breaks at a failed point; a point without a speed (NaN: most failed ones)
    is marked at the bottom of the axis with a dotted line, not drawn at speed 0. A best point
    at the edge of the range is labelled so (the optimum may lie beyond it).
    """
    eps, speed, succ = _rows_xy(rows)
    ok = succ == 1
    has_speed = np.isfinite(speed)
    groups: dict[tuple, list[int]] = {}
    for i, r in enumerate(rows):
        groups.setdefault(tuple(str(r.get(c, "")) for c in series), []).append(i)
    for g, (values, idx) in enumerate(sorted(groups.items())):
        member = np.zeros(len(rows), bool)
        member[idx] = True
        sel = member & ok
        label = ("success" if not series else
                 "success, " + ", ".join(f"{c}={v}" for c, v in zip(series, values, strict=True)))
        order = np.argsort(eps[sel], kind="stable")
        x, y = _with_gaps(eps[sel][order], speed[sel][order], eps[member & (succ == -1)])
        ax.plot(x, y, "o-", color=f"C{[0, 2, 4, 5, 6, 7][g % 6]}", label=label)
    fell = succ == 0
    if np.any(fell & has_speed):
        ax.plot(eps[fell & has_speed], speed[fell & has_speed], "o", mfc="none", color="C1",
                label="fell (speed up to the fall)")
    if np.any(fell & ~has_speed):
        _no_speed(ax, eps[fell & ~has_speed], "o", "C1", "fell, no speed (marked at the axis)",
                  mfc="none")
    failed = succ == -1
    if np.any(failed & has_speed):
        ax.plot(eps[failed & has_speed], speed[failed & has_speed], "x", color="C3", ms=9, mew=2,
                label="failed (-1)")
    if np.any(failed & ~has_speed):
        _no_speed(ax, eps[failed & ~has_speed], "x", "C3", "failed (-1), no speed (a gap)",
                  ms=9, mew=2)
    best = best_row(rows)
    edge = edge_of_range(rows, best)
    if best:
        bx, by = _float(best["eps"]), _float(best["speed"])
        ax.plot([bx], [by], "*", color="gold", ms=16, mec="k",
                label=f"best: {eps_text(task, bx)}" + (f" ({edge} edge)" if edge else ""))
    ax.axhline(0.0, color="0.7", lw=0.8)
    ax.set_xlabel(eps_axis_label(task, base_label))
    ax.set_ylabel(metric_label("speed"))
    head = title or f"task {task.name}"
    if edge:  # in the title, where it cannot cover a point
        head += f"\nbest at the {edge} edge of the range: optimum beyond?"
    ax.set_title(head, fontsize="medium" if not edge else "small",
                 color="C3" if edge else "black")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize="x-small" if series else "small", loc="best")


def plot_sweep(task: TaskSpec, rows: Sequence[Mapping[str, Any]], path: str | Path, *,
               series: Sequence[str] = (), base_label: str = "base design",
               title: str = "") -> Path:
    """``speed_vs_eps.png`` of one sweep (see :func:`plot_on`)."""
    fig = figure(figsize=(6.4, 4.2))
    plot_on(fig.subplots(), task, rows, title, series=series, base_label=base_label)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    return Path(path)


def plot_optimize(res: Any, path: Path) -> Path:
    """``optimize.png``: a panel per stage (``res``: :class:`.optimize.OptimizeResult`)."""
    optimize_figure(res).savefig(path, dpi=110)
    return path


def optimize_figure(res: Any) -> Any:
    """The figure of :func:`plot_optimize` (ε = 1 is the previous stage's best in every panel)."""
    n = max(1, len(res.sweeps))
    cols = min(n, 4)
    nrows = math.ceil(n / cols)
    fig = figure(figsize=(4.2 * cols, 3.4 * nrows))
    axes = fig.subplots(nrows, cols, squeeze=False)
    for i, sw in enumerate(res.sweeps):
        st = res.stages[i + 1]
        plot_on(axes.flat[i], sw.task, sw.rows,
                f"{st['stage']}. {sw.task.name}" + ("" if st["accepted"] else " (kept)"),
                base_label=OPTIMIZE_BASE_LABEL)
    for ax in list(axes.flat)[n:]:
        ax.axis("off")
    fig.suptitle(f"optimize: speed {res.initial_speed:.4g} → {res.final_speed:.4g} m/s")
    fig.tight_layout()
    return fig
