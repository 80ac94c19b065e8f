"""Wall time and accuracy of a 10 s hop: ANCF 8 / 16 elements and the rigid chain, step vs event.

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

    model          upd.  dt/ms wall/s  cpu/s   RTF it/st       steps   v m/s     err   1% t/rig
    -------------------------------------------------------------------------------------------
    ancf:8         step   1.00  1.060  1.060   9.4  5.15 10020/10000 0.04514  -1.38% FAIL  1.31
    ancf:8         event  2.00  0.765  0.765  13.1  5.83  5092/5000  0.04568  -0.20%   ok  0.94
    ancf:8         event  2.50  0.672  0.672  14.9  5.93  4079/4000  0.04602  +0.55%   ok  0.83
    ancf:8         event  3.00  0.603  0.603  16.6  6.18  3387/3333  0.04636  +1.29% FAIL  0.74
    ancf:16        step   1.00  1.576  1.576   6.3  5.21 10051/10000 0.06283  -2.62% FAIL  1.94
    ancf:16        event  2.00  0.100  0.100 100.0 40.05    20/5000      nan   +nan% FAIL  0.12
    ancf:16        event  2.50  0.997  0.997  10.0  5.98  4120/4000  0.06374  -1.21% FAIL  1.23
    ancf:16        event  3.00  0.944  0.944  10.6  6.26  3467/3333  0.06329  -1.90% FAIL  1.16
    ancf:16        event  4.00  0.897  0.896  11.2  7.18  2685/2500  0.06156  -4.58% FAIL  1.11
    rigid_chain:16 step   1.00  0.811  0.810  12.3  2.90 10070/10000 0.10160  -0.83%   ok  1.00
    rigid_chain:16 event  2.00  0.503  0.503  19.9  3.38  5066/5000  0.10322  +0.75%   ok  0.62
    rigid_chain:16 event  2.50  0.439  0.439  22.8  3.60  4109/4000  0.10342  +0.94%   ok  0.54
    rigid_chain:16 event  3.00  0.403  0.403  24.8  3.87  3445/3333  0.10302  +0.55%   ok  0.50
    failed: ancf:16 event 2 ms: solver did not converge after 20 steps

Findings. The step update's one-step lag costs the ANCF beams more than the chain (−1.4 % / −2.6 %
at 1 ms: the default fails the 1 % rule for both ANCF models). The event update removes it: ANCF 8
passes at 2-2.5 ms (1.6x faster than its default). ANCF 16 keeps an error that grows with dt and
scatters (event 1 / 1.25 / 1.5 / 1.6 / 1.75 ms: +0.13 % / fail / −0.11 % / −2.0 % / −1.4 %); it
fails the rule at 2.5 ms (−1.2 %; −1.1 … −1.5 % with newton_rel_tol 1e-8 or ρ∞ 0.6-0.95). The
ANCF 16 failure at 2 ms (t = 0.036 s; also at 1.25 ms, and ANCF 8 at 4 ms) is Newton accepting
steps with a huge residual: Exudyn's ``newton.adaptInitialResidual`` (default on) replaces the
initial residual by the larger one after the first iteration (x100-1000 with the ANCF beam at
these steps), and rel 1e-4 is then relative to that. With it off (a trial, not in the package)
every ANCF event run succeeds at the same cost: ANCF 16 event 1.25 / 1.5 / 2 / 2.5 / 3 / 4 ms
−0.17 / −0.21 / −0.64 / −1.09 / −1.29 / −4.43 %, ANCF 8 event 2 / 2.5 / 3 / 4 ms +0.07 / +0.34 /
+0.17 / +0.13 %; the rigid chain (step 1 ms, event 2.5 / 3 ms) is unchanged (same speed, steps,
iterations).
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

ANCF_REFERENCE = Path(__file__).resolve().parent / "ancf_reference.json"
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
