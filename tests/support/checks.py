"""A checking Simulation shared by the contact-update tests (chains and ANCF)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import exudyn as exu
import numpy as np
import yaml

from cbh_exu import contact as cl
from cbh_exu.params import HopperParams, validate
from cbh_exu.simulation import Simulation
from cbh_exu.simulation.contact_update import EVENT_FORCE_TOL, EventUpdate, StepUpdate
from cbh_exu.simulation.stepper import Stepper

ROOT = Path(__file__).resolve().parents[2]


class ContactCheck:
    """Mixin for a contact-update policy: checks every accepted step's contact state against the
    state machine at its end, before the policy advances it.

    The foot points' position and velocity come from Exudyn's own body output (not from the
    package's ``points_kinematics``, whose ``q[0:3]`` shortcut is checked against it:
    ``kin_dev`` [m, m/s]). A step is *inconsistent* when ``update_state(end, s_n)`` has another
    force law than the state its solve used and changes a point's force by more than
    EVENT_FORCE_TOL (s_n: the step's start state; with the step update that is the state used).
    """

    robot: Any

    def __init__(self, **kw: Any) -> None:
        super().__init__(**kw)
        self.inconsistent = 0
        self.switches = 0  # accepted steps x points whose state differs from s_n (stance/slide)
        self.kin_dev = 0.0

    def step(self, t: float, q: np.ndarray, qt: np.ndarray) -> list[tuple[float, float, int]]:
        pc = self.robot.p.contact
        mbs, foot = self.robot.mbs, self.robot.foot
        start = self.start_states
        bad = False
        for j, (pt, *xv) in enumerate(self.robot.points_kinematics(q, qt)):
            s_n = start[j]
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
        return super().step(t, q, qt)


class CheckedEventUpdate(ContactCheck, EventUpdate):
    """The event update, checked."""


class CheckedStepUpdate(ContactCheck, StepUpdate):
    """The step update, checked."""


CHECKED = {"event": CheckedEventUpdate, "step": CheckedStepUpdate}


class CheckedSimulation(Simulation):
    """A :class:`Simulation` whose contact update (that of ``p``) is checked
    (:class:`ContactCheck`); the check's counters are read through."""

    def __init__(self, p: HopperParams):
        super().__init__(p, update=CHECKED[validate(p).contact_update_mode]())
        self.check: ContactCheck = self.update  # type: ignore[assignment]

    @property
    def inconsistent(self) -> int:
        return self.check.inconsistent

    @property
    def switches(self) -> int:
        return self.check.switches

    @property
    def kin_dev(self) -> float:
        return self.check.kin_dev


def assert_stepper_matches_run(p: HopperParams, h: float, min_resolves: int) -> Simulation:
    """The FMU path: a Stepper at communication steps ``h`` (a multiple of ``sim.dt``) gives the
    continuous run's trajectory, re-solves and guarded steps; returns the continuous run."""
    sim = Simulation(p)
    ref = sim.run()
    assert ref.ok and sim.n_event_resolves >= min_resolves, (ref.reason, sim.n_event_resolves)
    st = Stepper(p).initialize()
    try:
        t = 0.0
        for _ in range(int(round(p.sim.t_end / h))):
            assert st.do_step(t, h), st.failure
            t += h
        tr = st.trajectory()
        assert st.sim.n_event_resolves == sim.n_event_resolves
        assert st.sim.n_event_guarded == sim.n_event_guarded
        assert tr.t.shape == ref.trajectory.t.shape
        np.testing.assert_allclose(tr.t, ref.trajectory.t, rtol=0, atol=1e-12)
        assert np.max(np.abs(tr.q - ref.trajectory.q)) < 1e-12  # measured 0 (bitwise)
        assert np.array_equal(tr.contact_state, ref.trajectory.contact_state)
    finally:
        st.close()
    return sim


def preset(name: str) -> dict:
    """The keys a conf/sim preset sets on top of conf/sim/default.yaml."""
    data = yaml.safe_load((ROOT / "conf" / "sim" / f"{name}.yaml").read_text())
    return {k: v for k, v in data.items() if k != "defaults"}
