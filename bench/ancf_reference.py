"""Converged forward speed of the ANCF hopper (Table 4.1 design, ω = OMEGA, 10 s, N = 8, 16).

(The tolerance figures below predate the report's robot of 2026-12-15; the measured references:
bench/RESULTS.md.)

The reference of each model is the Richardson extrapolation ``2·v(dt/2) − v(dt)`` of the default
``sim.contact_update = "step"`` at the two smallest steps of :data:`STEP_DTS` (the speed error of
the step update is first order in dt: a switch acts one step late). A third, coarser step checks
that the runs are in the asymptotic range: the differences of successive halvings,
``v(dt) − v(2·dt)``, must shrink by ~2 (stored as ``ratio``). The ``"event"`` update is run at
the small steps of :data:`EVENT_DTS` as a cross-check: both updates must tend to the same limit.

Newton tolerances (:data:`REF_TOL`): ``newton_rel_tol`` 1e-10, ``newton_abs_tol`` 1e-7. The
ANCF residual (|r|/n_coords, N) has a round-off floor of ~1e-8 (axial stiffness E·A ≈ 2.3e6 N):
with an absolute tolerance below ~3e-8 Newton stalls at that floor, Exudyn halves the step
(adaptiveStep) again and again and the run is no longer a fixed-step run (ANCF 16, dt 2e-4, abs
1e-8: 166k instead of 50k steps, 57 s instead of 8 s; > 2 min with rel 1e-10 too). 1e-7 is 10-20x
the floor (residuals of converged iterations: 5e-9 … 1.5e-8), i.e. as tight as it usefully gets;
rel 1e-8 instead of 1e-10 then moves the speed by < 1e-8 (relative; ``tol_check``), so the
Newton tolerance does not limit the reference. ``short_steps`` counts steps that Exudyn shortened
(step halving at contact kinks, as in the product runs; <= 76 of 50k-200k steps here).

Measured table (ω = 20, before the report's robot): bench/RESULTS.md, section "ANCF converged
references at ω = 20".

Results are cached in ``tests/data/ancf_reference.json`` (``runs``: one entry per setting, keyed by
every setting; ``references``: derived per model, what the tests and bench_ancf.py read), so a
re-run only computes missing points (runs in sequence, one process):

    PYTHONPATH=. python bench/ancf_reference.py                  # both models, all points
    PYTHONPATH=. python bench/ancf_reference.py --models 8 --no-event
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

from cbh_exu.analysis.metrics import compute_metrics
from cbh_exu.params import HopperParams
from cbh_exu.simulation import Simulation

HERE = Path(__file__).resolve().parent
CACHE = HERE.parent / "tests" / "data" / "ancf_reference.json"
OMEGA = 21.0  # [rad/s] design.omega of the study: the flexible robot's 1:1 hop (at 20 it
#               sits at the onset of hopping, bench/RESULTS.md)
T_END = 10.0  # [s]
MODELS = (8, 16)  # ANCF n_elements
STEP_DTS = (2e-4, 1e-4, 5e-5)  # [s] step update; Richardson from the last two
EVENT_DTS = (2e-4, 1e-4, 5e-5)  # [s] event update (cross-check)
REF_TOL = {"newton_rel_tol": 1e-10, "newton_abs_tol": 1e-7}  # see the module doc
TOL_CHECK = {"newton_rel_tol": 1e-8}  # looser run at STEP_DTS[0]: the tolerance must not matter


def params(n: int, dt: float, mode: str = "step", sim: dict | None = None,
           t_end: float = T_END) -> HopperParams:
    """Table 4.1 design at ω = 20 rad/s with an ANCF beam of ``n`` elements, step ``dt`` [s]."""
    s = {"t_end": t_end, "dt": dt, "contact_update": mode, **REF_TOL, **(sim or {})}
    return HopperParams().replace(design={"omega": OMEGA}, beam={"kind": "ancf", "n_elements": n},
                                  sim=s)


def key(p: HopperParams) -> str:
    """Cache key: every setting that changes the result."""
    s = p.sim
    return (f"omega={p.design.omega}|dt={s.dt:.6g}|t_end={s.t_end}|rho={s.spectral_radius}"
            f"|rel={s.newton_rel_tol:.3g}|abs={s.newton_abs_tol:.3g}|maxit={s.newton_max_iter}"
            f"|update={s.contact_update}|points={p.contact.points}|backend={p.contact.backend}"
            f"|beam={p.beam.kind}:{p.beam.n_elements}")


def load_cache() -> dict[str, Any]:
    if CACHE.exists():
        return json.loads(CACHE.read_text())
    return {"runs": {}, "references": {}}


def save_cache(cache: dict[str, Any]) -> None:
    tmp = CACHE.with_suffix(".tmp")
    tmp.write_text(json.dumps(cache, indent=1, sort_keys=True) + "\n")
    os.replace(tmp, CACHE)


def run_point(p: HopperParams, cache: dict[str, Any], verbose: bool = True) -> dict[str, Any]:
    """Speed [m/s] and solver statistics of one run (from the cache when present)."""
    k = key(p)
    if k in cache["runs"]:
        return cache["runs"][k]
    t0 = time.perf_counter()
    sim = Simulation(p)
    res = sim.run()
    m = compute_metrics(res) if res.ok else {}
    h = np.diff(res.trajectory.t) if res.trajectory is not None else np.zeros(0)
    out = {"ok": bool(res.ok), "reason": res.reason,
           "speed": float(m.get("speed", math.nan)),
           "fallen": bool(m.get("fallen", False)), "steps": int(res.steps),
           "short_steps": int(np.sum(h < 0.99 * p.sim.dt)),
           "newton_per_step": res.newton_iterations / max(1, res.steps),
           "event_resolves": sim.n_event_resolves, "event_guarded": sim.n_event_guarded,
           "wall": time.perf_counter() - t0}
    cache["runs"][k] = out
    save_cache(cache)
    if verbose:
        print(f"  ran {k}: speed={out['speed']:.7g} steps={out['steps']} "
              f"short={out['short_steps']} newton/step={out['newton_per_step']:.2f} "
              f"({out['wall']:.1f} s)", flush=True)
    return out


def reference(n: int, cache: dict[str, Any], event: bool = True,
              verbose: bool = True) -> dict[str, Any]:
    """Reference of ANCF ``n``: the step-update runs, their Richardson limit and the cross-check."""
    v = {dt: run_point(params(n, dt), cache, verbose)["speed"] for dt in STEP_DTS}
    coarse, fine = STEP_DTS[-2], STEP_DTS[-1]
    v_ref = 2.0 * v[fine] - v[coarse]
    diffs = [v[b] - v[a] for a, b in zip(STEP_DTS[:-1], STEP_DTS[1:], strict=True)]
    out: dict[str, Any] = {
        "model": f"ancf:{n}", "omega": OMEGA, "t_end": T_END, "tol": dict(REF_TOL),
        "v_ref": v_ref, "dts": [coarse, fine], "v_coarse": v[coarse], "v_fine": v[fine],
        "diff": v[fine] - v[coarse],
        "step": {f"{dt:.6g}": v[dt] for dt in STEP_DTS},
        "ratio": diffs[-2] / diffs[-1] if len(diffs) > 1 and diffs[-1] != 0 else math.nan,
    }
    loose = run_point(params(n, STEP_DTS[0], sim=TOL_CHECK), cache, verbose)["speed"]
    out["tol_check"] = {"dt": STEP_DTS[0], **TOL_CHECK, "speed": loose,
                        "rel_change": (loose - v[STEP_DTS[0]]) / v[STEP_DTS[0]]}
    if event:
        ev = {dt: run_point(params(n, dt, "event"), cache, verbose)["speed"] for dt in EVENT_DTS}
        out["event"] = {f"{dt:.6g}": ev[dt] for dt in EVENT_DTS}
        out["event_vs_ref"] = (ev[min(EVENT_DTS)] - v_ref) / v_ref  # relative, smallest step
    cache["references"][f"ancf:{n}"] = out
    save_cache(cache)
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--models", type=int, nargs="*", default=list(MODELS))
    ap.add_argument("--no-event", action="store_true", help="skip the event-mode cross-check")
    a = ap.parse_args(argv)
    cache = load_cache()
    head = " ".join(f"{'step ' + f'{dt:g}':>11s}" for dt in STEP_DTS)
    head_ev = " ".join(f"{'event ' + f'{dt:g}':>11s}" for dt in EVENT_DTS)
    print(f"{'model':8s} {head} {'v_ref':>9s} {'ratio':>5s} {head_ev} {'ev-ref':>8s}")
    for n in a.models:
        r = reference(n, cache, event=not a.no_event)
        step = " ".join(f"{vv:11.6f}" for vv in r["step"].values())
        ev = " ".join(f"{vv:11.6f}" for vv in r.get("event", {}).values())
        evr = f"{100 * r['event_vs_ref']:+.3f}%" if "event_vs_ref" in r else ""
        print(f"{r['model']:8s} {step} {r['v_ref']:9.6f} {r['ratio']:5.2f} {ev} {evr:>8s}",
              flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
