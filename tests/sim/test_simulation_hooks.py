"""The public simulation hooks: contact-update policies (cbh_exu.simulation.contact_update) and
step callbacks.

A custom policy or hook plugs in through the public API only (``Simulation(p, update=...)``,
``Simulation.add_step_callback``) and leaves the physics bitwise unchanged; the Stepper, the shared
test checker (tests/support/checks.py) and the contact-update bench use nothing private of the
simulation (the last test reads their source).
"""

from __future__ import annotations

import ast
from pathlib import Path

import numpy as np
import pytest

from cbh_exu import contact as cl
from cbh_exu.params import CONTACT_UPDATES, HopperParams
from cbh_exu.simulation import Simulation, simulate, solver_settings
from cbh_exu.simulation.contact_update import (
    POLICIES,
    ContactUpdate,
    EventUpdate,
    StepUpdate,
    policy_for,
)

ROOT = Path(__file__).resolve().parents[2]
FIELDS = ("t", "q", "qt", "contact_fx", "contact_fz", "contact_state")


def hop(mode: str = "auto", t_end: float = 1.0, dt: float = 2.5e-3, **groups) -> HopperParams:
    """Table 4.1 design at ω = 20 rad/s, every step recorded."""
    return HopperParams().replace(design={"omega": 20.0}, **groups,
                                  sim={"t_end": t_end, "dt": dt, "contact_update": mode,
                                       "record_every": 1})


def assert_same_run(a, b) -> None:
    for name in FIELDS:
        assert np.array_equal(getattr(a.trajectory, name), getattr(b.trajectory, name)), name
    assert (a.steps, a.newton_iterations) == (b.steps, b.newton_iterations)


def test_step_callback_sees_every_accepted_step() -> None:
    """Step update on the kinematic tree at 2 ms: Exudyn halves some steps at contact kinks, so
    there are more accepted steps than t_end/dt; the hook sees each one, in order."""
    p = hop("step", dt=2e-3, beam={"formulation": "tree"})
    sim = Simulation(p)
    seen: list[tuple[float, np.ndarray]] = []
    sim.add_step_callback(lambda t, q, qt: seen.append((t, np.array(q))))
    res = sim.run()
    assert res.ok, res.reason
    t = np.array([s[0] for s in seen])
    assert len(seen) == res.steps == sim.steps > sim.n_steps  # halved steps counted (505 > 500)
    assert np.all(np.diff(t) > 0) and np.all(np.diff(t) <= p.sim.dt * (1 + 1e-9))
    assert t[-1] == pytest.approx(p.sim.t_end, abs=1e-9)
    assert np.array_equal(t, res.trajectory.t[1:])  # record_every = 1: the recorded steps
    assert np.array_equal(np.array([s[1] for s in seen]), res.trajectory.q[1:])
    assert_same_run(res, simulate(p))  # watching changes nothing


def test_step_callback_returning_false_ends_the_run() -> None:
    sim = Simulation(hop())
    sim.add_step_callback(lambda t, q, qt: sim.steps < 10)
    res = sim.run()
    assert not res.ok and res.reason.startswith("stopped by a step callback at t = 0.025")
    assert res.steps == 10 and len(res.trajectory.t) == 11  # t = 0 and 10 steps


class Recording:
    """Mixin for a contact-update policy: records s_n and s_{n+1} of every accepted step."""

    def __init__(self) -> None:
        super().__init__()
        self.log: list[tuple[float, list[cl.ContactState], list[cl.ContactState]]] = []

    def step(self, t, q, qt):
        start = self.start_states
        out = super().step(t, q, qt)
        self.log.append((t, start, [pt.state for pt in self.robot.points]))
        return out


class RecordingEventUpdate(Recording, EventUpdate):
    """The event update, recording its steps."""


class RecordingStepUpdate(Recording, StepUpdate):
    """The step update, recording its steps."""


@pytest.mark.parametrize(("mode", "policy"), [("event", RecordingEventUpdate),
                                              ("step", RecordingStepUpdate)])
