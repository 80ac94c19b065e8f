"""Every recommended design confirmed: the best design of a study re-run in another model.

A study's speeds belong to the model it ran in (:mod:`cbh_exu.params.models`): near resonance a
few per cent of beam stiffness move a design across a gait boundary, so a design found with the
report's 16-element rigid chain can stand still in the converged model. Each study that
recommends a design (``best_design.yaml``: ε sweeps, ``task=optimize``, ``task=search``,
``task=compare_methods``) also writes ``confirmation.json`` beside it (:func:`confirm`): the design
re-run in the confirming model (:data:`cbh_exu.params.models.CONFIRMED_BY`: a report-model study
in ``converged``, a converged-model study in ``ancf16``) with the default numerics
(:class:`cbh_exu.params.Sim`'s defaults: a 10 s run at 1 ms, whatever the study used) and the
study's number of starts, and compared with the study's own figure:

- ``model`` (what confirmed it), ``study_model``, ``speed`` [m/s] and ``gait`` (confirmed),
  ``speed_study`` [m/s] and ``gait_study`` (the study's), ``relative_difference``
  ((study − confirmed)/|confirmed|), ``agrees`` (|study − confirmed| ≤ 5 % of |confirmed| — or
  :data:`SPEED_FLOOR` for a robot that barely moves — and the same gait), ``success``, ``robust``,
  ``design`` (the design group), ``params`` (everything the confirming run used).

The study's summary line starts with the disagreement when there is one (:func:`note`).
``task.confirm_top`` = k (searches) confirms the k best designs and gives the rank correlation
(Spearman) of their speeds between the two models (:func:`confirm_many`).
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import replace
from functools import partial
from pathlib import Path
from typing import Any

import numpy as np

from ..evaluate import Evaluation, evaluate
from ..files import atomic_write
from ..params import HopperParams, Sim
from ..params.models import apply_model, confirming_model, model_of
from . import pool

__all__ = ["AGREE_REL", "FILE_NAME", "SPEED_FLOOR", "confirm", "confirm_many", "confirming_params",
           "note"]

FILE_NAME = "confirmation.json"
#: [-] the largest relative difference of the speed that still agrees (with the same gait)
AGREE_REL = 0.05
#: [m/s] the speed difference that agrees whatever the ratio: a robot that barely moves
#: (issue 17's rule of the converged model: 2 mm/s)
SPEED_FLOOR = 2e-3


def confirming_params(p: HopperParams) -> HopperParams:
    """The design of ``p`` (robot unchanged) in the model that confirms a study computed like
    ``p``, with the default numerics."""
    return replace(apply_model(p, confirming_model(p)), sim=Sim())


def _agrees(study: float, confirmed: float, gait_study: Any, gait: Any) -> bool:
    if not (math.isfinite(study) and math.isfinite(confirmed)):
        return False
    return abs(study - confirmed) <= max(AGREE_REL * abs(confirmed), SPEED_FLOOR) \
        and gait_study == gait


def _record(p: HopperParams, q: HopperParams, study: Mapping[str, Any], m: Mapping[str, Any],
            robust: int | None) -> dict[str, Any]:
    v_study = float(study.get("speed", math.nan))
    v = float(m.get("speed", math.nan))
    rel = (v_study - v) / abs(v) if math.isfinite(v) and v != 0 else math.nan
    return {"model": model_of(q), "study_model": model_of(p), "speed": v,
            "gait": m.get("gait"), "success": bool(m.get("success", False)),
            "speed_study": v_study, "gait_study": study.get("gait"),
            "relative_difference": rel,
            "agrees": _agrees(v_study, v, study.get("gait"), m.get("gait")),
            "robust": robust, "design": q.to_dict()["design"], "params": q.to_dict()}


def _json(record: Mapping[str, Any]) -> str:
    def clean(x: Any) -> Any:
        if isinstance(x, float) and not math.isfinite(x):
            return None
        if isinstance(x, Mapping):
            return {k: clean(v) for k, v in x.items()}
        if isinstance(x, list | tuple):
            return [clean(v) for v in x]
        return x

    return json.dumps(clean(dict(record)), indent=2, allow_nan=False) + "\n"


def confirm(p: HopperParams, study: Mapping[str, Any], outdir: str | Path, *,
            robust: int | None = None,
            evaluate_fn: Callable[..., Evaluation] = evaluate) -> dict[str, Any]:
    """Re-run the recommended design ``p`` (as the study computed it) in the confirming model;
    ``study``: the study's metrics of it (its ``speed`` and ``gait``). Writes
    ``outdir/confirmation.json`` and returns its content (module docstring). ``evaluate_fn``
    (params, robust) -> Evaluation: the studies' evaluation hook."""
    q = confirming_params(p)
    ev = evaluate_fn(q, robust)
    record = _record(p, q, study, ev.metrics, robust)
    atomic_write(Path(outdir) / FILE_NAME, _json(record))
    return record


