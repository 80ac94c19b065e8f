"""Reading ``optimize_summary.csv``: the initial → final table of ``task=optimize``.

``task=optimize`` (:func:`cbh_exu.studies.optimize.write_optimize_outputs`) writes one row per
summarized quantity -- the design parameters ``design.depth`` [m], ``design.height`` [m],
``design.thickness`` [m], ``design.width`` [m], ``design.omega`` [rad/s],
``design.offset_angle`` [rad], and ``speed`` [m/s] -- with the columns ``quantity, initial,
final, ratio`` (ratio = final/initial, dimensionless). It is not a sweep's results table (no
``key`` column: the sweep reader of the time before the results store dropped every row of it and
left the optimization notebook's table empty); :func:`read_optimize_summary` returns its rows as
typed values and refuses a file without these columns.
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass
from pathlib import Path

__all__ = ["SUMMARY_COLUMNS", "SummaryRow", "read_optimize_summary"]

#: the columns of optimize_summary.csv, in order
SUMMARY_COLUMNS = ("quantity", "initial", "final", "ratio")


@dataclass(frozen=True)
class SummaryRow:
    """One quantity of the optimization: its initial and final value (SI units of the quantity:
    m, rad/s, rad or m/s) and their ratio final/initial [-] (NaN when the initial value is 0)."""

    quantity: str
    initial: float
    final: float
    ratio: float


def _number(text: str | None) -> float:
    try:
        return float(text) if text not in (None, "") else math.nan
    except ValueError:
        return math.nan


def read_optimize_summary(path: str | Path) -> list[SummaryRow]:
    """The rows of an ``optimize_summary.csv`` in file order (numbers as floats, NaN for an
    empty or non-numeric cell). Raises FileNotFoundError for a missing file and ValueError
    (one line) when the header lacks one of :data:`SUMMARY_COLUMNS`."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"no optimize summary at {path} (task=optimize writes it)")
    with path.open(newline="") as fh:
        reader = csv.DictReader(fh)
        missing = [c for c in SUMMARY_COLUMNS if c not in (reader.fieldnames or [])]
        if missing:
            raise ValueError(f"{path} is not an optimize summary: missing column(s)"
                             f" {', '.join(missing)}")
        return [SummaryRow(r["quantity"], _number(r["initial"]), _number(r["final"]),
                           _number(r["ratio"]))
                for r in reader if r.get("quantity")]
