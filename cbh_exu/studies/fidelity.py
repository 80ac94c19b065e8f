"""Rigid chain versus flexible beam: one design with every beam model (``task=fidelity``).

For the design of the run's parameters, every model of the list — each registered beam kind
(:func:`cbh_exu.beams.registry.beam_kinds`: the report's rigid chain, the Hencky chain, ANCF, and
any chain registered there) at several N — is analysed as a structure
(:mod:`cbh_exu.analysis.structure`: linear stiffness of the head centre with the foot clamped, the
first eigenfrequencies of the clamped robot with head and locked rotor) and simulated
(:func:`cbh_exu.simulation.run.simulate`: forward speed, hop height, success, wall time).

``compare(params, ...)`` returns one dict per model (the rows of ``fidelity.csv``);
``run_from_config(cfg, params, outdir)`` is the CLI entry (``python -m cbh_exu task=fidelity``,
keys in ``conf/task/fidelity.yaml``) and writes ``fidelity.csv`` and ``fidelity_*.png``.

The element counts of a kind are the task key :func:`count_key` (``rigid_chain`` → ``rigid_n``,
``hencky_chain`` → ``hencky_n``, ``ancf`` → ``ancf_n``; a new kind ``foo_chain`` → ``foo_n``,
e.g. ``+task.foo_n=[8,16]``); without it a kind runs at its record's ``fidelity_counts``
(:mod:`cbh_exu.beams.registry`).
"""

from __future__ import annotations

import logging
import math
import time
from collections.abc import Sequence
from functools import partial
from pathlib import Path
from typing import Any

from ..analysis.metrics import METRICS, metric_label
from ..beams.registry import CHAIN_COUNTS, beam_kinds, beam_label, fidelity_counts
from ..evaluate import evaluate, failed_metrics
from ..params import HopperParams
from . import pool
from .store import write_csv as store_write_csv

log = logging.getLogger(__name__)

#: the structure columns of fidelity.csv (stiffness [N/m] of the head with the foot clamped,
#: eigenfrequencies [Hz] of the clamped robot, ω over the first one, the analysis' wall time [s])
STRUCTURE_FIELDS = ("k_xx", "k_zz", "k_xz", "f1_hz", "f2_hz", "f3_hz", "omega_over_f1",
                    "structure_time")
#: every column of fidelity.csv: the model, its structure, then every metric of METRICS
FIELDS = ("model", "n_elements", *STRUCTURE_FIELDS, *METRICS)


def model_row(p: HopperParams, *, simulate_run: bool = True, n_modes: int = 3,
              robust: int | None = None) -> dict[str, Any]:
    """Structure figures and (``simulate_run``) the evaluation's metrics of one beam model
    (:func:`cbh_exu.evaluate.evaluate`, one start or ``robust`` = K: compare models on the
    median over starts near resonance, where one run is one draw of a distribution)."""
    from ..analysis import structure

    row: dict[str, Any] = {"model": p.beam.kind, "n_elements": p.beam.n_elements,
                           **dict.fromkeys(STRUCTURE_FIELDS, math.nan),
                           **failed_metrics("not simulated (task.simulate=false)")}
    t0 = time.perf_counter()
    try:
        k = structure.stiffness_matrix(p, at="head", head=True)
        row.update(k_xx=float(k[0, 0]), k_zz=float(k[1, 1]), k_xz=float(k[0, 1]))
        f = structure.modes(p, n_modes, head=True).frequencies_hz
        for i in range(min(3, len(f))):
            row[f"f{i + 1}_hz"] = float(f[i])
        row["omega_over_f1"] = p.design.omega / (2 * math.pi * f[0])
    except Exception as exc:  # noqa: BLE001 -- reported in the row
        row["reason"] = f"structure: {exc}"
    row["structure_time"] = time.perf_counter() - t0
    structure_note = row["reason"]
    if simulate_run:
        row.update(evaluate(p, robust).metrics)
        if structure_note and not row["reason"]:
            row["reason"] = structure_note
    return row


def count_key(kind: str) -> str:
    """The task key of ``kind``'s element counts: its first word + ``_n`` (``rigid_n``)."""
    return f"{kind.split('_')[0]}_n"


def default_counts(kind: str) -> tuple[int, ...]:
    """Element counts of ``kind`` when the task does not give them."""
    return fidelity_counts(kind)


def count_keys() -> dict[str, str]:
    """``{task key: beam.kind}`` of every registered kind (``{"rigid_n": "rigid_chain", ...}``)."""
    keys: dict[str, str] = {}
    for kind in beam_kinds():
        other = keys.setdefault(count_key(kind), kind)
        if other != kind:
            raise ValueError(f"beam kinds {other} and {kind} share the fidelity task key"
                             f" task.{count_key(kind)} (its first word + '_n'): rename one")
    return keys


