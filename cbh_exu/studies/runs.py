"""The metrics of many designs: :func:`cbh_exu.evaluate.evaluate` of each on the one pool
(:func:`cbh_exu.studies.pool.map`), in input order, a design whose worker died twice reported
as a failed run with the reason ``"lost: ..."`` (what the studies that do not resume store)."""

from __future__ import annotations

from collections.abc import Sequence
from functools import partial
from typing import Any

from ..evaluate import evaluate, failed_metrics
from ..params import HopperParams
from . import pool

__all__ = ["metrics_of"]


def metrics_of(designs: Sequence[HopperParams], robust: int | None = None,
               workers: int | None = None, progress: str | None = None) -> list[dict[str, Any]]:
    """The metrics dict of every design (K = ``robust`` starts each: evaluate's one rule);
    ``progress``: the description of a bar of the runs on stderr (None: no bar)."""
    results = pool.map(partial(evaluate, robust=robust), designs, workers=workers,
                       progress=progress)
    return [failed_metrics(f"lost: {ev.reason}") if isinstance(ev, pool.Lost) else ev.metrics
            for ev in results]
