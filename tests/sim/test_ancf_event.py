"""sim.contact_update = "event" with the ANCF beam (beam.kind = ancf).

The converged speeds are read from ``tests/data/ancf_reference.json`` (``bench/ancf_reference.py``:
Richardson extrapolation of the *step* update at dt = 1e-4 / 5e-5 with tight Newton tolerances,
cross-checked by the event update at 5e-5), not recomputed here and not derived from the mode
under test. Runs use ANCF 8 (0.7 s per 10 s hop at 2.5 ms) except the ANCF 16 rule check.

Why the accuracy test is a 10 s run against the stored reference and not a short run against a
small-step run computed here: on short ANCF runs (2-4 s) neither the speed (start transient)
nor the foot trajectory error ranks the two updates robustly (ANCF 8, 4 s: event 2.5 ms is
+1.7 %, step 2.5 ms −1.5 % off a step-2.5e-4 run; foot RMS error: event better at 2.5 ms, worse
at 1 and 2 ms). The 10 s speed is the quantity of the 1 % rule (issue 6) and separates the two
updates by 7x (ANCF 8 at 2.5 ms: event +0.55 %, step −3.8 %).
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from support.checks import CheckedSimulation, assert_stepper_matches_run, preset

from cbh_exu.analysis.metrics import compute_metrics
from cbh_exu.checks import validate
from cbh_exu.params import HopperParams
from cbh_exu.simulation import Result, Simulation, simulate

DATA = Path(__file__).resolve().parents[1] / "data"
REFS = json.loads((DATA / "ancf_reference.json").read_text())["references"]
V_REF8 = REFS["ancf:8"]["v_ref"]  # [m/s]
V_REF16 = REFS["ancf:16"]["v_ref"]  # [m/s]
DT = 2.5e-3  # [s] the step of sim=fast


def hop(mode: str, dt: float = DT, t_end: float = 10.0, n: int = 8) -> HopperParams:
    """Table 4.1 design at ω = 20 rad/s with an ANCF beam of ``n`` elements."""
    return HopperParams().replace(design={"omega": 21.0}, beam={"kind": "ancf", "n_elements": n},
                                  sim={"dt": dt, "t_end": t_end, "contact_update": mode})


def checked_run(p: HopperParams) -> tuple[CheckedSimulation, Result]:
    sim = CheckedSimulation(p)
    res = sim.run()
    assert res.ok, res.reason
    res.metrics = compute_metrics(res)
    return sim, res


@pytest.fixture(scope="module")
def event_run() -> tuple[CheckedSimulation, Result]:
    """10 s, ANCF 8, event update at 2.5 ms (sim=fast), default tolerances."""
    return checked_run(hop("event"))


@pytest.fixture(scope="module")
def step_run() -> tuple[CheckedSimulation, Result]:
    """The same with the step update at 2.5 ms."""
    return checked_run(hop("step"))


def test_event_is_accepted_for_ancf() -> None:
    p = validate(hop("event", t_end=0.2))
    sim = Simulation(p)
    assert sim.event and p.sim.contact_update == "event"
    res = sim.run()
    assert res.ok, res.reason
    assert sim.n_event_resolves > 0  # it re-solves already in the first 0.2 s (~5)


def test_stored_references_are_converged() -> None:
    """The stored numbers: step halvings converge at first order and the event update agrees."""
    for name, v_ref in (("ancf:8", 0.101213), ("ancf:16", 0.102516)):  # at 21 rad/s
        r = REFS[name]
        assert r["v_ref"] == pytest.approx(v_ref, abs=5e-7), name
        assert r["dts"] == [1e-4, 5e-5] and r["tol"]["newton_rel_tol"] <= 1e-8
        assert 1.2 < r["ratio"] < 3.2, name  # v(dt) − v(2 dt) falls with dt (3.0, 1.26)
        assert abs(r["diff"]) < 2e-3 * v_ref  # v(5e-5) − v(1e-4): 0.03 % / 0.07 %
        assert abs(r["event_vs_ref"]) < 1e-3, name  # event at 5e-5: +0.020 % / −0.015 %
        assert abs(r["tol_check"]["rel_change"]) < 1e-6  # Newton tolerance does not matter


def test_accepted_event_steps_are_fixed_points_of_update_state(event_run) -> None:
    sim, _ = event_run
    assert sim.kin_dev < 1e-12  # the foot points of the event logic are Exudyn's (1e-16)
    assert sim.n_event_resolves > 100  # it does re-solve (~220 switches in 10 s)
    assert sim.switches > 100  # and the re-solved state is the one accepted (223)
    # the only steps whose end would switch the force law again are the guarded ones
    assert sim.inconsistent == sim.n_event_guarded
    assert sim.n_event_guarded <= 0.05 * sim.n_event_resolves  # measured 1 of 222


def test_checker_sees_the_lag_of_the_step_update(step_run) -> None:
    """The same check on the step update fails at every switch: it can fail."""
    sim, _ = step_run
    assert sim.n_event_resolves == sim.n_event_guarded == 0
    assert sim.inconsistent > 100  # one lagged step per switch (measured 214)


def test_event_at_2_5_ms_meets_the_one_percent_rule(event_run) -> None:
    """ANCF 8, 10 s, dt 2.5 ms: the speed error against the stored converged reference (how
    far the step update is off there is a measurement: bench/bench_ancf.py, bench/RESULTS.md)."""
    err_event = compute_metrics(event_run[1])["speed"] / V_REF8 - 1.0
    assert abs(err_event) < 0.01, f"event {100 * err_event:+.2f} %"


def test_stepper_runs_ancf_event_mode_like_simulate() -> None:
    """FMU path: communication steps of 4·dt give the continuous run's trajectory."""
    assert_stepper_matches_run(hop("event", t_end=1.0), 1e-2, 10)  # ~22 re-solves


@pytest.mark.slow
def test_ancf16_sim_fast_ancf_meets_the_one_percent_rule() -> None:
    p = HopperParams().replace(design={"omega": 21.0}, beam={"kind": "ancf", "n_elements": 16},
                               sim={**preset("fast_ancf"), "t_end": 10.0})
    assert p.sim.dt == 2e-3 and p.contact_update_mode == "event"
    res = simulate(p)
    assert res.ok, res.reason
    err = compute_metrics(res)["speed"] / V_REF16 - 1.0
    assert abs(err) < 0.01, f"ANCF 16 sim=fast_ancf: {100 * err:+.2f} %"  # measured -0.54 %


@pytest.mark.slow
def test_ancf_default_is_event_and_meets_the_one_percent_rule() -> None:
    """Default (auto -> event, 1 ms) on ANCF 8; the step update is -1.4 % off there."""
    p = HopperParams().replace(design={"omega": 21.0}, beam={"kind": "ancf", "n_elements": 8},
                               sim={"t_end": 10.0})
    assert p.contact_update_mode == "event"
    res = simulate(p)
    assert res.ok, res.reason
    err = compute_metrics(res)["speed"] / V_REF8 - 1.0
    assert abs(err) < 0.01, f"ANCF 8 default: {100 * err:+.2f} %"
