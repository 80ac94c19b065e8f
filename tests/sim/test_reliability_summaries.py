"""Nothing lost, round two (issue 19): the summaries of studies whose runs all (or partly) failed
say so and exit 1 (stubbed evaluations, in process). The CLI in subprocesses:
tests/system/test_reliability.py."""

from __future__ import annotations

import re
from pathlib import Path

import pytest
import yaml
from omegaconf import OmegaConf

ROOT = Path(__file__).resolve().parents[2]


# ------------------------------------------------------------------------------------------------
# summaries of failed runs (case 9)


def _every_run(monkeypatch, **metrics) -> None:
    """Every simulation's metrics without physics (serial studies run in this process)."""
    import cbh_exu.evaluate as ev

    base = {"ok": True, "success": True, "fallen": False, "wall_time": 0.0, "speed": 0.05,
            "stress_ratio": 0.1, "reason": ""}
    monkeypatch.setattr(ev, "simulate", lambda p, **_kw: p)
    monkeypatch.setattr(ev, "compute_metrics", lambda p, window=None: {**base, **metrics})


def _cfg(task: str, **top) -> OmegaConf:
    data = {"task": yaml.safe_load((ROOT / "conf" / "task" / f"{task}.yaml").read_text()),
            "eps": None, "n": None, "workers": 1, "robust": None, "continuation": None,
            "animate": False}
    data.update(top)
    return OmegaConf.create(data)


def test_robustness_over_starts_that_all_fell_says_so_and_fails(tmp_path, monkeypatch, capsys):
    from cbh_exu.app.runners import run_robustness
    from cbh_exu.params import HopperParams

    _every_run(monkeypatch, success=False, fallen=True, speed=0.01, reason="fell")
    assert run_robustness(_cfg("robustness"), HopperParams(), tmp_path) == 1
    err = capsys.readouterr()
    assert "robustness: speed median" not in err.out
    assert "error: robustness: none of the 8 starts succeeded (8 ran to the end, 8 fell" in err.err


def test_robustness_of_some_good_starts_headlines_how_many(tmp_path, monkeypatch, capsys):
    from cbh_exu.app.runners import run_robustness
    from cbh_exu.params import HopperParams

    _every_run(monkeypatch)
    assert run_robustness(_cfg("robustness"), HopperParams(), tmp_path) == 0
    assert "8 of 8 starts succeeded" in capsys.readouterr().out


def test_sensitivity_of_failed_runs_reports_no_indices(tmp_path, monkeypatch, capsys):
    from cbh_exu.app.runners import run_sensitivity
    from cbh_exu.params import HopperParams

    _every_run(monkeypatch, ok=False, success=False, speed=float("nan"), reason="solver")
    cfg = _cfg("sobol")
    cfg.task.n_base = 2
    assert run_sensitivity(cfg, HopperParams(), tmp_path) == 1
    out = capsys.readouterr()
    assert "depends most on" not in out.out
    assert re.search(r"error: sensitivity: every one of the \d+ runs failed \(solver\): no indices",
                     out.err), out.err


def test_a_sweep_whose_every_point_failed_exits_1(tmp_path, monkeypatch, capsys):
    from cbh_exu.app.runners import run_sweep
    from cbh_exu.params import HopperParams

    _every_run(monkeypatch, ok=False, success=False, speed=float("nan"), reason="solver")
    p = HopperParams().replace(sim={"t_end": 0.3}, beam={"n_elements": 8})
    assert run_sweep(_cfg("size", eps=[0.9, 1.0, 1.1]), p, tmp_path) == 1
    assert "every one of the 3 points failed (solver)" in capsys.readouterr().err


@pytest.mark.slow
def test_optimize_files_have_the_mode_of_a_plain_open(tmp_path, monkeypatch):
    """Issue 19 case 0: a sweep's and an optimize run's files honour the umask (0640 under
    027), as a plain open() does, so that collaborators on a shared file system can read them."""
    import os

    from cbh_exu.app.runners import run_optimize
    from cbh_exu.params import HopperParams

    _every_run(monkeypatch)
    old = os.umask(0o027)
    try:
        assert run_optimize(_cfg("optimize", n=2, confirm=False), HopperParams(), tmp_path) == 0
    finally:
        os.umask(old)
    names = ["optimize_summary.csv", "optimize_stages.csv", "best_design.yaml",
             "01_frequency/results.csv", "01_frequency/best_design.yaml"]
    for name in names:
        assert (tmp_path / name).stat().st_mode & 0o777 == 0o640, name
