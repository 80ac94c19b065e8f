"""Coexisting gaits: gait detection, phase starts and their validation, the summary and the rule
of K starts, on synthetic data. Runs: tests/sim/test_robustness_runs.py; the tasks through the
CLI: tests/system/test_robustness_cli.py."""

from __future__ import annotations

import math

import numpy as np
import pytest

from cbh_exu.analysis.metrics import gait_metrics
from cbh_exu.evaluate import combine, median_index, summarize
from cbh_exu.evaluate import starts as phase_starts
from cbh_exu.params import HopperParams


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
