"""Wall time and accuracy of a 10 s hop: ANCF 8 / 16 elements and the rigid chain, step vs event.

Prints ONE table (Table 4.1 design, ω = 21 rad/s (the ω of the stored ANCF references), 10 s,
default Newton tolerances and contact backend): per model (ANCF 8 and 16 elements, rigid chain 16
in the default formulation as the comparison) and variant (``sim.contact_update`` step at 1 ms =
the default; event at 2, 2.5, 3 ms; ANCF 16 also event at 4 ms) the median wall and CPU time over
``--repeats`` runs of
:func:`cbh_exu.simulation.run.simulate` (build + solve + metrics, :func:`timing.measure`; one
process, repeats interleaved over the rows so that machine load hits all rows alike), the real-time
factor (10 s / median wall), Newton iterations per step, steps taken (more than t_end/dt means
adaptive step halving), the forward speed error against the converged reference **of that model**
(ANCF: ``bench/ancf_reference.py``; rigid chain: ``bench/convergence_study.py``),
whether it meets the 1 % rule (issue 6), and the wall-time ratio to the rigid chain's step-1 ms
row of the same run.

    PYTHONPATH=. python bench/bench_ancf.py [--repeats 3] [--models ancf:8 ancf:16 rigid_chain:16]

Measured table and findings (step vs event per model, why ``sim.contact_update=auto`` is event
and ``sim=fast_ancf`` is 2 ms, Newton's ``adaptInitialResidual``): bench/RESULTS.md, section
"ANCF 8 / 16 vs the rigid chain, step vs event, wall time".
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
OMEGA = 21.0  # [rad/s] the ω of the stored ANCF references (bench/ancf_reference.py)
T_END = 10.0  # [s]
RULE = 0.01  # issue 6: |v − v_ref| ≤ 1 % of v_ref
#: (contact_update, dt [s], newton_rel_tol) of every model; EXTRA adds variants to single models
VARIANTS: tuple[tuple[str, float, float], ...] = (
    ("step", 1e-3, 1e-4), ("event", 1e-3, 1e-4), ("event", 2e-3, 1e-4), ("event", 2e-3, 1e-3),
    ("event", 2.5e-3, 1e-4), ("event", 3e-3, 1e-4))
EXTRA: dict[str, tuple[tuple[str, float, float], ...]] = {"ancf:16": (("event", 4e-3, 1e-4),)}
BASE = ("rigid_chain:16", "step", 1e-3, 1e-4)  # the row every time is compared with


def params(model: str, mode: str, dt: float, rel: float = 1e-4) -> HopperParams:
    """The 10 s Table 4.1 hop at ω = OMEGA for ``model`` = "kind:n_elements"."""
    kind, n = model.split(":")
    return HopperParams().replace(design={"omega": OMEGA},
                                  beam={"kind": kind, "n_elements": int(n)},
                                  sim={"t_end": T_END, "dt": dt, "contact_update": mode,
                                       "newton_rel_tol": rel})


def references(omega: float = OMEGA) -> dict[str, float]:
    """Converged speeds [m/s] at ``omega`` [rad/s] per model: the rigid chain 16's (computed and
    cached by ``bench/convergence_study.py`` when absent: two runs at 0.1 and 0.05 ms) and those of
    the stored ANCF models computed at the same ω (a model without one has no reference: its
    error prints n/a rather than a comparison across designs)."""
    refs = {"rigid_chain:16": reference(omega, load_cache(), verbose=False)["v_ref"]}
    if ANCF_REFERENCE.exists():
        for model, r in json.loads(ANCF_REFERENCE.read_text())["references"].items():
            if math.isclose(r["omega"], omega):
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
            wall, cpu, res, m = measure(params(r["model"], r["mode"], r["dt"], r["rel"]))
            r["walls"].append(wall)
            r["cpus"].append(cpu)
            r["res"], r["m"] = res, m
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
        v = r["m"]["speed"]
        err = v / v_ref - 1.0
        rule = ("n/a" if not math.isfinite(v_ref) else
                "ok" if res.ok and abs(err) <= RULE else "FAIL")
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
