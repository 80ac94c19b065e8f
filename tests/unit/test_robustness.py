"""Coexisting gaits: gait detection, the K-phase robustness of a design, continuation, robust=K."""

from __future__ import annotations

import csv
import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from cbh_exu.analysis.metrics import gait_metrics
from cbh_exu.evaluate import combine, evaluate, median_index, summarize
from cbh_exu.evaluate import starts as phase_starts
from cbh_exu.params import HopperParams
from cbh_exu.params.models import DEFAULT_MODEL, apply_model

ROOT = Path(__file__).resolve().parents[2]


def synthetic_gait(lifts_every_turns: int | None, turns: int = 10, per_turn: int = 100,
                   height: float = 0.02) -> dict:
    """Back edge lifting once every ``lifts_every_turns`` rotor turns (None: never), front edge
    always on the ground and sliding."""
    n = turns * per_turn
    state = np.ones((n, 2), dtype=np.int8)
    state[:, 1] = 2
    z = np.zeros((n, 2))
    if lifts_every_turns:
        for k in range(0, turns, lifts_every_turns):
            a, b = k * per_turn + 20, k * per_turn + 60
            state[a:b, 0] = 0
            z[a:b, 0] = height * np.sin(np.linspace(0, np.pi, b - a))
    angle = np.linspace(0, 2 * np.pi * turns, n)
    return gait_metrics(state, z, angle)


def test_gait_of_one_lift_per_turn_is_a_1to1_hop() -> None:
    g = synthetic_gait(1)
    assert g["hop_1to1"] and g["gait"] == "hop_1to1" and g["lifting_point"] == 0
    assert g["lifts_per_turn"] == pytest.approx(1.0, abs=0.11)
    assert g["lift_height_median"] == pytest.approx(0.02, rel=0.01)
    assert g["flight_share"] == 0.0  # the front edge never leaves the ground
    assert g["slide_share"] > 0.5


def test_gait_every_other_turn_and_shuffle() -> None:
    assert synthetic_gait(2)["gait"] == "hop_other"
    assert synthetic_gait(None)["gait"] == "shuffle"
    assert synthetic_gait(1, height=1e-3)["gait"] == "shuffle"  # chatter is not a hop


def test_phase_starts_and_their_validation() -> None:
    p = HopperParams().replace(head={"initial_angle": 0.1})
    starts = phase_starts(p, 4, (0.0, 0.5))
    assert len(starts) == 8
    np.testing.assert_allclose([s.head.initial_angle for s in starts[:4]],
                               0.1 + np.arange(4) * math.pi / 2)
    assert {s.design.omega for s in starts} == {p.design.omega, p.design.omega + 0.5}
    with pytest.raises(ValueError, match="integer >= 1"):
        phase_starts(p, 0)
    with pytest.raises(ValueError, match="must be > 0"):
        phase_starts(p, 2, (-100.0,))


def test_summary_of_known_starts() -> None:
    runs = [{"ok": True, "success": True, "speed": v, "hop_1to1": v > 0.05}
            for v in (0.01, 0.09, 0.08, 0.02)]
    runs.append({"ok": False, "success": False, "speed": math.nan})
    s = summarize(runs)
    assert s["speed_median"] == pytest.approx(0.05) and s["speed_min"] == 0.01
    assert s["speed_max"] == 0.09 and s["hop_fraction"] == pytest.approx(2 / 5)
    assert s["success_fraction"] == pytest.approx(4 / 5) and s["n_starts"] == 5
    assert median_index(runs) == 3  # speeds sorted 0.01, 0.02 | 0.08, 0.09: the lower median


