"""optimize_summary.csv (task=optimize's initial -> final table) read back as written."""

from __future__ import annotations

import math

import pytest

from cbh_exu.params import HopperParams
from cbh_exu.studies.optimize import OptimizeResult, write_optimize_outputs
from cbh_exu.studies.optimize_summary import read_optimize_summary


def test_the_summary_reads_back_every_quantity(tmp_path):
    initial = HopperParams()
    final = initial.replace(design={"depth": 0.12, "omega": 21.0, "width": 0.045})
    res = OptimizeResult(initial, final, 0.02, 0.15, stages=[], sweeps=[], outdir=tmp_path)
    write_optimize_outputs(res)
    rows = {r.quantity: r for r in read_optimize_summary(tmp_path / "optimize_summary.csv")}
    assert set(rows) == {"design.depth", "design.height", "design.thickness", "design.width",
                         "design.omega", "design.offset_angle", "speed"}
    # Table 4.1 (current_param.m) and the values set above, typed in independently
    assert rows["design.depth"].initial == pytest.approx(0.1516)
    assert rows["design.depth"].final == pytest.approx(0.12)
    assert rows["design.depth"].ratio == pytest.approx(0.12 / 0.1516)
    assert rows["design.omega"].ratio == pytest.approx(21.0 / 19.45)
    assert rows["design.width"].ratio == pytest.approx(1.5)
    assert rows["design.height"].ratio == pytest.approx(1.0)
    assert (rows["speed"].initial, rows["speed"].final) == pytest.approx((0.02, 0.15))
    assert rows["speed"].ratio == pytest.approx(7.5)
    assert math.isnan(rows["design.offset_angle"].ratio)  # initial 0: no ratio


def test_a_file_that_is_not_a_summary_is_refused(tmp_path):
    path = tmp_path / "results.csv"
    path.write_text("task,index,eps,speed,key\nsize,0,1.0,0.1,abc\n")
    with pytest.raises(ValueError, match="missing column"):
        read_optimize_summary(path)
    with pytest.raises(FileNotFoundError, match="task=optimize writes it"):
        read_optimize_summary(tmp_path / "none.csv")
