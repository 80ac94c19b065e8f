"""Lateral stability of the spatial robot (``task=lateral``): one design, perturbed out of its
plane, one run (or K starts) per perturbation.

The perturbations (:func:`parse_perturbations`; the rows of ``conf/task/lateral.yaml``) set
parameters of the symmetry-breaking kind (the spatial robot's): an initial roll
``robot.initial_roll`` or heading ``robot.initial_yaw`` [rad], a lateral rotor offset
``head.rotor_offset_y`` [m], a yaw of the beam's clamp ``design.clamp_yaw`` [rad] (any parameter
key is allowed; an empty row is the design itself, the reference). Every row is evaluated with
:func:`cbh_exu.evaluate.evaluate` on :func:`cbh_exu.studies.pool.map` (``robust`` = K: K rotor
phases, combined by evaluate's one rule) and reports the lateral metrics of
:data:`cbh_exu.analysis.metrics.METRICS`: the heading drift per metre travelled
``heading_per_metre`` [rad/m], ``lateral_drift`` [m], ``max_roll`` [rad] and whether it stays
upright (not ``fell_sideways``). The foot's path seen from above comes along from the workers
(:func:`run_with_path`: the median start's path, sampled every :data:`PATH_EVERY` s).

Outputs (:func:`write_outputs`): ``lateral.csv`` (a row per perturbation: its label, the
perturbed parameters, every metric), ``lateral_path.png`` (the paths from above) and the
one-line summary (:func:`summary_line`).
"""

from __future__ import annotations

import functools
import math
import textwrap
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..analysis.metrics import METRICS, metric_label
from ..evaluate import Evaluation, evaluate, median_index
from ..params import HopperParams, parameter_facts
from . import pool

__all__ = ["CSV_HEAD", "LateralResult", "run_with_path", "label", "parse_perturbations",
           "perturbed", "plot_paths", "run_lateral", "summary_line", "write_outputs"]

#: the leading columns of lateral.csv (then the perturbed parameters and every metric)
CSV_HEAD = ("row", "perturbation")
#: [s] sampling of the foot's path that comes back from the workers
PATH_EVERY = 0.01


class LateralError(ValueError):
    """A perturbation of ``task=lateral`` is invalid (one line)."""


def parse_perturbations(rows: Any) -> list[dict[str, float]]:
    """The task's ``perturbations``: a non-empty list of mappings ``"group.field"`` → number
    (an empty mapping: the design itself). A key that names no parameter or a value that is no
    number is refused in one line."""
    if not isinstance(rows, Sequence) or isinstance(rows, str) or not rows:
        raise LateralError(f"task.perturbations must be a non-empty list of mappings"
                           f" parameter -> value (got {rows!r})")
    known = parameter_facts()
    out = []
    for j, row in enumerate(rows):
        if not isinstance(row, Mapping):
            raise LateralError(f"task.perturbations[{j}] must be a mapping parameter -> value"
                               f" (got {row!r})")
        clean = {}
        for key, value in row.items():
            if key not in known:
                raise LateralError(f"task.perturbations[{j}]: '{key}' is no parameter (group.field,"
                                   f" e.g. head.rotor_offset_y)")
            if isinstance(value, bool) or not isinstance(value, (int, float)) \
                    or not math.isfinite(value):
                raise LateralError(f"task.perturbations[{j}]: {key} must be a finite number"
                                   f" (got {value!r})")
            clean[str(key)] = float(value)
        out.append(clean)
    return out


def perturbed(p: HopperParams, row: Mapping[str, float]) -> HopperParams:
    """``p`` with the row's parameters set."""
    groups: dict[str, dict[str, float]] = {}
    for key, value in row.items():
        group, name = key.split(".", 1)
        groups.setdefault(group, {})[name] = value
    return p.replace(**groups) if groups else p


def label(row: Mapping[str, float]) -> str:
    """A row's name: ``design`` (no change) or ``key=value, ...`` in SI units."""
    return ", ".join(f"{k}={v:.4g}" for k, v in row.items()) or "design"


def foot_path(res: Any) -> np.ndarray:
    """The foot middle's (x, y) [m] over the run (a planar run's y is 0), every
    :data:`PATH_EVERY` s; an empty (0, 2) array without a trajectory."""
    tr, robot = getattr(res, "trajectory", None), getattr(res, "robot", None)
    if tr is None or robot is None or len(tr.t) == 0:
        return np.zeros((0, 2))
    step = max(1, int(round(PATH_EVERY / max(res.params.sim.dt * res.params.sim.record_every,
                                              1e-12))))
    kin = robot.kinematics(tr.q[::step], tr.qt[::step])
    y = kin.get("foot_y", np.zeros(len(kin["foot"])))
    return np.stack([kin["foot"][:, 0], y], axis=1)