def _counts(rigid_n: Any, hencky_n: Any, ancf_n: Any, more: dict[str, Any]) -> dict[str, Any]:
    """{task key: counts} of the three named keys and ``more`` (further registered kinds)."""
    counts = {"rigid_n": rigid_n, "hencky_n": hencky_n, "ancf_n": ancf_n, **more}
    unknown = [k for k in counts if k not in count_keys()]
    if unknown:
        raise ValueError(f"task.{unknown[0]} names no beam model (keys: "
                         f"{', '.join('task.' + k for k in count_keys())})")
    return counts


def model_list(rigid_n: Sequence[int] = CHAIN_COUNTS, hencky_n: Sequence[int] = CHAIN_COUNTS,
               ancf_n: Sequence[int] = (4, 8, 16),
               **more: Sequence[int]) -> list[tuple[str, int]]:
    """(beam.kind, N) of every model, in the registry's order of the kinds; ``more``: the
    counts of further registered kinds by their task key (:func:`count_key`)."""
    counts = _counts(rigid_n, hencky_n, ancf_n, more)
    return [(kind, int(n)) for key, kind in count_keys().items() for n in counts.get(key, ())]


def compare(params: HopperParams, rigid_n: Sequence[int] = CHAIN_COUNTS,
            hencky_n: Sequence[int] = CHAIN_COUNTS,
            ancf_n: Sequence[int] = (4, 8, 16), *, t_end: float | None = None,
            simulate_runs: bool = True, progress: bool = False, robust: int | None = None,
            workers: int | None = None, **more: Sequence[int]) -> list[dict[str, Any]]:
    """One row per (model, N) for the design of ``params`` (see :data:`FIELDS`), the models on
    the one pool; ``more``: the element counts of further registered beam kinds by task key
    (:func:`count_key`)."""
    models = [_model_params(params, kind, n, t_end)
              for kind, n in model_list(rigid_n, hencky_n, ancf_n, **more)]
    rows = pool.map(partial(model_row, simulate_run=simulate_runs, robust=robust), models,
                    workers=workers, progress="fidelity" if progress else None)
    out = []
    for p, row in zip(models, rows, strict=True):
        if isinstance(row, pool.Lost):
            row = {"model": p.beam.kind, "n_elements": p.beam.n_elements,
                   **dict.fromkeys(STRUCTURE_FIELDS, math.nan),
                   **failed_metrics(f"lost: {row.reason}")}
        if progress:
            log.info("%-13s N=%3d  f1=%.3f Hz  k_zz=%.2f N/m  speed=%.4f m/s  wall=%.2f s",
                     row["model"], row["n_elements"], row["f1_hz"], row["k_zz"], row["speed"],
                     row["wall_time"])
        out.append(row)
    return out


def check_settings(params: HopperParams, rigid_n: Any, hencky_n: Any, ancf_n: Any,
                   t_end: Any = None, simulate_runs: Any = True,
                   **more: Any) -> list[tuple[str, int]]:
    """The models of a fidelity study, or ValueError (one line naming the ``task.`` key).

    Every N must be an integer >= 1 that the model accepts for this design (the chains need an
    even N on ellipses and circles), ``t_end`` null or a number > 0 [s], ``simulate`` a bool;
    every model's parameters must pass :func:`cbh_exu.params.problems` (with ``t_end``) and, when
    simulated, the run-size check: refused before the first model runs, not a row of NaN.
    """
    from ..checks import problems
    from ..params import ParameterError

    lists = _counts(rigid_n, hencky_n, ancf_n, more)
    for key, ns in lists.items():
        if isinstance(ns, (str, bytes)) or not isinstance(ns, Sequence):
            raise ValueError(f"task.{key} must be a list of element counts, e.g. [8, 16]"
                             f" (got {ns!r})")
        bad = [n for n in ns if isinstance(n, bool) or not isinstance(n, int) or n < 1]
        if bad:
            raise ValueError(f"task.{key} must hold integers >= 1 (got {list(ns)!r})")
    if not any(lists.values()):
        keys = [f"task.{k}" for k in lists]
        raise ValueError(f"{', '.join(keys[:-1])} and {keys[-1]} are all empty: no model"
                         " to compare")
    if t_end is not None and (isinstance(t_end, bool) or not isinstance(t_end, (int, float))
                              or not math.isfinite(t_end) or t_end <= 0):
        raise ValueError(f"task.t_end must be null (= sim.t_end) or a number > 0 [s]"
                         f" (got {t_end!r})")
    if not isinstance(simulate_runs, bool):
        raise ValueError(f"task.simulate must be true or false (got {simulate_runs!r})")
    models = model_list(**lists)
    for kind, n in models:
        p = _model_params(params, kind, n, t_end)
        found = problems(p)
        if not found and simulate_runs:
            from ..simulation.run import check_run_size

            try:
                check_run_size(p)
            except ParameterError as exc:
                found = [str(exc)]
        if found:
            where = f"task.{count_key(kind)}: {kind} with N = {n}" + (
                f", task.t_end = {t_end:g} s" if t_end is not None else "")
            raise ValueError(f"{where}: {'; '.join(found)}")
    return models


