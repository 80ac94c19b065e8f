"""Coexisting gaits in runs: robust=K scores a design alike in a sweep and a search (stubbed
starts), and the continuation's downward branch ends every segment on its communication point.
Gait detection and the rule of K starts: tests/unit/test_robustness.py; the tasks through the
CLI: tests/system/test_robustness_cli.py."""

from __future__ import annotations

import math

import pytest

from cbh_exu.params import HopperParams


def stub_starts(monkeypatch) -> None:
    """Every start's metrics from its rotor phase (no physics): speeds and stress ratios
    differ per start, the third start's stress is the worst."""
    import cbh_exu.evaluate as ev

    def fake_simulate(p, **_kw):
        return p

    def fake_metrics(p, window=None):
        j = round(p.head.initial_angle / (math.pi / 2)) % 4
        ratio = (0.3, 0.5, 0.9, 0.4)[j]
        return {"ok": True, "success": True, "speed": (0.05, 0.02, 0.08, 0.01)[j],
                "distance": 0.4, "stress_ratio": ratio, "max_bending_stress": ratio * 241e6,
                "t_max_stress": 5.0, "max_stress_position": 0.2, "yielded": False,
                "fallen": False, "gait": "hop_1to1", "hop_1to1": True, "wall_time": 0.1,
                "reason": "", "lift_height_median": 0.02, "slide_share": 0.5}

    monkeypatch.setattr(ev, "simulate", fake_simulate)
    monkeypatch.setattr(ev, "compute_metrics", fake_metrics)


def test_a_sweep_and_a_search_with_robust_k_agree_on_a_design(monkeypatch, tmp_path) -> None:
    """Issue 18: the same design is the same success and stress in a sweep and a search."""
    from cbh_exu.app.task_files import load_task
    from cbh_exu.studies.search import SearchSettings, run_search
    from cbh_exu.studies.space import parse_space
    from cbh_exu.studies.sweep import run_sweep

    stub_starts(monkeypatch)
    base = HopperParams()
    sw = run_sweep(load_task("frequency"), base, [base.design.omega], tmp_path / "sweep",
                   workers=1, progress=False, plot=False, robust=4)
    row = sw.rows[0]
    space = parse_space({"design.omega": {"rel": 0.01}}, base)
    s = SearchSettings(space=space, n_trials=1, robust=4, plots=False)
    se = run_search(base, s, tmp_path / "search", workers=1, progress=False,
                    write_outputs=False)
    trial = se.rows[0]
    assert row["success"] == trial["success"] == 1  # one encoding: the report's code
    for key in ("stress_ratio", "max_bending_stress", "speed", "speed_min", "speed_max"):
        assert row[key] == trial[key], key
    assert row["stress_ratio"] == 0.9  # the worst start decides, in both


@pytest.mark.slow
def test_continuation_reaches_every_point_after_halved_steps() -> None:
    """The downward branch through 21 … 19.5 rad/s halves steps at contact kinks; every segment
    must still end on its communication point (before the Stepper's fix the last one ended with
    "the solver ended unexpectedly")."""
    from cbh_exu.studies.continuation import branch

    p = HopperParams().replace(sim={"t_end": 4.0, "speed_window": 3.0})
    rows = branch(p, [21.0, 20.5, 20.0, 19.5])
    assert [r["ok"] for r in rows] == [True] * 4, [r["reason"] for r in rows]
    assert rows[-1]["hop_1to1"]  # the hop carried down to 19.5 rad/s (from rest it shuffles)
