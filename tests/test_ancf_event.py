"""sim.contact_update = "event" with the ANCF beam (beam.kind = ancf).

The converged speeds are read from ``bench/ancf_reference.json`` (``bench/ancf_reference.py``:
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

import exudyn as exu
import numpy as np
import pytest
import yaml

from cbh_exu import contact as cl
from cbh_exu.metrics import compute_metrics
from cbh_exu.params import HopperParams, validate
from cbh_exu.simulation import EVENT_FORCE_TOL, Result, Simulation, simulate
from cbh_exu.stepper import Stepper

ROOT = Path(__file__).resolve().parent.parent
REFS = json.loads((ROOT / "bench" / "ancf_reference.json").read_text())["references"]
V_REF8 = REFS["ancf:8"]["v_ref"]  # [m/s]
V_REF16 = REFS["ancf:16"]["v_ref"]  # [m/s]
DT = 2.5e-3  # [s] the step of sim=fast


def hop(mode: str, dt: float = DT, t_end: float = 10.0, n: int = 8) -> HopperParams:
    """Table 4.1 design at ω = 20 rad/s with an ANCF beam of ``n`` elements."""
    return HopperParams().replace(design={"omega": 20.0}, beam={"kind": "ancf", "n_elements": n},
                                  sim={"dt": dt, "t_end": t_end, "contact_update": mode})


class CheckedSimulation(Simulation):
    """Checks every accepted step's contact state against its end (as tests/test_contact_update).

    The foot points' position and velocity come from Exudyn's own body output (not from the
    package's ``points_kinematics``, whose ``q[0:3]`` shortcut is checked against it:
    ``kin_dev`` [m, m/s]). A step is *inconsistent* when ``update_state(end, s_n)`` has another
    force law than the state its solve used and changes a point's force by more than
    EVENT_FORCE_TOL (s_n: the step's start state; with the step update that is the state used).
    """

    def __init__(self, p: HopperParams):
        super().__init__(p)
        self.inconsistent = 0
        self.switches = 0  # accepted steps x points whose state differs from s_n (stance/slide)
        self.kin_dev = 0.0

    def _step_contact(self, q, qt):
        pc = self.p.contact
        mbs, foot = self.robot.mbs, self.robot.foot
        bad = False
        for j, (pt, *xv) in enumerate(self.robot.points_kinematics(q, qt)):
            s_n = self._accepted[j] if self.event else pt.state
            local = [pt.local_x, 0.0, 0.0]
            pos = mbs.GetObjectOutputBody(foot, exu.OutputVariableType.Position, local)
            vel = mbs.GetObjectOutputBody(foot, exu.OutputVariableType.Velocity, local)
            x, z, vx, vz = float(pos[0]), float(pos[1]), float(vel[0]), float(vel[1])
            self.kin_dev = max(self.kin_dev, *(abs(a - b) for a, b in zip((x, z, vx, vz), xv,
                                                                         strict=True)))
            used = pt.state  # the state the accepted solve used
            again = cl.update_state(x, z, vx, vz, s_n, pc)
            if (used.stance, used.sliding) != (s_n.stance, s_n.sliding):
                self.switches += 1
            f_used = cl.force(x, z, vx, vz, used, pc)
            f_again = cl.force(x, z, vx, vz, again, pc)
            jump = abs(f_again[0] - f_used[0]) + abs(f_again[1] - f_used[1])
            same_law = (again.stance, again.sliding, again.slide_dir) == (
                used.stance, used.sliding, used.slide_dir)
            if not same_law and jump > EVENT_FORCE_TOL:
                bad = True
        self.inconsistent += bad
        return super()._step_contact(q, qt)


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
    for name, v_ref in (("ancf:8", 0.045768), ("ancf:16", 0.064519)):
        r = REFS[name]
        assert r["v_ref"] == pytest.approx(v_ref, abs=5e-7), name
        assert r["dts"] == [1e-4, 5e-5] and r["tol"]["newton_rel_tol"] <= 1e-8
        assert 1.5 < r["ratio"] < 3.0, name  # v(dt) − v(2 dt) halves with dt (1.9, 2.6)
        assert abs(r["diff"]) < 2e-3 * v_ref  # v(5e-5) − v(1e-4): 0.07 % / 0.12 %
        assert abs(r["event_vs_ref"]) < 1e-3, name  # event at 5e-5: +0.001 % / −0.027 %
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


def test_event_at_2_5_ms_meets_the_one_percent_rule_and_step_does_not(event_run, step_run) -> None:
    """ANCF 8, 10 s, dt 2.5 ms: the speed error against the stored converged reference."""
    err_event = event_run[1].metrics["speed"] / V_REF8 - 1.0
    err_step = step_run[1].metrics["speed"] / V_REF8 - 1.0
    assert abs(err_event) < 0.01, f"event {100 * err_event:+.2f} %"  # measured +0.55 %
    assert abs(err_step) > 0.02, f"step {100 * err_step:+.2f} %"  # measured −3.79 %
    assert abs(err_step) > 3.0 * abs(err_event)  # measured 6.9x


def test_stepper_runs_ancf_event_mode_like_simulate() -> None:
    """FMU path: communication steps of 4·dt give the continuous run's trajectory."""
    p = hop("event", t_end=1.0)
    sim = Simulation(p)
    ref = sim.run()
    assert ref.ok and sim.n_event_resolves > 10  # ~22 re-solves; step halvings too
    st = Stepper(p).initialize()
    try:
        t = 0.0
        for _ in range(100):
            assert st.do_step(t, 1e-2), st.failure
            t += 1e-2
        tr = st.trajectory()
        assert st.sim.n_event_resolves == sim.n_event_resolves
        assert st.sim.n_event_guarded == sim.n_event_guarded
        assert tr.t.shape == ref.trajectory.t.shape
        np.testing.assert_allclose(tr.t, ref.trajectory.t, rtol=0, atol=1e-12)
        assert np.max(np.abs(tr.q - ref.trajectory.q)) < 1e-12  # measured 0 (bitwise)
        assert np.array_equal(tr.contact_state, ref.trajectory.contact_state)
    finally:
        st.close()


def preset(name: str) -> dict:
    """The keys a conf/sim preset sets on top of conf/sim/default.yaml."""
    data = yaml.safe_load((ROOT / "conf" / "sim" / f"{name}.yaml").read_text())
    return {k: v for k, v in data.items() if k != "defaults"}


def test_ancf16_sim_fast_ancf_meets_the_one_percent_rule() -> None:
    p = HopperParams().replace(design={"omega": 20.0}, beam={"kind": "ancf", "n_elements": 16},
                               sim={**preset("fast_ancf"), "t_end": 10.0})
    assert p.sim.dt == 2e-3 and p.contact_update_mode == "event"
    res = simulate(p)
    assert res.ok, res.reason
    err = res.metrics["speed"] / V_REF16 - 1.0
    assert abs(err) < 0.01, f"ANCF 16 sim=fast_ancf: {100 * err:+.2f} %"  # measured -0.54 %


def test_ancf_default_is_event_and_meets_the_one_percent_rule() -> None:
    """Default (auto -> event, 1 ms) on ANCF 8; the step update is -1.4 % off there."""
    p = HopperParams().replace(design={"omega": 20.0}, beam={"kind": "ancf", "n_elements": 8},
                               sim={"t_end": 10.0})
    assert p.contact_update_mode == "event"
    res = simulate(p)
    assert res.ok, res.reason
    err = res.metrics["speed"] / V_REF8 - 1.0
    assert abs(err) < 0.01, f"ANCF 8 default: {100 * err:+.2f} %"
