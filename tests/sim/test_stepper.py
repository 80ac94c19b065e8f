"""Step-by-step driving (cbh_exu.simulation.stepper) against a continuous
cbh_exu.simulation.run.simulate run."""

from __future__ import annotations

import numpy as np
import pytest

from cbh_exu.params import HopperParams
from cbh_exu.simulation import Simulation, simulate
from cbh_exu.simulation.stepper import OUTPUT_NAMES, Stepper, contact_output_names

# small model, short run: no step-size halving happens in it, so the runs must agree to round-off
P = HopperParams().replace(sim={"t_end": 0.5}, beam={"n_elements": 4})
TOL = 1e-12  # measured: 7e-15 in q for h = 1e-3, 1e-2, 5e-2


@pytest.fixture(scope="module")
def reference():
    res = simulate(P)
    assert res.ok, res.reason
    tr = res.trajectory
    tr.rotor_rel_omega = res.robot.kinematics(tr.q, tr.qt)["rotor_rel_omega"]
    return tr


def advance(st: Stepper, t: float, n: int, h: float = 1e-2, each=None) -> float:
    """``n`` communication steps of ``h`` [s] from ``t``; ``each(k)`` after step k; the new t."""
    for k in range(n):
        assert st.do_step(t, h), st.failure
        t += h
        if each is not None:
            each(k)
    return t


def run(p: HopperParams, h: float, t_end: float, **kw) -> Stepper:
    st = Stepper(p, **kw).initialize()
    advance(st, 0.0, int(round(t_end / h)), h)
    return st


@pytest.mark.parametrize("h", [1e-3, 1e-2, 5e-2])
def test_stepped_run_matches_continuous(reference, h):
    st = run(P, h, 0.5)
    tr = st.trajectory()
    assert tr.t.shape == reference.t.shape  # the same step sequence
    assert np.max(np.abs(tr.t - reference.t)) < 1e-15
    assert np.max(np.abs(tr.q - reference.q)) < TOL
    assert np.max(np.abs(tr.qt - reference.qt)) < 1e3 * TOL
    assert np.array_equal(tr.contact_state, reference.contact_state)
    st.close()


def test_outputs_and_record_off(reference):
    st = run(P, 1e-2, 0.5, record=False)
    out = st.outputs()
    assert set(out) == set(OUTPUT_NAMES) | set(contact_output_names(len(st.robot.points)))
    q_end = reference.q[-1]
    assert out["foot_x"] == pytest.approx(q_end[0], abs=TOL)
    assert out["forward_speed"] == pytest.approx(reference.qt[-1, 0], abs=1e-9)
    assert out["rotor_speed"] == pytest.approx(-reference.rotor_rel_omega[-1], abs=1e-9)
    assert out["contact0_state"] == reference.contact_state[-1, 0]
    st.close()


@pytest.mark.parametrize("h, sub", [(1.5e-3, 7.5e-4), (2.5e-3, 2.5e-3 / 3), (4e-4, 4e-4)])
def test_off_grid_steps_run_in_equal_sub_steps(h, sub):
    """A communication step that is not a multiple of sim.dt is integrated in ceil(h/dt) equal
    sub-steps: the run is the continuous run at sim.dt = h/ceil(h/dt)."""
    t_end = 0.3
    ref = simulate(P.replace(sim={"dt": sub, "t_end": t_end}))
    assert ref.ok, ref.reason
    st = Stepper(P).initialize()
    for k in range(round(t_end / h)):
        assert st.do_step(k * h, h), st.failure
    tr, rt = st.trajectory(), ref.trajectory
    assert tr.t.shape == rt.t.shape  # the same number of solver steps
    assert np.max(np.abs(tr.t - rt.t)) < 1e-12
    assert np.max(np.abs(tr.q - rt.q)) < 1e-9  # measured 0 for 1.5e-3, 2e-11 for 4e-4
    st.close()


def test_bad_step_request_raises_and_changes_nothing(reference):
    st = Stepper(P, record=False).initialize()
    assert st.do_step(0.0, 1e-2)
    for t, h, words in [(0.5, 1e-2, "contiguous"), (1e-2, float("nan"), "finite"),
                        (1e-2, -1e-3, ">= 0"), (1e-2, 1e-12, "shorter")]:
        with pytest.raises(ValueError, match=words):
            st.do_step(t, h)
        assert st.failure == ""
    advance(st, 1e-2, 2)  # goes on as if nothing had happened
    assert st.outputs()["foot_x"] == pytest.approx(reference.q[30, 0], abs=TOL)
    st.close()


def test_omega_command_takes_effect_at_next_step():
    st = Stepper(P, record=False).initialize()
    t = advance(st, 0.0, 30)
    st.set_omega_command(30.0)
    v_before = st.outputs()["rotor_speed"]
    st.do_step(t, 1e-2)
    assert st.outputs()["rotor_speed"] > v_before + 0.5  # the controller accelerates the rotor
    st.close()


def test_get_set_state_rerun_identical():
    st = Stepper(P, record=False).initialize()
    t0 = advance(st, 0.0, 10)
    state = st.get_state()
    first = []
    advance(st, t0, 10, each=lambda k: first.append(st.outputs()))
    st.set_state(state)
    again = []
    advance(st, t0, 10, each=lambda k: again.append(st.outputs()))
    assert again == first
    st.close()


@pytest.mark.parametrize("beam", [{"formulation": "tree"}, {"formulation": "bodies"},
                                  {"kind": "ancf", "n_elements": 4}])
def test_head_rotor_outputs_equal_the_kinematics(beam):
    """The outputs' shortcut (robot.head_rotor) reads what robot.kinematics computes."""
    p = HopperParams().replace(design={"omega": 20.0}, beam=beam, sim={"t_end": 0.6})
    res = Simulation(p).run()
    assert res.ok, res.reason
    tr, robot = res.trajectory, res.robot
    for k in (len(tr.t) // 3, len(tr.t) - 1):
        kin = robot.kinematics(tr.q[k], tr.qt[k])
        expected = (kin["head"][0, 0], kin["head"][0, 1], np.ravel(kin["rotor_rel_angle"])[0],
                    np.ravel(kin["rotor_rel_omega"])[0])
        np.testing.assert_allclose(robot.head_rotor(tr.q[k], tr.qt[k]), expected,
                                   rtol=0, atol=1e-14)
    assert abs(expected[3]) > 10.0  # the rotor spins: the relative speed is compared, not zeros