def test_recording_policy_subclass_gives_the_default_run_bitwise(mode, policy) -> None:
    p = hop(mode)
    update = policy()
    sim = Simulation(p, update=update)
    res = sim.run()
    ref = simulate(p)
    assert res.ok and ref.ok
    assert_same_run(res, ref)
    log = update.log
    assert len(log) == res.steps
    # the states it saw are the recorded ones, and each step starts where the last one ended
    codes = np.array([[s.code for s in after] for _, _, after in log], dtype=np.int8)
    assert np.array_equal(codes, ref.trajectory.contact_state[1:])
    for (_, _, after), (_, start, _) in zip(log, log[1:], strict=False):
        assert start == after
    assert any(s.stance for _, _, after in log for s in after)  # the run does touch down
    if mode == "event":
        assert sim.n_event_resolves == update.n_resolves > 0


def test_the_policy_passed_wins_over_the_mode() -> None:
    """An event-mode p run with StepUpdate() is the step-mode run (and not the event run)."""
    forced = Simulation(hop("event"), update=StepUpdate())
    assert not forced.event
    a = forced.run()
    assert_same_run(a, simulate(hop("step")))
    b = simulate(hop("event"))
    assert not np.array_equal(a.trajectory.q, b.trajectory.q)
    # the policy's settings: only the event update asks for discontinuous iterations
    p = hop("event")
    dc_step = solver_settings(p, 10, update=StepUpdate()).timeIntegration.discontinuous
    dc_event = solver_settings(p, 10).timeIntegration.discontinuous
    assert dc_event.maxIterations == EventUpdate().max_solves + 1 != dc_step.maxIterations


def test_policies_cover_the_modes_and_serve_one_simulation() -> None:
    assert set(POLICIES) == set(CONTACT_UPDATES) - {"auto"}
    assert all(policy_for(m).mode == m for m in POLICIES)
    with pytest.raises(ValueError, match="unknown contact update 'auto'"):
        policy_for("auto")  # resolve it first (HopperParams.contact_update_mode)
    update = EventUpdate()
    Simulation(hop(t_end=0.01), update=update)
    with pytest.raises(RuntimeError, match="already serves"):
        Simulation(hop(t_end=0.01), update=update)
    with pytest.raises(TypeError, match="abstract method step"):  # a policy must have step()
        ContactUpdate()


#: the simulation area: these use the simulation's public API only
PUBLIC_ONLY = ("cbh_exu/simulation/run.py", "cbh_exu/simulation/stepper.py",
               "cbh_exu/simulation/contact_update.py", "cbh_exu/simulation/recording.py",
               "cbh_exu/evaluate.py", "tests/support/checks.py",
               "tests/sim/test_simulation_hooks.py", "bench/contact_update_study.py",
               "bench/profile_step.py", "examples")


def private_reach_through(source: str) -> list[str]:
    """``x._name`` where x is not ``self``/``cls`` (dunder names allowed): 'line: expr' each."""
    out = []
    for node in ast.walk(ast.parse(source)):
        if (isinstance(node, ast.Attribute) and node.attr.startswith("_")
                and not node.attr.startswith("__")
                and not (isinstance(node.value, ast.Name) and node.value.id in ("self", "cls"))):
            out.append(f"{node.lineno}: {ast.unparse(node)}")
    return out


def test_private_reach_through_is_detected() -> None:
    found = private_reach_through("self._a = sim._step + st.sim._post_step(1)")
    assert sorted(found) == ["1: sim._step", "1: st.sim._post_step"]
    assert private_reach_through("self._a = self.__class__; cls._b") == []


@pytest.mark.parametrize("where", PUBLIC_ONLY)
def test_no_private_reach_through_in_the_simulation_area(where) -> None:
    path = ROOT / where
    files = sorted(path.rglob("*.py")) if path.is_dir() else [path]
    assert files
    found = {str(f.relative_to(ROOT)): private_reach_through(f.read_text(encoding="utf-8"))
             for f in files}
    assert not any(found.values()), found
