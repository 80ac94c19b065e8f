"""The one evaluation of a design: simulate it from one or K starts, and what its metrics are.

Every study (sweeps, the report's procedure, searches, robustness, sensitivity, the fidelity
comparison) and the single run of the CLI get a design's numbers from :func:`evaluate`; nothing
else simulates a design and reduces its runs. It never raises for a bad design or a failed run
(a failed :class:`Evaluation` carries the reason); an interruption (KeyboardInterrupt) is not a
failure of the design and propagates.

**K starts** (``robust`` = K > 1, :func:`starts`): near resonance coexisting gaits make a single
run one draw of a distribution, so a design is run from K initial rotor phases
(``head.initial_angle`` + 2π·j/K). One rule reduces them, for every study alike:

- ``speed`` is the median speed over the starts that ran (``speed_median``; ``speed_min``,
  ``speed_max`` beside it), ``distance`` the median distance;
- the stress metrics are the worst start's (the largest ``stress_ratio``; the whole runs' peak
  ``max_bending_stress_run`` likewise the largest), ``yielded``, ``fallen`` and
  ``fell_sideways`` are true when any start yielded or fell, ``max_roll`` is the largest over
  the starts, ``ok`` true when every start ran;
- ``success`` needs every start: ran to the end, did not fall, did not yield
  (``success_fraction`` is the share of starts that succeeded, ``hop_fraction`` of 1:1 hops);
- the gait and the other metrics are those of the median start (the lower one for even K);
- ``wall_time`` [s] is the sum over the starts, ``n_starts`` = K.

With one start (the default) the metrics are the run's (:func:`cbh_exu.analysis.metrics.
compute_metrics`), and the start summary is that of one run (``speed_median`` = ``speed``,
``n_starts`` = 1). The metric keys, units and meanings: :data:`cbh_exu.analysis.metrics.METRICS`.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .analysis.metrics import METRICS, compute_metrics
from .analysis.stress import STRESS_KEYS
from .checks import problems
from .params import HopperParams
from .simulation.recording import Result
from .simulation.run import simulate

__all__ = ["Evaluation", "combine", "evaluate", "failed_metrics", "median_index", "one_line",
           "plain", "starts", "summarize"]

#: A simulation function: parameters -> :class:`~cbh_exu.simulation.recording.Result`
SimulateFn = Callable[[HopperParams], Result]


def one_line(text: Any) -> str:
    """The last non-empty line of ``text`` (of an exception's message: its gist)."""
    lines = [s.strip() for s in str(text).strip().splitlines() if s.strip()]
    return lines[-1] if lines else ""


def plain(value: Any) -> Any:
    """``value`` as a plain Python value (numpy scalars → float/int/bool; other objects → str)."""
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, float | int | bool | str) or value is None:
        return value
    return str(value)


def failed_metrics(reason: str, wall_time: float = 0.0) -> dict[str, Any]:
    """The metrics of a design that did not run: every key of METRICS, NaN where numeric."""
    return _complete({"ok": False, "success": False, "reason": reason, "wall_time": wall_time})


def _complete(m: Mapping[str, Any]) -> dict[str, Any]:
    """Every key of :data:`METRICS` (missing ones NaN, flags False, words ''), plain values."""
    out: dict[str, Any] = {}
    for key in METRICS:
        if key in m:
            out[key] = plain(m[key])
        elif key in _FLAGS:
            out[key] = False
        elif key in _WORDS:
            out[key] = "undefined" if key == "gait" else ""
        else:
            out[key] = math.nan
    for key, v in m.items():  # keys beyond the table (a caller's own) are kept
        out.setdefault(key, plain(v))
    return out


_FLAGS = frozenset({"ok", "success", "fallen", "fell_sideways", "yielded", "hop_1to1"})
_WORDS = frozenset({"reason", "gait"})


