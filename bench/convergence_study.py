"""Step-size convergence study of the hopping speed (issue 6: largest dt within 1 % of a reference).

For each rotor speed (``design.omega`` 20, which hops forward ~0.1 m/s, and the default 19.45,
which hops nearly in place) and each solver variant, the Table 4.1 design (rigid chain, 16
elements, 10 s) is run at a sequence of fixed steps. The converged reference is the
Richardson extrapolation ``2·v(dt_ref/2) − v(dt_ref)`` of the two smallest steps (the speed error
is first order in dt: the contact's discrete state advances once per step), with the default
Newton tolerances tightened to 1e-10.

The accuracy rule: |v − v_ref| ≤ 1 % · max(|v_ref|, v_floor). ``v_floor`` = 0.1 m/s is the
forward speed of the ω = 20 case; ω = 19.45 hops at ~1 mm/s, where 1 % of its own speed (10 µm/s)
is far below what any practical step resolves (the speed over 8 s moves by more than that when
only the Newton tolerance changes), so the rule there is 1 mm/s absolute.

Results are cached in ``tests/data/convergence_results.json`` (keyed by every setting; the tests
read their reference speeds there), so re-running only computes missing points;
``bench_speed.py`` reads the references from it.

    PYTHONPATH=. python bench/convergence_study.py                 # default study
    PYTHONPATH=. python bench/convergence_study.py --dts 1e-3 2e-3 --rho 1.0
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time
from pathlib import Path

from cbh_exu.analysis.metrics import compute_metrics
from cbh_exu.params import HopperParams
from cbh_exu.simulation import simulate

HERE = Path(__file__).resolve().parent
CACHE = HERE.parent / "tests" / "data" / "convergence_results.json"
OMEGAS = (20.0, 19.45)
REF_DTS = (1e-4, 5e-5)
REF_TOL = {"newton_rel_tol": 1e-10, "newton_abs_tol": 1e-10}
DTS = (2.5e-4, 5e-4, 7.5e-4, 1e-3, 1.25e-3, 1.5e-3, 2e-3, 3e-3)
V_FLOOR = 0.1  # [m/s] scale of the 1 % rule (see module doc)
REL_TOL = 0.01


def params(omega: float, dt: float, sim: dict | None = None, contact: dict | None = None,
           t_end: float = 10.0) -> HopperParams:
    s = {"dt": dt, "t_end": t_end}
    s.update(sim or {})
    return HopperParams().replace(design={"omega": omega}, sim=s, contact=contact or {})


def key(p: HopperParams) -> str:
    s, c = p.sim, p.contact
    return (f"omega={p.design.omega}|dt={s.dt:.6g}|t_end={s.t_end}|rho={s.spectral_radius}"
            f"|rel={s.newton_rel_tol:.3g}|abs={s.newton_abs_tol:.3g}|maxit={s.newton_max_iter}"
            f"|points={c.points}|backend={c.backend}|beam={p.beam.kind}:{p.beam.n_elements}")


def load_cache() -> dict:
    if CACHE.exists():
        return json.loads(CACHE.read_text())
    return {}


def save_cache(cache: dict) -> None:
    tmp = CACHE.with_suffix(".tmp")
    tmp.write_text(json.dumps(cache, indent=1, sort_keys=True))
    os.replace(tmp, CACHE)


def run_point(p: HopperParams, cache: dict, verbose: bool = True) -> dict:
    k = key(p)
    if k in cache:
        return cache[k]
    t0 = time.perf_counter()
    res = simulate(p)
    m = compute_metrics(res) if res.ok else {}
    out = {"ok": bool(res.ok), "reason": res.reason, "speed": float(m.get("speed", math.nan)),
           "fallen": bool(m.get("fallen", False)), "steps": int(res.steps),
           "newton_per_step": res.newton_iterations / max(1, res.steps),
           "wall": time.perf_counter() - t0}
    cache[k] = out
    save_cache(cache)
    if verbose:
        print(f"  ran {k}: speed={out['speed']:.6g} steps={out['steps']} "
              f"newton/step={out['newton_per_step']:.2f} ({out['wall']:.1f} s)", flush=True)
    return out


def reference(omega: float, cache: dict, verbose: bool = True) -> dict:
    """Richardson-extrapolated converged speed from the two smallest steps (tight Newton)."""
    coarse, fine = (run_point(params(omega, dt, REF_TOL), cache, verbose)["speed"]
                    for dt in REF_DTS)
    return {"omega": omega, "v_coarse": coarse, "v_fine": fine, "v_ref": 2.0 * fine - coarse,
            "dts": list(REF_DTS)}


def speed_error(v: float, v_ref: float) -> float:
    """Error in units of the rule's tolerance scale: |v - v_ref| / max(|v_ref|, V_FLOOR)."""
    return abs(v - v_ref) / max(abs(v_ref), V_FLOOR)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--omegas", type=float, nargs="*", default=list(OMEGAS))
    ap.add_argument("--dts", type=float, nargs="*", default=list(DTS))
    ap.add_argument("--rho", type=float, default=0.8, help="spectral radius")
    ap.add_argument("--rel", type=float, default=1e-8, help="sim.newton_rel_tol")
    ap.add_argument("--abs", dest="abs_", type=float, default=1e-7, help="sim.newton_abs_tol")
    ap.add_argument("--backend", default="python")
    ap.add_argument("--points", type=int, default=2)
    a = ap.parse_args(argv)
    cache = load_cache()
    sim = {"spectral_radius": a.rho, "newton_rel_tol": a.rel, "newton_abs_tol": a.abs_}
    contact = {"backend": a.backend, "points": a.points}
    print(f"variant: rho={a.rho} rel={a.rel:g} abs={a.abs_:g} backend={a.backend} "
          f"points={a.points}")
    rows = []
    for om in a.omegas:
        ref = reference(om, cache)
        for dt in a.dts:
            r = run_point(params(om, dt, sim, contact), cache)
            err = speed_error(r["speed"], ref["v_ref"])
            rows.append((om, dt, r, ref["v_ref"], err))
    print(f"\n{'omega':>6} {'dt':>8} {'speed':>10} {'v_ref':>10} {'err':>7} {'rule':>5}"
          f" {'newton/step':>11} {'steps':>6}")
    for om, dt, r, v_ref, err in rows:
        ok = "ok" if (r["ok"] and err <= REL_TOL) else "FAIL"
        print(f"{om:6.2f} {dt:8.2e} {r['speed']:10.6f} {v_ref:10.6f} {100 * err:6.2f}% {ok:>5}"
              f" {r['newton_per_step']:11.2f} {r['steps']:6d}")
    for om in a.omegas:
        largest = None  # largest dt such that it and every smaller dt of the study pass
        for o, dt, r, _, err in sorted(rows, key=lambda row: row[1]):
            if o != om:
                continue
            if not (r["ok"] and err <= REL_TOL):
                break
            largest = dt
        print(f"omega={om}: largest dt within the rule (all smaller ones too): {largest}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