def confirm_many(designs: Sequence[HopperParams], studies: Sequence[Mapping[str, Any]],
                 outdir: str | Path, *, robust: int | None = None,
                 workers: int | None = None,
                 evaluate_fn: Callable[..., Evaluation] = evaluate) -> dict[str, Any]:
    """:func:`confirm` of the first design, with the others of a ranking (a search's top k) on
    the pool: ``top`` (a record each) and ``rank_correlation`` (Spearman's ρ of the speeds in
    the two models; NaN for fewer than 3). Writes ``outdir/confirmation.json``; ``evaluate_fn``
    as in :func:`confirm` (a module-level callable: it goes to the workers)."""
    qs = [confirming_params(p) for p in designs]
    evs = pool.map(partial(evaluate_fn, robust=robust), qs, workers=workers)
    records = []
    for p, q, s, ev in zip(designs, qs, studies, evs, strict=True):
        m = ev.metrics if not isinstance(ev, pool.Lost) else {"speed": math.nan,
                                                               "reason": ev.reason}
        records.append(_record(p, q, s, m, robust))
    out = dict(records[0])
    a = np.array([r["speed_study"] for r in records], dtype=float)
    b = np.array([r["speed"] for r in records], dtype=float)
    ok = np.isfinite(a) & np.isfinite(b)
    out["rank_correlation"] = _spearman(a[ok], b[ok]) if ok.sum() >= 3 else math.nan
    out["top"] = [{k: r[k] for k in ("speed", "gait", "speed_study", "gait_study",
                                     "relative_difference", "agrees", "design")}
                  for r in records]
    atomic_write(Path(outdir) / FILE_NAME, _json(out))
    return out


def _spearman(a: np.ndarray, b: np.ndarray) -> float:
    from scipy.stats import spearmanr

    return float(spearmanr(a, b).statistic)


def note(record: Mapping[str, Any]) -> str:
    """The sentence a study's summary line starts with: the disagreement, or the agreement."""
    v, vs = record.get("speed"), record.get("speed_study")

    def fmt(x: Any) -> str:
        return f"{x:.4g}" if isinstance(x, float) and math.isfinite(x) else "n/a"

    rho = record.get("rank_correlation")
    ranks = (f"; rank correlation of the top {len(record['top'])} {fmt(rho)}"
             if record.get("top") and rho is not None else "")
    if record.get("agrees"):
        return (f"confirmed in model={record['model']}: {fmt(v)} m/s, {record.get('gait')}"
                f" (the study: {fmt(vs)} m/s){ranks}")
    return (f"NOT CONFIRMED in model={record['model']}: the recommended design gives {fmt(v)}"
            f" m/s, {record.get('gait')}, where the study ({record.get('study_model')}) gave"
            f" {fmt(vs)} m/s, {record.get('gait_study')}: the study's speed belongs to its model,"
            f" not to the robot{ranks}")