@dataclass
class Evaluation:
    """A design's evaluation: its metrics (every key of ``METRICS``, plain values) and those of
    every start; ``result`` is the single start's run when :func:`evaluate` was asked to keep
    it (for a run's files and plots; never sent between processes)."""

    params: HopperParams
    metrics: dict[str, Any]
    start_metrics: list[dict[str, Any]] = field(default_factory=list)
    result: Result | None = None

    @property
    def ok(self) -> bool:
        """Every start ran to its end (no solver failure)."""
        return bool(self.metrics.get("ok", False))

    @property
    def success(self) -> bool:
        """The module docstring's rule: ran, did not fall, did not yield (every start)."""
        return bool(self.metrics.get("success", False))

    @property
    def speed(self) -> float:
        """[m/s] the report's criterion (median over the starts)."""
        return float(self.metrics.get("speed", math.nan))

    @property
    def reason(self) -> str:
        return str(self.metrics.get("reason", ""))

    @classmethod
    def from_metrics(cls, p: HopperParams, metrics: Mapping[str, Any]) -> Evaluation:
        """An evaluation of ``p`` with the given metrics of one start (missing keys NaN/False;
        for stubs in tests and for results computed elsewhere)."""
        m = _complete({**metrics, **summarize([metrics])})
        return cls(p, m, [m])

    def __getitem__(self, key: str) -> Any:
        return self.metrics[key]

    def get(self, key: str, default: Any = None) -> Any:
        return self.metrics.get(key, default)


def starts(p: HopperParams, n_phases: int,
           omega_deltas: Sequence[float] = (0.0,)) -> list[HopperParams]:
    """The starts of ``p``: ``n_phases`` initial rotor phases 2π·j/K [rad] (added to
    ``head.initial_angle``) for each ω + δ [rad/s] of ``omega_deltas``."""
    if not isinstance(n_phases, int) or isinstance(n_phases, bool) or n_phases < 1:
        raise ValueError(f"the number of rotor phases must be an integer >= 1 (got {n_phases!r})")
    out = []
    for delta in omega_deltas:
        omega = p.design.omega + float(delta)
        if not omega > 0:
            raise ValueError(f"omega + delta must be > 0 rad/s (got {p.design.omega} + {delta})")
        for j in range(n_phases):
            phase = p.head.initial_angle + 2.0 * math.pi * j / n_phases
            out.append(p.replace(design={"omega": omega}, head={"initial_angle": phase}))
    return out


def summarize(metrics: Sequence[Mapping[str, Any]]) -> dict[str, Any]:
    """Median, min and max speed [m/s] over the starts that ran, and the hop and success shares
    (over all starts; a start that failed counts as neither). NaN speeds when none ran."""
    speeds = np.array([float(m.get("speed", math.nan)) for m in metrics], dtype=float)
    ran = np.isfinite(speeds) & np.array([bool(m.get("ok", False)) for m in metrics], dtype=bool)
    n = len(metrics)
    good = speeds[ran]
    return {
        "speed_median": float(np.median(good)) if good.size else math.nan,
        "speed_min": float(np.min(good)) if good.size else math.nan,
        "speed_max": float(np.max(good)) if good.size else math.nan,
        "hop_fraction": float(np.mean([bool(m.get("hop_1to1", False)) for m in metrics]))
        if n else math.nan,
        "success_fraction": float(np.mean([bool(m.get("success", False)) for m in metrics]))
        if n else math.nan,
        "n_starts": n,
    }


