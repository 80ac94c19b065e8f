"""task=sensitivity: Morris screening and Sobol indices, resolved or not, resumable.

The machinery is checked on analytic functions with known answers: a linear function's
elementary effects are its coefficients times the box's ranges (Morris μ* exactly, σ = 0); the
Ishigami function's Sobol indices have closed forms. The hopper study runs on stubbed physics
(the metrics from the design, no simulation) so that its bookkeeping is checked exactly. The
tasks through the CLI: tests/system/test_sensitivity_cli.py.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from cbh_exu.params import HopperParams
from cbh_exu.studies.sensitivity import (
    SensitivityError,
    morris_indices,
    resolution,
    run_sensitivity,
    saltelli_samples,
    sobol_indices,
)
from cbh_exu.studies.space import Dimension, parse_space


def test_morris_on_a_linear_function_gives_its_coefficients_and_the_ranking():
    dims = [Dimension("a", 0.0, 2.0), Dimension("b", 1.0, 2.0), Dimension("c", -1.0, 1.0)]

    def f(x: np.ndarray) -> dict:
        return {"y": 5.0 * x[:, 0] + 3.0 * x[:, 1] + 0.05 * x[:, 2]}

    idx, x, _ = morris_indices(dims, f, n_trajectories=10, num_levels=4, seed=1)
    assert x.shape == (10 * 4, 3)
    # the effect across the whole range: coefficient × range (μ* in y per unit of the box)
    np.testing.assert_allclose(idx["y"]["mu_star"], [10.0, 3.0, 0.1], rtol=1e-9)
    np.testing.assert_allclose(idx["y"]["sigma"], 0.0, atol=1e-9)  # no interaction
    r = resolution(idx["y"]["mu_star"], idx["y"]["mu_star_conf"], ["a", "b", "c"], 10)
    assert r.resolved and (r.top, r.runner_up) == ("a", "b")


def test_resolution_says_when_intervals_overlap_and_what_budget_would_separate():
    names = ["depth", "omega", "width"]
    r = resolution(np.array([1.0, 0.75, 0.1]), np.array([0.25, 0.25, 0.05]), names, 20)
    assert not r.resolved and (r.top, r.runner_up) == ("depth", "omega")
    # intervals shrink as 1/sqrt(runs): (0.25 + 0.25) / (1.0 - 0.75) = 2 -> 4x the budget
    assert r.needed == 80
    text = r.text("speed", "morris", "n_trajectories", "mu_star", "m/s")
    assert "not resolved at this budget" in text and "task.n_trajectories >= 80" in text
    s = resolution(np.array([0.2, 0.5]), np.array([0.3, 0.01]), ["a", "b"], 64, power_of_2=True)
    assert not s.resolved and s.top == "b" and s.needed == 1 << math.ceil(
        math.log2(64 * ((0.31) / 0.3) ** 2))
    ok = resolution(np.array([1.0, 0.5]), np.array([0.1, 0.1]), ["a", "b"], 20)
    assert ok.resolved and "most influential a" in ok.text("speed", "morris", "n", "mu_star", "")


def ishigami_indices(a: float = 7.0, b: float = 0.1) -> tuple[np.ndarray, np.ndarray]:
    """Closed-form first-order and total Sobol indices of f = sin x1 + a sin² x2 + b x3⁴ sin x1
    on [-π, π]³ (Ishigami & Homma 1990)."""
    v1 = 0.5 * (1 + b * math.pi**4 / 5) ** 2
    v2 = a**2 / 8
    v13 = b**2 * math.pi**8 * 8 / 225
    v = v1 + v2 + v13
    return np.array([v1, v2, 0.0]) / v, np.array([v1 + v13, v2, v13]) / v


def test_sobol_machinery_recovers_the_ishigami_indices():
    from SALib.test_functions import Ishigami

    dims = [Dimension(f"x{i}", -math.pi, math.pi) for i in (1, 2, 3)]
    idx, x, _ = sobol_indices(dims, lambda x: {"f": Ishigami.evaluate(x)}, n_base=1024, seed=3)
    s1, st = ishigami_indices()
    assert x.shape == (1024 * 5, 3)
    np.testing.assert_allclose(idx["f"]["S1"], s1, atol=0.04)
    np.testing.assert_allclose(idx["f"]["ST"], st, atol=0.04)
    assert np.all(idx["f"]["ST_conf"] > 0) and np.all(idx["f"]["ST_conf"] < 0.1)
    with pytest.raises(ValueError, match="power of 2"):
        saltelli_samples([Dimension("x", 0.0, 1.0)], 3, 0)


def stub_physics(monkeypatch, *, fail: bool = False) -> list:
    """Each design's metrics without a simulation: speed = 2 × depth + 0.1 × width [m/s], a hop
    where the thickness is above the design's; ``fail``: every run fails."""
    import cbh_exu.evaluate as ev

    calls = []
    base = HopperParams().design

    def metrics(p, window=None):
        calls.append(p)
        d = p.design
        if fail:
            return {"ok": False, "success": False, "reason": "solver did not converge"}
        return {"ok": True, "success": True, "speed": 2.0 * d.depth + 0.1 * d.width,
                "hop_1to1": d.thickness > base.thickness, "lift_height_median": 0.01,
                "cost_of_transport": 1.0, "stress_ratio": 0.1, "wall_time": 0.0}

    monkeypatch.setattr(ev, "simulate", lambda p, **_kw: p)
    monkeypatch.setattr(ev, "compute_metrics", metrics)
    return calls


BOX = {"design.depth": {"rel": 0.1}, "design.width": {"rel": 0.1},
       "design.thickness": {"rel": 0.05}}


def test_the_hopper_study_ranks_resumes_and_refuses_another_box(monkeypatch, tmp_path):
    calls = stub_physics(monkeypatch)
    base = HopperParams()
    space = parse_space(BOX, base)
    res = run_sensitivity(base, space, tmp_path, method="morris", n_trajectories=6,
                          workers=1, progress=False)
    assert res["runs"] == 6 * 4 and len(calls) == 24 and res["failed_runs"] == 0
    speed = res["resolution"]["speed"]
    assert speed["resolved"] and speed["top"] == "design.depth"  # 2 x depth >> 0.1 x width
    hop = res["resolution"]["hop_1to1"]
    assert hop["top"] == "design.thickness"  # the only parameter that moves the gait
    rows = {(r["output"], r["parameter"]): r for r in res["indices"]}
    d0 = base.design
    assert rows[("speed", "design.depth")]["mu_star"] == pytest.approx(2.0 * 0.2 * d0.depth)
    for f in ("sensitivity.csv", "sensitivity.png", "sensitivity_samples.csv",
              "sensitivity_summary.json"):
        assert (tmp_path / f).exists(), f
    again = run_sensitivity(base, space, tmp_path, method="morris", n_trajectories=6,
                            workers=1, progress=False)
    assert len(calls) == 24 and again["resolution"] == res["resolution"]  # nothing recomputed
    with pytest.raises(ValueError, match="another config"):
        run_sensitivity(base, space, tmp_path, method="morris", n_trajectories=7, workers=1,
                        progress=False)


def test_a_study_whose_every_run_failed_reports_no_indices(monkeypatch, tmp_path):
    stub_physics(monkeypatch, fail=True)
    base = HopperParams()
    with pytest.raises(SensitivityError, match="every one of the 16 runs failed"):
        run_sensitivity(base, parse_space(BOX, base), tmp_path, method="morris",
                        n_trajectories=4, workers=1, progress=False)
    assert not (tmp_path / "sensitivity.csv").exists()