def test_the_rule_of_k_starts() -> None:
    """The one rule of cbh_exu.evaluate: median speed, the worst start's stress, any fall or
    yield and any failed start decide; the gait is the median start's."""
    def start(speed: float, ratio: float, *, gait: str = "shuffle", ok: bool = True,
              fallen: bool = False) -> dict:
        return {"ok": ok, "success": ok and not fallen and ratio < 1, "speed": speed,
                "distance": 8 * speed, "stress_ratio": ratio, "max_bending_stress": ratio * 2e8,
                "t_max_stress": ratio, "max_stress_position": 0.5, "yielded": ratio >= 1,
                "fallen": fallen, "gait": gait, "hop_1to1": gait == "hop_1to1",
                "wall_time": 1.0, "reason": "" if ok else "solver did not converge"}

    # cos of 0, π/2, π, 3π/2 = 1, 0, -1, 0: median 0, min -1, max 1
    runs = [start(1.0, 0.2, gait="hop_1to1"), start(0.0, 0.5), start(-1.0, 0.3),
            start(0.0, 0.1, gait="hop_other")]
    m = combine(runs)
    assert m["speed"] == pytest.approx(0.0, abs=1e-12) and m["speed_min"] == -1.0
    assert m["speed_max"] == 1.0 and m["wall_time"] == 4.0 and m["n_starts"] == 4
    assert m["stress_ratio"] == 0.5 and m["max_bending_stress"] == 1e8  # the worst start's
    assert m["success"] and m["success_fraction"] == 1.0 and m["hop_fraction"] == 0.25
    assert m["gait"] == "shuffle"  # the (lower) median start: speeds -1, 0, 0, 1 -> index 1
    yielding = combine([*runs[:3], start(0.0, 1.2)])
    assert not yielding["success"] and yielding["yielded"] and yielding["stress_ratio"] == 1.2
    falling = combine([*runs[:3], start(0.0, 0.1, fallen=True)])
    assert not falling["success"] and falling["fallen"]
    broken = combine([*runs[:3], start(float("nan"), float("nan"), ok=False)])
    assert not broken["success"] and not broken["ok"] and broken["speed"] == 0.0
    assert broken["reason"].startswith("start 3 of 4: solver did not converge")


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


#: what ``python -m cbh_exu`` computes without a model key (the converged model)
CLI_DEFAULT = apply_model(HopperParams(), DEFAULT_MODEL)


def run_cli(tmp: Path, *args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "cbh_exu", *args, f"hydra.run.dir={tmp}"],
                          cwd=ROOT, capture_output=True, text=True, timeout=600)


@pytest.mark.slow
def test_task_robustness_writes_one_row_per_start(tmp_path: Path) -> None:
    r = run_cli(tmp_path, "task=robustness", "task.n_phases=2", "sim.t_end=1", "workers=2")
    assert r.returncode == 0, r.stderr
    rows = list(csv.DictReader((tmp_path / "robustness.csv").open()))
    assert len(rows) == 2 and {row["start"] for row in rows} == {"0", "1"}
    m = json.loads((tmp_path / "metrics.json").read_text())
    for key in ("speed_median", "speed_min", "speed_max", "hop_fraction"):
        assert key in m
    # independent: the two starts simulated directly
    p = CLI_DEFAULT.replace(sim={"t_end": 1.0})
    v = [evaluate(p.replace(head={"initial_angle": a})).metrics["speed"] for a in (0, math.pi)]
    assert m["speed_min"] == pytest.approx(min(v), rel=1e-9)
    assert m["speed_max"] == pytest.approx(max(v), rel=1e-9)
    assert (tmp_path / "robustness.png").stat().st_size > 0


@pytest.mark.slow
def test_continuation_both_branches(tmp_path: Path) -> None:
    r = run_cli(tmp_path, "task=frequency", "continuation=both", "n=2", "sim.t_end=1",
                "sim.speed_window=0.5")
    assert r.returncode == 0, r.stderr
    rows = list(csv.DictReader((tmp_path / "continuation.csv").open()))
    assert [(row["branch"], float(row["omega"])) for row in rows] == [
        ("up", 18.5), ("up", 20.0), ("down", 20.0), ("down", 18.5)]
    # the first point of each branch starts from rest: it is the single run of 1 s
    for row, omega in ((rows[0], 18.5), (rows[2], 20.0)):
        p = CLI_DEFAULT.replace(design={"omega": omega},
                                sim={"t_end": 1.0, "speed_window": 0.5})
        assert float(row["speed"]) == pytest.approx(evaluate(p).metrics["speed"], rel=1e-6)
    assert (tmp_path / "continuation.png").stat().st_size > 0


@pytest.mark.slow
def test_continuation_refuses_a_structural_task(tmp_path: Path) -> None:
    r = run_cli(tmp_path, "task=size", "continuation=up", "n=2", "sim.t_end=1")
    assert r.returncode == 2 and "design.omega alone" in r.stderr


@pytest.mark.slow
def test_sweep_robust_scores_by_the_median_over_phases(tmp_path: Path) -> None:
    r = run_cli(tmp_path, "task=frequency", "eps=[19.45]", "robust=3", "sim.t_end=1",
                "workers=1")
    assert r.returncode == 0, r.stderr
    row = next(csv.DictReader((tmp_path / "results.csv").open()))
    p = CLI_DEFAULT.replace(sim={"t_end": 1.0})
    v = sorted(evaluate(p.replace(head={"initial_angle": 2 * math.pi * j / 3})).metrics["speed"]
               for j in range(3))
    assert float(row["speed"]) == pytest.approx(v[1], rel=1e-9)
    assert float(row["speed_min"]) == pytest.approx(v[0], rel=1e-9)
    assert row["n_starts"] == "3"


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
