"""Where the contact state machine advances: once per step after it (now) vs event-consistent steps.

The event variant is now the product's ``sim.contact_update=event`` (cbh_exu/contact_update.py,
tests/sim/test_contact_update.py); this script keeps the variants side by side as the record of the
study that chose it. It runs the package's policies (``lag`` = :class:`StepUpdate`, ``event`` =
:class:`EventUpdate`); ``refine`` is :class:`RefineUpdate` here, a subclass of the event policy.

Question: can a larger fixed step (2e-3 … 5e-3 s) keep the 10 s forward speed of the Table 4.1
design (design.omega = 20, default formulation and tolerances) within 1 % of the converged
reference, without changing the contact law of :mod:`cbh_exu.contact`?

Variants (all keep :func:`cbh_exu.contact.force` / :func:`cbh_exu.contact.update_state` as they are;
the state is constant during every Newton solve):

- ``lag``: ``sim.contact_update=step`` (state advanced after the step, from the accepted step's
  end: the step that crosses a switching condition is solved with the old state, the new one
  acts from the next step on).
- ``event``: event-consistent steps. A PostNewton user function evaluates
  ``s' = update_state(end of step, s_n)`` (``s_n``: state accepted at the step's start) on the
  converged step; if ``s'`` changes the contact force at the step's end (a stance/stick/slide/
  direction switch that matters; the airborne anchor that follows the point does not), it applies
  ``s'`` and returns a discontinuous error > tolerance, so Exudyn resets the step and re-solves it
  with ``s'``. Guards against chattering: at most ``--max-disc`` solves per step, and a candidate
  that flips back to an already tried state ends the iteration; then the step is accepted as in
  ``lag``. The post-step function sets the next step's state to ``update_state(end, s_n)``
  (keeping the anchor of a stick state applied in this step).
- ``refine``: the lagged update, but a step in which a state switch is detected is rejected and
  retried with ``--h-min`` (PostNewton ``recommendedStepSize``); the step size recovers after
  ``adaptiveStepRecoverySteps`` steps (x ``adaptiveStepIncrease``), so the switch is located to
  within ``h_min``.
- ``event+refine``: both (refine to ``h_min``, then an event-consistent step there).

    PYTHONPATH=. python bench/contact_update_study.py [--dts 1e-3 2e-3 3e-3 5e-3] [--repeats 3]
        [--variants lag event refine event+refine]

Speed error against the Richardson reference of ``tests/data/convergence_results.json`` (dt 1e-4
and 5e-5, tight Newton). Measured table and findings: bench/RESULTS.md, section "Contact update
study: step (lag) vs event vs refine".

How far the step update is off at sim=fast's step, a measured shortcoming that is no longer
asserted by a test (issue 18.6 moved
``tests/sim/test_contact_update.py::test_step_mode_is_not_within_one_percent_at_dt_2_5e_3``
here)::

    PYTHONPATH=. python bench/contact_update_study.py --dts 2.5e-3 --variants lag event --repeats 1

The ``event`` variant is now the opt-in ``sim.contact_update = "event"`` of
:class:`cbh_exu.simulation.run.Simulation` (``lag`` = the default ``"step"``), with one change: the
force-jump threshold is per foot corner (contact.points 2 and 4 decide alike); same speeds here.
"""

from __future__ import annotations

import argparse
import json
import math
import statistics
import sys
import time
from pathlib import Path

import exudyn as exu
import numpy as np

from cbh_exu.analysis.metrics import compute_metrics
from cbh_exu.params import HopperParams
from cbh_exu.simulation import Simulation
from cbh_exu.simulation.contact_update import (
    EVENT_FORCE_TOL,
    ContactUpdate,
    EventUpdate,
    StepUpdate,
)

HERE = Path(__file__).resolve().parent
VARIANTS = ("lag", "event", "refine", "event+refine")
V_FLOOR = 0.1  # [m/s] error scale as in convergence_study (1 % rule: 1 mm/s at omega 19.45)
FORCE_TOL = EVENT_FORCE_TOL  # [N] force jump per corner at the step end that counts as a switch


def reference_speed(omega: float = 20.0) -> float:
    """2·v(5e-5) − v(1e-4) of the reference runs at ``omega`` in convergence_results.json."""
    cache = json.loads((HERE.parent / "tests" / "data" / "convergence_results.json").read_text())
    v = {}
    for k, r in cache.items():
        f = dict(item.split("=", 1) for item in k.split("|"))
        if float(f["omega"]) == omega and f["rel"] == "1e-10" and float(f["dt"]) in (1e-4, 5e-5):
            v[float(f["dt"])] = r["speed"]
    return 2.0 * v[5e-5] - v[1e-4]


def params(dt: float, omega: float = 20.0, rel: float | None = None,
           mode: str = "event") -> HopperParams:
    sim = {"dt": dt, "t_end": 10.0, "contact_update": mode}
    if rel is not None:
        sim["newton_rel_tol"] = rel
    return HopperParams().replace(design={"omega": omega}, sim=sim)