def run_with_path(p: HopperParams, robust: int | None = None
                       ) -> tuple[Evaluation, np.ndarray]:
    """:func:`cbh_exu.evaluate.evaluate` of ``p`` and the foot's path (x, y) [m] of its median
    start (the one whose metrics it reports; :func:`foot_path`): a pool worker's function."""
    from ..simulation import simulate

    paths: list[np.ndarray] = []

    def run(q: HopperParams) -> Any:
        try:
            res = simulate(q)
        except Exception:  # evaluate makes it a failed start: keep the paths in start order
            paths.append(np.zeros((0, 2)))
            raise
        paths.append(foot_path(res))
        return res

    ev = evaluate(p, robust, simulate_fn=run)
    if not paths:  # a design error: no run
        return ev, np.zeros((0, 2))
    i = median_index(ev.start_metrics) if len(paths) > 1 else 0
    return ev, paths[i if i is not None else 0]


@dataclass
class LateralResult:
    """The study's rows (a dict per perturbation: ``row``, ``perturbation``, the perturbed
    parameters, every metric) and the paths (x, y) [m] of the rows, in row order."""

    rows: list[dict[str, Any]]
    paths: list[np.ndarray]
    keys: list[str]  # the perturbed parameters (lateral.csv's columns after CSV_HEAD)


def run_lateral(p: HopperParams, perturbations: Sequence[Mapping[str, float]], *,
                robust: int | None = None, workers: int | None = None,
                progress: bool = False) -> LateralResult:
    """Every perturbation of ``p`` (module doc) on the pool; rows in the perturbations' order;
    ``progress``: a bar of the perturbations on stderr."""
    designs = [perturbed(p, row) for row in perturbations]
    keys = list(dict.fromkeys(k for row in perturbations for k in row))
    out = pool.map(functools.partial(run_with_path, robust=robust), designs,
                   workers=workers, progress="lateral" if progress else None)
    rows, paths = [], []
    for j, (row, q, (ev, path)) in enumerate(zip(perturbations, designs, out, strict=True)):
        values = {k: _value(q, k) for k in keys}
        rows.append({"row": j, "perturbation": label(row), **values, **ev.metrics})
        paths.append(path)
    return LateralResult(rows, paths, keys)


def _value(p: HopperParams, key: str) -> Any:
    group, name = key.split(".", 1)
    return getattr(getattr(p, group), name)


def plot_paths(res: LateralResult, title: str, path: str | Path) -> Path:
    """``lateral_path.png``: the foot middle's path of every row seen from above (x forward,
    y to the left, equal scales), a dot at the start, each labelled with its heading drift per
    metre."""
    from .plots import figure

    fig = figure(figsize=(8, 6), layout="constrained")
    ax = fig.subplots()
    for row, xy in zip(res.rows, res.paths, strict=True):
        if not len(xy):
            continue
        k = row.get("heading_per_metre", math.nan)
        upright = "" if not row.get("fell_sideways") else ", fell sideways"
        line, = ax.plot(xy[:, 0], xy[:, 1], lw=1.2,
                        label=f"{row['perturbation']}: {k:+.3g} rad/m{upright}")
        ax.plot(xy[0, 0], xy[0, 1], "o", ms=4, color=line.get_color())
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x (forward) [m]")
    ax.set_ylabel("y (to the left) [m]")
    head = "\n".join(textwrap.wrap(title, 110))
    ax.set_title(f"{head}\nthe foot middle's path seen from above (dot: t = 0); legend:"
                 f" {metric_label('heading_per_metre', 'heading drift per metre')}", fontsize=8)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, loc="best")
    path = Path(path)
    fig.savefig(path, dpi=110)
    return path


def summary_line(res: LateralResult, where: str | Path) -> str:
    """One line: the heading drift per metre and lateral drift of every row's range, the
    largest roll and how many stayed upright."""
    rows = res.rows
    ran = [r for r in rows if r.get("ok") and math.isfinite(float(r["heading_per_metre"]))]
    fell = [r["perturbation"] for r in rows if r.get("fell_sideways")]
    failed = len(rows) - sum(1 for r in rows if r.get("ok"))
    if not ran:
        return (f"lateral: none of the {len(rows)} perturbations gave a path"
                f" ({rows[0].get('reason') or 'no window'}); rows in {where}")
    worst = max(ran, key=lambda r: abs(float(r["heading_per_metre"])))
    drift = [float(r["lateral_drift"]) for r in ran]
    roll = max(float(r["max_roll"]) for r in ran)
    upright = (f"all {len(rows)} upright" if not fell
               else f"{len(fell)} of {len(rows)} fell sideways ({'; '.join(fell)})")
    return (f"lateral: heading drift {worst['heading_per_metre']:+.3g} rad/m at most"
            f" ({worst['perturbation']}), lateral drift {min(drift):+.3g} to {max(drift):+.3g} m"
            f" in the window, max roll {roll:.3g} rad; {upright}"
            + (f"; {failed} failed" if failed else "") + f"; rows in {where}")


def write_outputs(res: LateralResult, outdir: str | Path, title: str) -> dict[str, Path]:
    """``lateral.csv`` (every metric of METRICS per row) and ``lateral_path.png`` in ``outdir``."""
    from .store import write_csv

    outdir = Path(outdir)
    outdir.mkdir(parents=True, exist_ok=True)
    csv = write_csv(outdir / "lateral.csv", res.rows, [*CSV_HEAD, *res.keys, *METRICS])
    png = plot_paths(res, title, outdir / "lateral_path.png")
    return {"csv": csv, "png": png}
