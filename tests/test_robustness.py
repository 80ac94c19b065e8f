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

from cbh_exu.metrics import gait_metrics
from cbh_exu.params import HopperParams
from cbh_exu.simulation import simulate
from cbh_exu.studies.robustness import evaluate_robust, median_index, phase_starts, summarize

ROOT = Path(__file__).resolve().parent.parent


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


def test_evaluate_robust_takes_the_median_start() -> None:
    def fake(p: HopperParams) -> dict:
        return {"ok": True, "success": True, "speed": math.cos(p.head.initial_angle),
                "wall_time": 1.0}

    m = evaluate_robust(HopperParams(), 4, fake)
    # cos of 0, π/2, π, 3π/2 = 1, 0, -1, 0: median 0, min -1, max 1
    assert m["speed"] == pytest.approx(0.0, abs=1e-12) and m["speed_min"] == -1.0
    assert m["speed_max"] == 1.0 and m["wall_time"] == 4.0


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
    p = HopperParams().replace(sim={"t_end": 1.0})
    v = [simulate(p.replace(head={"initial_angle": a})).metrics["speed"] for a in (0, math.pi)]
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
        p = HopperParams().replace(design={"omega": omega},
                                   sim={"t_end": 1.0, "speed_window": 0.5})
        assert float(row["speed"]) == pytest.approx(simulate(p).metrics["speed"], rel=1e-6)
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
    p = HopperParams().replace(sim={"t_end": 1.0})
    v = sorted(simulate(p.replace(head={"initial_angle": 2 * math.pi * j / 3})).metrics["speed"]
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
