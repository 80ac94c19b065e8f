"""task=search in process: resume, interrupted and stale trials on a cheap analytic stand-in
(``support.stubs.stub``); short real hopper runs (sim.t_end 0.3 s, 8 elements): yielding designs
kept out, 2 worker processes give the trials of 1, the robust objective. Constraints and space:
tests/unit/test_search_space.py; the CLI: tests/system/test_search_cli.py."""

from __future__ import annotations

import math
import subprocess
import sys
from dataclasses import replace

import numpy as np
import pytest

pytest.importorskip("optuna")
pytest.importorskip("SALib")

from support.stubs import stub
from support.studies import SHORT, settings  # noqa: E402

from cbh_exu.evaluate import evaluate  # noqa: E402
from cbh_exu.evaluate import starts as phase_starts  # noqa: E402
from cbh_exu.params import HopperParams  # noqa: E402
from cbh_exu.studies.search import run_search  # noqa: E402
from cbh_exu.studies.trials import read_trials  # noqa: E402


def fake_run(p: HopperParams) -> dict:
    """A cheap stand-in for a simulation: speed peaks at thickness 1.4 mm, omega 22 rad/s."""
    d = p.design
    speed = 0.2 - 50 * (math.log(d.thickness / 1.4e-3)) ** 2 - 0.001 * (d.omega - 22) ** 2
    return {"ok": True, "success": True, "fallen": False, "yielded": False, "speed": speed,
            "stress_ratio": d.thickness / 2.2e-3, "lift_height_median": 0.02,
            "slide_share": 0.5, "gait": "hop_1to1", "wall_time": 0.0}


# ------------------------------------------------------------------------------------------------
# constraints (checked without a study in tests/unit/test_search_space.py)


@pytest.mark.slow
def test_a_search_keeps_yielding_designs_out(tmp_path):
    """Every design yields (yield strength 1 MPa): no best design, all trials infeasible."""
    base = SHORT.replace(design={"yield_strength": 1e6})
    res = run_search(base, settings(n_trials=3, sampler="random"), tmp_path, workers=1,
                     progress=False)
    assert len(res.rows) == 3 and res.best is None
    # the study holds the speed; the trial's Optuna constraint says the beam yielded
    assert all(r["yielded"] and not r["feasible"] and r["value"] == r["speed"] for r in res.rows)
    assert all(r["violation"] > 0 for r in res.rows)
    assert not (tmp_path / "best_design.yaml").exists()
    rows = read_trials(tmp_path / "trials.csv")
    assert [r["yielded"] for r in rows] == ["1"] * 3 and rows[0]["gait"]
    assert [r["success"] for r in rows] == ["0"] * 3  # yielded: the package's code 0


# ------------------------------------------------------------------------------------------------
# the study: resume, interruption, stale trials, determinism, sharing


def test_resume_continues_the_same_study(tmp_path):
    s = settings(sampler="cmaes", window=3)
    first = run_search(SHORT, replace(s, n_trials=4), tmp_path, workers=1, progress=False,
                       evaluate_fn=stub(fake_run))
    again = run_search(SHORT, replace(s, n_trials=7), tmp_path, workers=1, progress=False,
                       evaluate_fn=stub(fake_run))
    assert first.computed == 4 and again.computed == 3 and len(again.rows) == 7
    for a, b in zip(first.rows, again.rows[:4], strict=True):
        assert a["number"] == b["number"] and a["value"] == b["value"]
        assert all(a[k] == b[k] for k in s.space.names)
    # trial 0 is the composed design, the report's start
    assert all(again.rows[0][d.path] == pytest.approx(v) for d, v in
               zip(s.space.dims, s.space.values_of(SHORT).values(), strict=True))
    # the same again: nothing to compute
    assert run_search(SHORT, replace(s, n_trials=7), tmp_path, workers=1, progress=False,
                      evaluate_fn=stub(fake_run)).computed == 0
    with pytest.raises(ValueError, match="made with other settings.*sampler"):
        run_search(SHORT, replace(s, sampler="tpe"), tmp_path, workers=1, progress=False)


def test_interrupted_and_stale_trials_are_evaluated_again(tmp_path):
    import optuna

    calls = []

    def interrupting(p):
        calls.append(p)
        if len(calls) == 3:
            raise KeyboardInterrupt
        return fake_run(p)

    s = settings(sampler="random", window=2, n_trials=5)
    res = run_search(SHORT, s, tmp_path, workers=1, progress=False, evaluate_fn=stub(interrupting))
    assert res.interrupted and len(res.rows) == 2
    lost = calls[2].design
    # a trial left running by a process that died (a pid that no longer exists)
    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"],
                          capture_output=True, text=True).stdout.strip()
    from cbh_exu.studies.study import open_storage, owner

    study = optuna.load_study(study_name="search", storage=open_storage(None, tmp_path))
    t = study.ask({d.path: optuna.distributions.FloatDistribution(d.low, d.high, log=d.log)
                   for d in s.space.dims})
    t.set_user_attr("worker", owner().rsplit(":", 1)[0] + ":" + dead)
    stale = dict(t.params)
    res = run_search(SHORT, s, tmp_path, workers=1, progress=False, evaluate_fn=stub(fake_run))
    assert not res.interrupted and len(res.rows) == 5
    done = [{k: r[k] for k in s.space.names} for r in res.rows]
    assert stale in done  # the dead process's trial, evaluated again
    assert lost.thickness in [r["design.thickness"] for r in res.rows]  # the interrupted one


@pytest.mark.slow
def test_parallel_equals_serial_and_outputs(tmp_path):
    """Real short hops: 2 worker processes give the trials of 1 (a fixed ask/tell order)."""
    s = settings(sampler="tpe", n_trials=5, window=3, plots=True)
    serial = run_search(SHORT, s, tmp_path / "serial", workers=1, progress=False)
    parallel = run_search(SHORT, replace(s, plots=False), tmp_path / "parallel", workers=2,
                          progress=False)
    keys = ["number", "value", "speed", "max_bending_stress", "gait", *s.space.names]
    assert [[r.get(k) for k in keys] for r in serial.rows] == \
        [[r.get(k) for k in keys] for r in parallel.rows]
    out = tmp_path / "serial"
    for name in ("trials.csv", "search_summary.json", "search_history.png",
                 "search_parallel.png", "search_importance.png", "search_plots.html",
                 "study.journal"):
        assert (out / name).exists(), name
    header = (out / "trials.csv").read_text().splitlines()[0].split(",")
    for col in ("gait", "lift_height_median", "flight_share", "slide_share",
                "max_bending_stress", "stress_ratio", "design.thickness", "value"):
        assert col in header
    if serial.best is not None:
        assert (out / "best_design.yaml").exists() and (out / "conf/design/best.yaml").exists()


def test_robust_objective_takes_the_worst_stress_of_all_starts():
    m = evaluate(SHORT, robust=2).metrics
    singles = [evaluate(q).metrics for q in phase_starts(SHORT, 2)]
    assert m["n_starts"] == 2
    assert m["speed"] == pytest.approx(float(np.median([r["speed"] for r in singles])))
    assert m["max_bending_stress"] == max(r["max_bending_stress"] for r in singles)
