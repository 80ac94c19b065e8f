"""Wall time and accuracy of a 10 s hop: ANCF 8 / 16 elements and the rigid chain, step vs event.

(Figures quoted in this docstring predate the report's robot of 2026-12-15 — exact Table 4.1
geometry, y-up foot inertia, fixed head, event contact update; current figures: bench/RESULTS.md.)

Prints ONE table (Table 4.1 design, ω = 20 rad/s, 10 s, default Newton tolerances and contact
backend): per model (ANCF 8 and 16 elements, rigid chain 16 in the default formulation as the
comparison) and variant (``sim.contact_update`` step at 1 ms = the default; event at 2, 2.5, 3 ms;
ANCF 16 also event at 4 ms) the median wall and CPU time over ``--repeats`` runs of
:func:`cbh_exu.simulation.simulate` (build + solve + metrics, :func:`timing.measure`; one process,
repeats interleaved over the rows so that machine load hits all rows alike), the real-time factor
(10 s / median wall), Newton iterations per step, steps taken (more than t_end/dt means adaptive
step halving), the forward speed error against the converged reference **of that model** (ANCF:
``bench/ancf_reference.py``; rigid chain: ``bench/convergence_study.py``, v_ref = 0.102456 m/s),
whether it meets the 1 % rule (issue 6), and the wall-time ratio to the rigid chain's step-1 ms
row of the same run.

    PYTHONPATH=. python bench/bench_ancf.py [--repeats 3] [--models ancf:8 ancf:16 rigid_chain:16]

Measured (2-core machine, nothing else running, --repeats 3; references: rigid_chain:16
0.102456, ancf:16 0.064519, ancf:8 0.045768 m/s; t/rig = wall / rigid chain step 1 ms):

 model          upd.  dt/ms   rel wall/s  cpu/s   RTF it/st       steps   v m/s     err   1% t/rig
 --------------------------------------------------------------------------------------------------
 ancf:8         step   1.00 1e-04  1.006  1.006   9.9  5.15 10020/10000 0.04514  -1.38% FAIL  1.25
 ancf:8         event  1.00 1e-04  1.086  1.085   9.2  5.22 10087/10000 0.04581  +0.09%   ok  1.35
 ancf:8         event  2.00 1e-04  0.714  0.714  14.0  5.84  5106/5000  0.04580  +0.07%   ok  0.89
 ancf:8         event  2.00 1e-03  0.647  0.647  15.4  4.91  5082/5000  0.04584  +0.17%   ok  0.81
 ancf:8         event  2.50 1e-04  0.629  0.629  15.9  5.92  4096/4000  0.04592  +0.34%   ok  0.78
 ancf:8         event  3.00 1e-04  0.568  0.568  17.6  6.19  3422/3333  0.04584  +0.17%   ok  0.71
 ancf:16        step   1.00 1e-04  1.454  1.454   6.9  5.21 10046/10000 0.06266  -2.89% FAIL  1.81
 ancf:16        event  1.00 1e-04  1.536  1.536   6.5  5.32 10074/10000 0.06440  -0.18%   ok  1.91
 ancf:16        event  2.00 1e-04  0.990  0.989  10.1  5.85  5038/5000  0.06410  -0.64%   ok  1.23
 ancf:16        event  2.00 1e-03  0.912  0.912  11.0  4.96  5066/5000  0.06417  -0.54%   ok  1.14
 ancf:16        event  2.50 1e-04  0.940  0.940  10.6  6.01  4073/4000  0.06382  -1.09% FAIL  1.17
 ancf:16        event  3.00 1e-04  0.899  0.899  11.1  6.29  3516/3333  0.06369  -1.29% FAIL  1.12
 ancf:16        event  4.00 1e-04  0.870  0.870  11.5  7.13  2671/2500  0.06166  -4.43% FAIL  1.08
 rigid_chain:16 step   1.00 1e-04  0.803  0.802  12.5  2.90 10070/10000 0.10160  -0.83%   ok  1.00
 rigid_chain:16 event  1.00 1e-04  0.834  0.834  12.0  2.94 10025/10000 0.10259  +0.13%   ok  1.04
 rigid_chain:16 event  2.00 1e-04  0.490  0.490  20.4  3.38  5066/5000  0.10322  +0.75%   ok  0.61
 rigid_chain:16 event  2.00 1e-03  0.466  0.466  21.5  3.06  5030/5000  0.10308  +0.61%   ok  0.58
 rigid_chain:16 event  2.50 1e-04  0.430  0.430  23.3  3.60  4109/4000  0.10342  +0.94%   ok  0.54
 rigid_chain:16 event  3.00 1e-04  0.395  0.391  25.3  3.87  3445/3333  0.10302  +0.55%   ok  0.49

Findings. The step update's one-step lag costs the ANCF beams more than the chain (−1.4 % / −2.9 %
at 1 ms: both ANCF models fail the 1 % rule with it), hence the default ``sim.contact_update =
auto`` = event for ANCF (−0.2 % at 1 ms, same cost). ANCF 16 keeps an event-mode error that
grows with dt and passes the rule up to 2 ms (−0.6 %; ``sim=fast_ancf``: 2 ms with
``newton_rel_tol`` 1e-3, −0.5 % in 0.91 s), not at 2.5 ms (−1.1 %; also with ρ∞ 0.6-0.95 or
tighter Newton). ANCF 8 passes at all event steps up to 3 ms. Before Newton's
``adaptInitialResidual`` was switched off (cbh_exu/simulation.py), ANCF event runs at 1.25 and
2 ms (ANCF 16) and 4 ms (ANCF 8) broke down: Exudyn replaced the initial residual by the larger
one after the first iteration (x100-1000 with the ANCF beam) and accepted residuals of ~1e4; the
chains are bitwise unaffected by the switch.
"""

