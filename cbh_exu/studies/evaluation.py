"""One design's evaluation for the studies (search, sensitivity, comparison) and their workers.

:func:`evaluate_design` simulates a design once (:func:`cbh_exu.studies.evaluate.evaluate`:
never raises, a failure is a failed result with its reason) or, with ``robust`` = K > 1, from K
initial rotor phases (:func:`cbh_exu.studies.robustness.evaluate_robust`: the median start's
metrics, speed = the median speed); the stress metrics are then the largest over all K starts,
so a design counts as yielding if any start bends it past the yield strength. The result is a
flat dict of plain values (JSON-safe: no numpy scalars), ready for a results table or an Optuna
trial's attributes.

:func:`executor` is the worker pool of :mod:`cbh_exu.studies.pool` (spawned processes that
ignore Ctrl-C and end with their parent; Exudyn imported once per worker; kept for the next study
of the process). :func:`map_ordered` evaluates many designs on it and returns the results in
input order (parallel == serial); Ctrl-C or SIGTERM ends its workers.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from concurrent.futures import Future
from typing import Any

import numpy as np

from ..analysis.stress import STRESS_KEYS
from ..params import HopperParams, ParameterError, validate
from . import pool as pools
from .pool import WorkerPool

__all__ = ["evaluate_design", "executor", "map_ordered", "plain"]


def plain(value: Any) -> Any:
    """``value`` as a plain Python value (numpy scalars → float/int/bool)."""
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, float | int | bool | str) or value is None:
        return value
    return str(value)


def evaluate_design(p: HopperParams, robust: int | None = None) -> dict[str, Any]:
    """The metrics of design ``p`` (module docstring); never raises."""
    from .evaluate import evaluate

    try:
        validate(p)
    except ParameterError as exc:
        return {"ok": False, "success": False, "speed": math.nan, "wall_time": 0.0,
                "reason": f"design error: {exc}"}
    if not robust or robust <= 1:
        m = evaluate(p)
    else:
        from .robustness import evaluate_robust

        starts: list[dict[str, Any]] = []

        def one(q: HopperParams) -> dict[str, Any]:
            r = evaluate(q)
            starts.append(r)
            return r

        m = evaluate_robust(p, int(robust), evaluate=one)
        ratios = [float(r.get("stress_ratio", math.nan)) for r in starts]
        if any(math.isfinite(x) for x in ratios):
            worst = starts[int(np.nanargmax(ratios))]
            m.update({k: worst.get(k, math.nan) for k in STRESS_KEYS})
            m["yielded"] = any(bool(r.get("yielded", False)) for r in starts)
            if m["yielded"]:
                m["success"] = False
    return {k: plain(v) for k, v in m.items()}


def _import_exudyn() -> None:
    import exudyn  # noqa: F401 -- pay the slow import once per worker, not per design


def executor(n_workers: int) -> WorkerPool:
    """The kept pool of ``n_workers`` (:func:`cbh_exu.studies.pool.get_pool`: spawned workers
    that end with their parent, Exudyn imported once each); :func:`release` it after a study,
    :func:`terminate` it after an interruption."""
    return pools.get_pool(n_workers, _import_exudyn)


def release(pool: WorkerPool) -> None:
    """A study is done with the pool: keep it for the next study of this process."""
    pools.release(pool)


def terminate(pool: WorkerPool) -> None:
    """End the pool's workers now (after Ctrl-C/SIGTERM or an error) and forget the pool."""
    pool.terminate()
    pools.drop(pool)


class _Done(Future):
    """A finished future (serial evaluation keeps the parallel code path)."""

    def __init__(self, fn: Callable[..., Any], *args: Any) -> None:
        super().__init__()
        self._call = (fn, args)

    def result(self, timeout: float | None = None) -> Any:  # evaluated when first asked
        if self._call is not None:
            fn, args = self._call
            self._call = None
            try:
                self.set_result(fn(*args))
            except Exception as exc:  # noqa: BLE001 -- delivered like a worker's exception
                self.set_exception(exc)
        return super().result(timeout)


def submit(ex: WorkerPool | None, fn: Callable[..., Any], *args: Any) -> Future:
    """``ex.submit(fn, *args)``, or a lazily evaluated future in this process when ``ex`` is
    None (serial: same order of work as the pool)."""
    return ex.submit(fn, *args) if ex is not None else _Done(fn, *args)


def map_ordered(fn: Callable[..., dict[str, Any]], args: Sequence[tuple[Any, ...]],
                workers: int = 1, progress: Callable[[int], None] | None = None
                ) -> list[dict[str, Any]]:
    """``[fn(*a) for a in args]`` on ``workers`` processes, in input order; ``progress(k)`` after
    each result. Ctrl-C ends the workers and re-raises."""
    n = max(1, min(int(workers), len(args)))
    if n <= 1:
        out = []
        for a in args:
            out.append(fn(*a))
            if progress:
                progress(len(out))
        return out
    ex = executor(n)
    try:
        with pools.sigterm_as_interrupt():
            futures = [ex.submit(fn, *a) for a in args]
            out = []
            for f in futures:
                out.append(f.result())
                if progress:
                    progress(len(out))
    except BaseException:
        terminate(ex)
        raise
    release(ex)
    return out
