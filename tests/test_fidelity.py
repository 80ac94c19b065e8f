"""The fidelity comparison: rows, CSV and plots from compare() / run_from_config()."""

from __future__ import annotations

import csv
import math
from pathlib import Path

from omegaconf import OmegaConf

from cbh_exu.fidelity import FIELDS, compare, run_from_config
from cbh_exu.params import HopperParams


def test_compare_rows_structure_only() -> None:
    rows = compare(HopperParams(), (8, 16), (8, 16), (4, 8), simulate_runs=False)
    assert [(r["model"], r["n_elements"]) for r in rows] == [
        ("rigid_chain", 8), ("rigid_chain", 16), ("hencky_chain", 8), ("hencky_chain", 16),
        ("ancf", 4), ("ancf", 8)]
    by = {(r["model"], r["n_elements"]): r for r in rows}
    for r in rows:
        assert set(FIELDS) <= set(r)
        assert r["k_zz"] > 0 and 0 < r["f1_hz"] < r["f2_hz"] < r["f3_hz"]
    # the convergent models agree with each other far better than with the report's chain
    f_h, f_a, f_r = (by[("hencky_chain", 16)]["f1_hz"], by[("ancf", 8)]["f1_hz"],
                     by[("rigid_chain", 16)]["f1_hz"])
    assert abs(f_h / f_a - 1) < 0.05
    assert abs(f_r / f_a - 1) > abs(f_h / f_a - 1)


def test_run_from_config_writes_csv_and_plots(tmp_path: Path) -> None:
    cfg = OmegaConf.create({"task": {"name": "fidelity", "kind": "fidelity", "rigid_n": [4],
                                     "hencky_n": [4], "ancf_n": [4], "t_end": 0.2,
                                     "simulate": True}})
    assert run_from_config(cfg, HopperParams(), tmp_path) == 0
    with open(tmp_path / "fidelity.csv") as fh:
        rows = list(csv.DictReader(fh))
    assert [r["model"] for r in rows] == ["rigid_chain", "hencky_chain", "ancf"]
    for r in rows:
        assert r["ok"] == "True" and math.isfinite(float(r["speed"]))
        assert float(r["wall_time"]) > 0
    for name in ("stiffness", "frequencies", "speed", "hop_height", "success", "wall_time"):
        assert (tmp_path / f"fidelity_{name}.png").stat().st_size > 1000