from __future__ import annotations

import argparse
import json
import math
import statistics
import sys
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parent))

from convergence_study import load_cache, reference  # noqa: E402
from timing import measure  # noqa: E402

from cbh_exu.params import HopperParams  # noqa: E402

ANCF_REFERENCE = Path(__file__).resolve().parents[1] / "tests" / "data" / "ancf_reference.json"
OMEGA = 20.0  # [rad/s]
T_END = 10.0  # [s]
RULE = 0.01  # issue 6: |v − v_ref| ≤ 1 % of v_ref
#: (contact_update, dt [s], newton_rel_tol) of every model; EXTRA adds variants to single models
VARIANTS: tuple[tuple[str, float, float], ...] = (
    ("step", 1e-3, 1e-4), ("event", 1e-3, 1e-4), ("event", 2e-3, 1e-4), ("event", 2e-3, 1e-3),
    ("event", 2.5e-3, 1e-4), ("event", 3e-3, 1e-4))
EXTRA: dict[str, tuple[tuple[str, float, float], ...]] = {"ancf:16": (("event", 4e-3, 1e-4),)}
BASE = ("rigid_chain:16", "step", 1e-3, 1e-4)  # the row every time is compared with


def params(model: str, mode: str, dt: float, rel: float = 1e-4) -> HopperParams:
    """The 10 s Table 4.1 hop at ω = 20 rad/s for ``model`` = "kind:n_elements"."""
    kind, n = model.split(":")
    return HopperParams().replace(design={"omega": OMEGA},
                                  beam={"kind": kind, "n_elements": int(n)},
                                  sim={"t_end": T_END, "dt": dt, "contact_update": mode,
                                       "newton_rel_tol": rel})


def references() -> dict[str, float]:
    """Converged ω = 20 speeds [m/s] per model (rigid chain 16 and the stored ANCF models)."""
    refs = {"rigid_chain:16": reference(OMEGA, load_cache(), verbose=False)["v_ref"]}
    if ANCF_REFERENCE.exists():
        for model, r in json.loads(ANCF_REFERENCE.read_text())["references"].items():
            refs[model] = r["v_ref"]
    return refs


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--models", nargs="*", default=["ancf:8", "ancf:16", "rigid_chain:16"])
    a = ap.parse_args(argv)
    refs = references()
    rows: list[dict[str, Any]] = []
    for model in a.models:
        for mode, dt, rel in VARIANTS + EXTRA.get(model, ()):
            rows.append({"model": model, "mode": mode, "dt": dt, "rel": rel, "walls": [],
                         "cpus": []})
    key = ("model", "mode", "dt", "rel")
    if not any(tuple(r[k] for k in key) == BASE for r in rows):
        rows.append({**dict(zip(key, BASE, strict=True)), "walls": [], "cpus": []})
    for rep in range(a.repeats):
        for r in rows:
            wall, cpu, res = measure(params(r["model"], r["mode"], r["dt"], r["rel"]))
            r["walls"].append(wall)
            r["cpus"].append(cpu)
            r["res"] = res
            print(f"  [{rep + 1}/{a.repeats}] {r['model']} {r['mode']} {r['dt']:g}: "
                  f"{wall:.2f} s {'ok' if res.ok else res.reason}", file=sys.stderr, flush=True)
    base = next(r for r in rows if tuple(r[k] for k in key) == BASE)
    base_wall = statistics.median(base["walls"])
    print(f"Table 4.1, omega = {OMEGA:g} rad/s, {T_END:g} s; median of {a.repeats}; references: "
          + ", ".join(f"{k} {v:.6f} m/s" for k, v in refs.items()))
    hdr = (f"{'model':<14} {'upd.':<5} {'dt/ms':>5} {'rel':>5} {'wall/s':>6} {'cpu/s':>6}"
           f" {'RTF':>5} {'it/st':>5} {'steps':>11} {'v m/s':>7} {'err':>7} {'1%':>4} {'t/rig':>5}")
    print(hdr)
    print("-" * len(hdr))
    notes = []
    for r in rows:
        res = r["res"]
        wall, cpu = statistics.median(r["walls"]), statistics.median(r["cpus"])
        nominal = round(T_END / r["dt"])
        v_ref = refs.get(r["model"], math.nan)
        v = res.metrics["speed"] if res.ok else math.nan
        err = v / v_ref - 1.0
        rule = "ok" if res.ok and abs(err) <= RULE else "FAIL"
        if not res.ok:
            notes.append(f"{r['model']} {r['mode']} {1e3 * r['dt']:g} ms: {res.reason}"
                         f" after {res.steps} steps")
        print(f"{r['model']:<14} {r['mode']:<5} {1e3 * r['dt']:5.2f} {r['rel']:5.0e}"
              f" {wall:6.3f} {cpu:6.3f}"
              f" {T_END / wall:5.1f} {res.newton_iterations / max(1, res.steps):5.2f}"
              f" {res.steps:>5}/{nominal:<5} {v:7.5f} {100 * err:+6.2f}% {rule:>4}"
              f" {wall / base_wall:5.2f}")
    for note in notes:
        print("failed:", note)
    return 0


if __name__ == "__main__":
    sys.exit(main())