class RefineUpdate(EventUpdate):
    """``refine`` (``consistent=False``) / ``event+refine``: a step whose end switches some
    point's force law is rejected and retried at ``h_min`` (PostNewton ``recommendedStepSize``);
    there the lagged (``refine``) or event-consistent (``event+refine``) update applies."""

    def __init__(self, dt: float, *, consistent: bool, h_min: float = 1e-4,
                 max_solves: int = 3, recovery_steps: int = 2, increase: float = 2.0):
        super().__init__(max_solves=max_solves, force_tol=FORCE_TOL)
        self.dt = dt
        self.consistent = consistent
        self.h_min = h_min
        self.recovery_steps = recovery_steps
        self.increase = increase
        self.t_accepted = 0.0  # end of the last accepted step
        self.n_rejects = 0  # steps rejected for a smaller step

    def adjust_settings(self, ss: exu.SimulationSettings) -> None:
        super().adjust_settings(ss)
        ti = ss.timeIntegration
        ti.minimumStepSize = min(self.h_min, self.dt) * 0.5
        ti.adaptiveStepRecoverySteps = self.recovery_steps
        ti.adaptiveStepIncrease = self.increase

    def after_solve(self, t: float, q: np.ndarray, qt: np.ndarray) -> tuple[float, float]:
        _, proposals, jump_total = self.switch_proposals(self.robot.points_kinematics(q, qt))
        if proposals and t - self.t_accepted > self.h_min * (1.0 + 1e-9):
            self.n_rejects += 1
            return max(jump_total, 2.0 * FORCE_TOL), self.h_min
        if not self.consistent:
            return 0.0, -1.0  # lagged update after the step
        return super().after_solve(t, q, qt)

    def step(self, t: float, q: np.ndarray, qt: np.ndarray) -> list[tuple[float, float, int]]:
        self.t_accepted = t
        return super().step(t, q, qt)


def policy(variant: str, dt: float, *, h_min: float = 1e-4, max_disc: int = 3) -> ContactUpdate:
    """The contact-update policy of a study variant."""
    if variant == "lag":
        return StepUpdate()
    if variant == "event":
        return EventUpdate(max_solves=max_disc, force_tol=FORCE_TOL)
    return RefineUpdate(dt, consistent=variant == "event+refine", h_min=h_min,
                        max_solves=max_disc)


def run_once(variant: str, dt: float, omega: float = 20.0, rel: float | None = None,
             **kw) -> dict:
    c0, t0 = time.process_time(), time.perf_counter()
    p = params(dt, omega, rel, "step" if variant == "lag" else "event")
    update = policy(variant, dt, **kw)
    sim = Simulation(p, update=update)
    res = sim.run()
    m = compute_metrics(res)
    return {"ok": res.ok, "reason": res.reason, "speed": m["speed"],
            "fallen": m["fallen"], "wall": time.perf_counter() - t0,
            "cpu": time.process_time() - c0, "solve": res.wall_time, "steps": res.steps,
            "newton": res.newton_iterations,
            "disc": int(sim.solver.it.discontinuousIterationsCount),
            "resolves": update.n_resolves, "rejects": getattr(update, "n_rejects", 0),
            "unresolved": update.n_guarded}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--dts", type=float, nargs="*", default=[1e-3, 2e-3, 3e-3, 5e-3])
    ap.add_argument("--variants", nargs="*", default=list(VARIANTS), choices=VARIANTS)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--omega", type=float, default=20.0, help="design.omega (20 or 19.45)")
    ap.add_argument("--rel", type=float, default=None, help="sim.newton_rel_tol (default: 1e-4)")
    ap.add_argument("--h-min", type=float, default=1e-4, help="refine: step at a switch [s]")
    ap.add_argument("--max-disc", type=int, default=3, help="event: solves per step at most")
    ap.add_argument("--json", type=Path, default=None, help="write the rows here")
    a = ap.parse_args(argv)
    v_ref = reference_speed(a.omega)
    scale = max(abs(v_ref), V_FLOOR)
    kw = {"omega": a.omega, "rel": a.rel, "h_min": a.h_min, "max_disc": a.max_disc}
    rows = []
    for dt in a.dts:
        for var in a.variants:
            runs = []
            for _ in range(a.repeats):
                runs.append(run_once(var, dt, **kw))
            r = dict(runs[-1])
            for k in ("wall", "cpu", "solve"):
                r[k] = statistics.median(x[k] for x in runs)
            r.update(variant=var, dt=dt, err=(r["speed"] - v_ref) / scale)
            rows.append(r)
            print(f"  {var:<12} dt={dt:.1e} speed={r['speed']:.6f} err={100 * r['err']:+.2f}%"
                  f" cpu={r['cpu']:.3f}s", file=sys.stderr, flush=True)
    print(f"10 s hop, Table 4.1 design, design.omega = {a.omega:g}, default formulation; v_ref"
          f" = {v_ref:.6f} m/s, err = (v - v_ref)/max(|v_ref|, {V_FLOOR} m/s); median of"
          f" {a.repeats} (cpu/wall: build + solve + metrics)")
    hdr = (f"{'variant':<12} {'dt':>7} {'speed':>9} {'err':>7} {'cpu[s]':>7} {'wall[s]':>7}"
           f" {'steps':>6} {'newton':>7} {'N/step':>6} {'disc':>6} {'resolve':>7}"
           f" {'reject':>6} {'unres':>5}")
    print(hdr)
    print("-" * len(hdr))
    for r in rows:
        flag = "" if r["ok"] and not r["fallen"] else f"  FAILED {r['reason']}"
        print(f"{r['variant']:<12} {r['dt']:7.1e} {r['speed']:9.6f} {100 * r['err']:+6.2f}%"
              f" {r['cpu']:7.3f} {r['wall']:7.3f} {r['steps']:6d} {r['newton']:7d}"
              f" {r['newton'] / max(1, r['steps']):6.2f} {r['disc']:6d} {r['resolves']:7d}"
              f" {r['rejects']:6d} {r['unresolved']:5d}{flag}")
    if a.json:
        a.json.write_text(json.dumps(rows, indent=1))
    return 0 if all(math.isfinite(r["speed"]) for r in rows) else 1


if __name__ == "__main__":
    sys.exit(main())