def _model_params(params: HopperParams, kind: str, n: int, t_end: float | None) -> HopperParams:
    groups: dict[str, dict[str, Any]] = {"beam": {"kind": kind, "n_elements": n}}
    if t_end is not None:
        groups["sim"] = {"t_end": float(t_end)}
    return params.replace(**groups)


def write_csv(rows: list[dict[str, Any]], path: Path) -> Path:
    """``fidelity.csv`` (the one CSV writer: :func:`cbh_exu.studies.store.write_csv`)."""
    return store_write_csv(path, rows, FIELDS)


#: (column, y label with unit, file name suffix, title)
PLOTS = (("k_zz", "static stiffness k_zz of the head [N/m]", "stiffness",
          "vertical stiffness of the head (foot clamped)"),
         ("f1_hz", "eigenfrequency [Hz]", "frequencies",
          "eigenfrequencies of the clamped robot (head on, rotor locked)"),
         ("speed", metric_label("speed", "forward speed"), "speed",
          "forward speed (distance over the speed window)"),
         ("hop_height_mean", metric_label("hop_height_mean", "mean hop height of a foot edge"),
          "hop_height",
          "mean hop height"),
         ("success", "", "success", "gait of each run (the outcome of each model)"),
         ("wall_time", metric_label("wall_time", "wall time of the run"), "wall_time",
          "wall time of each simulation"))
#: line colours and markers of the models, in the registry's order (C3, red, marks failures)
COLOURS = ("C0", "C1", "C2", "C4", "C5", "C6", "C7", "C8", "C9")
MARKERS = ("o", "s", "^", "D", "v", "P", "X", "*", "h")


def model_style(kind: str) -> tuple[str, str]:
    """(colour, marker) of ``kind`` in the plots, by its place in the registry."""
    kinds = beam_kinds()
    i = kinds.index(kind) if kind in kinds else len(kinds)
    return COLOURS[i % len(COLOURS)], MARKERS[i % len(MARKERS)]


def _subtitle(params: HopperParams | None, t_end: float | None) -> str:
    """The design (without the beam model, which varies) and the runs' length and step."""
    from .plots import design_label

    if params is None:
        return ""
    run = t_end if t_end is not None else params.sim.t_end
    return f"{design_label(params, model=False)}; {run:g} s runs, dt = {params.sim.dt:g} s"


def _outcome(r: dict[str, Any]) -> str:
    """"success" (ran through, did not fall, elastic), "fell" or "failed" (did not run
    through); the success column's codes 1 / 0 / -1 or the flags of the metrics."""
    code = str(r.get("success"))
    if code == "-1" or not _truthy(r.get("ok", code != "-1")):
        return "failed"
    return "success" if _truthy(r.get("success")) else "fell"


#: how a run moved (the gait of its measurement window, :data:`cbh_exu.analysis.metrics.METRICS`)
#: → (legend text, marker, filled): the outcome plot marks every run with its gait, so that a
#: model whose robot stands still is not read as a model that hops
GAIT_MARKS: dict[str, tuple[str, str, bool]] = {
    "hop_1to1": ("1:1 hop (one lift per rotor turn)", "o", True),
    "hop_other": ("other hop (lifts, not one per turn)", "D", True),
    "shuffle": ("shuffle: no lift >= 5 mm\n(slides or stands nearly still)", "o", False),
    "fell": ("fell: head touched the ground", "v", False),
    "failed": ("failed: solver error\nor invalid model", "x", False),
}


def run_mark(r: dict[str, Any]) -> str:
    """The key of :data:`GAIT_MARKS` of a row: its gait when it succeeded, else its outcome."""
    oc = _outcome(r)
    if oc != "success":
        return oc
    gait = str(r.get("gait"))
    return gait if gait in GAIT_MARKS else "shuffle"


def _truthy(v: Any) -> bool:
    return v is True or str(v).lower() in ("true", "1")


def plot(rows: list[dict[str, Any]], outdir: Path, params: HopperParams | None = None,
         t_end: float | None = None) -> list[Path]:
    """``fidelity_<name>.png`` of every figure of :func:`figures`; returns their paths."""
    out = []
    for name, fig in figures(rows, params, t_end).items():
        path = Path(outdir) / f"fidelity_{name}.png"
        fig.savefig(path, dpi=110, bbox_inches="tight")
        out.append(path)
    return out


