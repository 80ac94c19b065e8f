"""sim.contact_update = "event" (event-consistent contact steps) against "step" and the reference.

The reference speed is the Richardson extrapolation 2·v(5e-5) − v(1e-4) of the tight-Newton runs
stored in tests/data/convergence_results.json (written by bench/convergence_study.py with the
default "step" update, which has the same limit as dt → 0): an independent number, not
re-derived from the mode under test.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from support.checks import CheckedSimulation, assert_stepper_matches_run, preset

from cbh_exu.analysis.metrics import compute_metrics
from cbh_exu.checks import validate
from cbh_exu.params import HopperParams, ParameterError
from cbh_exu.simulation import Simulation, simulate

DATA = Path(__file__).resolve().parents[1] / "data"
DT = 2.5e-3


def reference_speed(omega: float = 20.0) -> float:
    cache = json.loads((DATA / "convergence_results.json").read_text())
    v = {}
    for key, r in cache.items():
        f = dict(item.split("=", 1) for item in key.split("|"))
        if (float(f["omega"]) == omega and f["rel"] == "1e-10" and f["points"] == "2"
                and f["backend"] == "python" and float(f["dt"]) in (1e-4, 5e-5)):
            v[float(f["dt"])] = r["speed"]
    return 2.0 * v[5e-5] - v[1e-4]


V_REF = reference_speed()


def hop(mode: str, dt: float = DT, t_end: float = 10.0, **groups) -> HopperParams:
    sim = {"dt": dt, "t_end": t_end, "contact_update": mode, **groups.pop("sim", {})}
    return HopperParams().replace(design={"omega": 20.0}, sim=sim, **groups)


@pytest.fixture(scope="module")
def event_run():
    sim = CheckedSimulation(hop("event"))
    res = sim.run()
    assert res.ok, res.reason
    res.metrics = compute_metrics(res)
    return sim, res


def test_event_mode_is_within_one_percent_at_dt_2_5e_3(event_run):
    _, res = event_run
    assert V_REF == pytest.approx(0.101673, abs=5e-6)  # tests/data/convergence_results.json
    err = (compute_metrics(res)["speed"] - V_REF) / V_REF
    assert abs(err) < 0.01, f"event: {100 * err:+.2f} %"  # measured -0.45 %


def test_sim_fast_preset_is_within_one_percent():
    p = HopperParams().replace(design={"omega": 20.0}, sim={**preset("fast"), "t_end": 10.0})
    assert p.sim.dt == 2.5e-3 and p.contact_update_mode == "event"
    res = simulate(p)
    assert res.ok, res.reason
    err = (compute_metrics(res)["speed"] - V_REF) / V_REF
    assert abs(err) < 0.01, f"sim=fast: {100 * err:+.2f} %"  # measured -0.45 %


def test_accepted_steps_are_fixed_points_of_update_state(event_run):
    sim, res = event_run
    assert sim.n_event_resolves > 50  # it does re-solve (~200 switches in 10 s)
    assert sim.switches > 50  # and the re-solved state is the one accepted
    # the only steps whose end state would switch the force law again are the guarded ones
    assert sim.inconsistent == sim.n_event_guarded
    assert sim.n_event_guarded <= 0.05 * sim.n_event_resolves


def test_event_mode_is_deterministic(event_run):
    _, a = event_run
    b = simulate(hop("event"))
    for name in ("t", "q", "qt", "contact_fx", "contact_fz", "contact_state"):
        assert np.array_equal(getattr(a.trajectory, name), getattr(b.trajectory, name)), name
    assert a.newton_iterations == b.newton_iterations and a.steps == b.steps
    assert compute_metrics(a)["speed"] == compute_metrics(b)["speed"]


def test_event_mode_two_points_equal_four_points():
    tight = {"newton_rel_tol": 1e-10, "newton_abs_tol": 1e-12}
    two = Simulation(hop("event", t_end=2.0, sim=tight))
    four = Simulation(hop("event", t_end=2.0, sim=tight, contact={"points": 4}))
    ra, rb = two.run(), four.run()
    assert ra.ok and rb.ok
    assert two.n_event_resolves > 0 and two.n_event_resolves == four.n_event_resolves
    a, b = ra.trajectory, rb.trajectory
    assert np.array_equal(a.t, b.t)
    np.testing.assert_allclose(b.q, a.q, rtol=0, atol=1e-10)
    np.testing.assert_allclose(b.qt, a.qt, rtol=0, atol=1e-7)
    for j2, (j4a, j4b) in ((0, (0, 1)), (1, (2, 3))):
        np.testing.assert_allclose(b.contact_fz[:, j4a] + b.contact_fz[:, j4b],
                                   a.contact_fz[:, j2], rtol=0, atol=1e-8)
        assert np.array_equal(b.contact_state[:, j4a], a.contact_state[:, j2])
        assert np.array_equal(b.contact_state[:, j4b], a.contact_state[:, j2])


def test_stepper_runs_event_mode_like_simulate():
    assert_stepper_matches_run(hop("event", dt=1e-3, t_end=0.5, beam={"n_elements": 4}), 1e-2, 1)


@pytest.mark.slow
def test_default_is_event_and_within_one_percent():
    """auto = event for every beam kind: on the report's (hopping) robot the event update meets
    the 1 % rule at the default 1 ms against the converged reference (what the step update
    misses there is a measurement: bench/contact_update_study.py, bench/RESULTS.md)."""
    assert HopperParams().contact_update_mode == "event"
    ev = simulate(hop("auto", dt=1e-3))
    assert ev.ok
    assert abs(compute_metrics(ev)["speed"] / V_REF - 1) < 0.01


def test_auto_is_event_for_every_beam_kind():
    p = HopperParams()
    assert p.sim.contact_update == "auto"
    for kind in ("rigid_chain", "hencky_chain", "ancf"):
        assert p.replace(beam={"kind": kind}).contact_update_mode == "event"
    assert p.replace(sim={"contact_update": "step"}).contact_update_mode == "step"
    assert Simulation(p.replace(sim={"t_end": 0.01})).event
    assert not Simulation(p.replace(sim={"t_end": 0.01, "contact_update": "step"})).event


@pytest.mark.parametrize("value", ["events", "", "EVENT", 1])
def test_invalid_value_is_refused(value):
    with pytest.raises(ParameterError, match=r"sim\.contact_update.*allowed: auto, step, event"):
        validate(HopperParams().replace(sim={"contact_update": value}))


def test_symbolic_backend_event_mode_agrees(event_run):
    sim_py, res_py = event_run
    sim = Simulation(hop("event", contact={"backend": "symbolic"}))
    res = sim.run()
    assert res.ok, res.reason
    v = compute_metrics(res)["speed"]
    assert sim.n_event_resolves == sim_py.n_event_resolves
    assert v == pytest.approx(compute_metrics(res_py)["speed"], rel=1e-7)  # measured 2e-9