def median_index(metrics: Sequence[Mapping[str, Any]]) -> int | None:
    """Index of the start with the (lower) median finite speed, None when no start ran."""
    order = [i for i in np.argsort([float(m.get("speed", math.nan)) for m in metrics],
                                   kind="stable")
             if math.isfinite(float(metrics[i].get("speed", math.nan)))]
    return int(order[(len(order) - 1) // 2]) if order else None


def combine(runs: Sequence[Mapping[str, Any]]) -> dict[str, Any]:
    """The metrics of a design from its starts' metrics (the module docstring's rule)."""
    runs = [_complete(r) for r in runs]
    summary = summarize(runs)
    i = median_index(runs)
    out = dict(runs[i] if i is not None else runs[0])
    out.update(summary)
    out["speed"] = summary["speed_median"]
    distances = [float(r["distance"]) for r in runs if math.isfinite(float(r["distance"]))]
    out["distance"] = float(np.median(distances)) if distances else math.nan
    ratios = [float(r["stress_ratio"]) for r in runs]
    if any(math.isfinite(x) for x in ratios):
        worst = runs[int(np.nanargmax(ratios))]
        out.update({k: worst[k] for k in STRESS_KEYS})
    peaks = [float(r["max_bending_stress_run"]) for r in runs]
    if any(math.isfinite(x) for x in peaks):  # the whole runs' peak: the worst start's too
        j = int(np.nanargmax(peaks))
        out.update(max_bending_stress_run=runs[j]["max_bending_stress_run"],
                   t_max_stress_run=runs[j]["t_max_stress_run"])
    out["yielded"] = any(bool(r["yielded"]) for r in runs)
    out["fallen"] = any(bool(r["fallen"]) for r in runs)
    out["fell_sideways"] = any(bool(r["fell_sideways"]) for r in runs)
    rolls = [float(r["max_roll"]) for r in runs if math.isfinite(float(r["max_roll"]))]
    out["max_roll"] = max(rolls) if rolls else math.nan
    falls = [float(r["t_fall"]) for r in runs if math.isfinite(float(r["t_fall"]))]
    out["t_fall"] = min(falls) if falls else math.nan
    out["ok"] = all(bool(r["ok"]) for r in runs)
    bad = next(((j, r) for j, r in enumerate(runs) if r["reason"]), None)
    out["reason"] = f"start {bad[0]} of {len(runs)}: {bad[1]['reason']}" if bad else ""
    out["success"] = all(bool(r["success"]) for r in runs)
    out["wall_time"] = float(sum(float(r["wall_time"]) for r in runs
                                 if math.isfinite(float(r["wall_time"]))))
    return out


def _one(p: HopperParams, run: SimulateFn, keep: bool) -> tuple[dict[str, Any], Result | None]:
    """One start: simulate, compute the metrics; failures (never an interruption) become a
    failed run's metrics with the reason."""
    t0 = time.perf_counter()
    try:
        res = run(p)
    except Exception as exc:  # noqa: BLE001 -- a failing design must not stop a study
        return failed_metrics(f"exception {type(exc).__name__}: {one_line(exc)}",
                              time.perf_counter() - t0), None
    try:
        m = compute_metrics(res)
    except Exception as exc:  # noqa: BLE001 -- a metrics failure is a failed run too
        m = failed_metrics(f"metrics error: {one_line(exc)}", res.wall_time)
    m = _complete({**m, **summarize([m])})
    return m, (res if keep else None)


def evaluate(p: HopperParams, robust: int | None = None, *, keep: bool = False,
             progress: bool = False, simulate_fn: SimulateFn | None = None) -> Evaluation:
    """The evaluation of design ``p`` from one start or ``robust`` = K starts (module docstring).

    ``keep`` keeps the single start's :class:`~cbh_exu.simulation.recording.Result` (its
    trajectory and robot) in :attr:`Evaluation.result`; ``progress`` shows a run's progress bar
    (single runs of the CLI); ``simulate_fn`` replaces :func:`cbh_exu.simulation.simulate` (tests
    stub the physics with it). A design that fails the checks (:func:`cbh_exu.checks.problems`)
    is a failed evaluation with the reason "design error: ..." and no run.
    """
    found = problems(p)
    if found:
        return Evaluation(p, failed_metrics("design error: " + "; ".join(found)))
    k = 1 if robust is None else robust
    if isinstance(k, bool) or not isinstance(k, int) or k < 1:
        raise ValueError(f"robust must be an integer >= 1 or null (got {robust!r})")
    if simulate_fn is not None:
        run = simulate_fn
    elif progress:
        def run(q: HopperParams) -> Result:
            return simulate(q, progress=True)
    else:
        run = simulate
    if k == 1:
        m, res = _one(p, run, keep)
        return Evaluation(p, m, [m], res)
    runs = [_one(q, run, False)[0] for q in starts(p, k)]
    return Evaluation(p, combine(runs), runs)