def figures(rows: list[dict[str, Any]], params: HopperParams | None = None,
            t_end: float | None = None) -> dict[str, Any]:
    """One figure per quantity (file name suffix → Figure): the value against N (log2 axis)
    for each model.

    Titles name the quantity and (with ``params``) the design; the eigenfrequencies get one
    panel each (f1 is ten times smaller than f3); the outcome plot (``fidelity_success.png``)
    marks every run in a row per model with its gait (:data:`GAIT_MARKS`: 1:1 hop, other hop,
    shuffle) or why it did not succeed (fell, failed); unsuccessful runs are also marked with an
    x on the value plots.
    """
    from .plots import figure

    sub = _subtitle(params, t_end)
    out: dict[str, Any] = {}
    models = [m for m in beam_kinds() if any(r["model"] == m for r in rows)]
    for key, label, name, title in PLOTS:
        if name == "frequencies":
            fig = figure(figsize=(6.4, 7.0))
            axes = fig.subplots(3, 1, sharex=True)
        else:
            fig = figure(figsize=(6.4, 4.0 if name != "success" else 3.0))
            axes = [fig.subplots()]
        for model in models:
            sel = [r for r in rows if r["model"] == model]
            n = [r["n_elements"] for r in sel]
            color, mk = model_style(model)
            if name == "success":
                y = models.index(model)
                for r in sel:
                    _, marker, filled = GAIT_MARKS[run_mark(r)]
                    axes[0].plot([r["n_elements"]], [y], marker, color=color, ms=10, mew=2,
                                 mfc=color if filled else "none")
                continue
            cols = ("f1_hz", "f2_hz", "f3_hz") if name == "frequencies" else (key,)
            for ax, col in zip(axes, cols, strict=True):
                y = [float(r[col]) for r in sel]
                ax.plot(n, y, "-" + mk, color=color, label=beam_label(model))
                bad = [(ni, yi) for ni, yi, r in zip(n, y, sel, strict=True)
                       if name in ("speed", "hop_height") and _outcome(r) != "success"
                       and math.isfinite(yi)]
                if bad:
                    ax.plot(*zip(*bad, strict=True), "x", color="C3", ms=10, mew=2)
        if name == "success":
            ax = axes[0]
            ax.set_yticks(range(len(models)), [beam_label(m) for m in models])
            ax.set_ylim(-0.6, len(models) - 0.4)
            from matplotlib.lines import Line2D

            seen = {run_mark(r) for r in rows}
            handles = [Line2D([], [], ls="", marker=marker, mew=2, color="k",
                              mfc="k" if filled else "none", label=text)
                       for key_, (text, marker, filled) in GAIT_MARKS.items() if key_ in seen]
            ax.legend(handles=handles, fontsize=7, loc="upper left", bbox_to_anchor=(1.02, 1.0),
                      frameon=False, labelspacing=1.2)
        elif name == "frequencies":
            for i, ax in enumerate(axes):
                ax.set_ylabel(f"f{i + 1}, {('first', 'second', 'third')[i]} [Hz]")
                ax.grid(True, alpha=0.3)
            axes[0].legend(fontsize=7)
        else:
            ax = axes[0]
            ax.set_ylabel(label)
            ax.grid(True, alpha=0.3)
            if name in ("speed", "hop_height") and any(_outcome(r) != "success" for r in rows):
                ax.plot([], [], "x", color="C3", ms=10, mew=2,
                        label="not successful (fell: value up to the fall)")
            ax.legend(fontsize=7)
        for ax in axes:
            ax.set_xscale("log", base=2)
            ax.set_xticks(sorted({r["n_elements"] for r in rows}),
                          [str(v) for v in sorted({r["n_elements"] for r in rows})])
            ax.minorticks_off()
        axes[-1].set_xlabel("number of beam elements N")
        fig.suptitle(f"{title}\n{sub}" if sub else title, fontsize=8)
        fig.tight_layout()
        out[name] = fig
    return out


def table(rows: list[dict[str, Any]]) -> str:
    """A plain-text table of the main columns (for notebooks and logs)."""
    head = f"{'model':13s} {'N':>3s} {'k_zz':>8s} {'f1':>7s} {'f2':>7s} {'speed':>8s} " \
           f"{'hop':>7s} {'ok':>3s} {'wall':>6s}"
    lines = [head]
    for r in rows:
        lines.append(f"{r['model']:13s} {r['n_elements']:3d} {r['k_zz']:8.2f} {r['f1_hz']:7.3f} "
                     f"{r['f2_hz']:7.2f} {r['speed']:8.4f} {r['hop_height_mean']:7.4f} "
                     f"{'y' if r['success'] else 'n':>3s} {r['wall_time']:6.2f}")
    return "\n".join(lines)


__all__ = ["FIELDS", "STRUCTURE_FIELDS", "check_settings", "compare", "figures", "model_row",
           "plot", "table", "write_csv"]
