"""Wall time of a 10 s hop (Table 4.1 design, 16 elements) for every solver/contact/beam variant.

(Figures quoted in this docstring predate the report's robot of 2026-12-15 — exact Table 4.1
geometry, y-up foot inertia, fixed head, event contact update; current figures: bench/RESULTS.md.)

Prints ONE table (issue 6's evidence): per variant the median wall and CPU time over
``--repeats`` runs of :func:`cbh_exu.simulation.run.simulate` (one process, build + solve + metrics,
runs in sequence), the real-time factor, Newton iterations per step, steps taken (more than
t_end/dt means adaptive step halving), the forward speed at ω = 20 rad/s and its error against
the converged reference **of the same model** (rigid chain: ``bench/convergence_study.py``,
Richardson extrapolation of dt = 1e-4 / 5e-5; ANCF (none at ω = 20, so n/a):
``bench/ancf_reference.py``), the ω = 19.45 rad/s speed and its error in mm/s (rigid chain only:
that design hops in place at ~1 mm/s, the rule there is 1 mm/s absolute), and the time ratio
against the plain Python-contact rigid chain (variant ``plain``: kinematic tree, step update,
1 ms) measured in the same run. The machine is shared: CPU time is printed too.

    PYTHONPATH=. python bench/bench_speed.py [--repeats 5] [--variants plain bodies fast ...]
"""

from __future__ import annotations

import argparse
import statistics
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from bench_ancf import references  # noqa: E402
from convergence_study import load_cache, reference  # noqa: E402
from timing import measure  # noqa: E402

from cbh_exu.params import HopperParams  # noqa: E402

EVENT = {"contact_update": "event"}
SYM = {"backend": "symbolic"}
TREE = {"formulation": "tree"}
FAST_ANCF = {"dt": 2e-3, "newton_rel_tol": 1e-3, **EVENT}  # conf/sim/fast_ancf.yaml

#: name -> (group overrides, description); every variant runs the report's contact law
VARIANTS: dict[str, tuple[dict, str]] = {
    "plain": ({"beam": TREE}, "tree, Python contact, step update, 1 ms (the plain reference)"),
    "tree_symbolic": ({"beam": TREE, "contact": SYM}, "tree, symbolic (C++) contact, 1 ms"),
    "bodies": ({}, "bodies + joints, Python contact, 1 ms (the default)"),
    "bodies_symbolic": ({"contact": SYM}, "bodies, symbolic contact, 1 ms"),
    "fast": ({"sim": {"dt": 2.5e-3, **EVENT}}, "bodies, event update, 2.5 ms (sim=fast)"),
    "fast_symbolic": ({"sim": {"dt": 2.5e-3, **EVENT}, "contact": SYM},
                      "sim=fast + contact.backend=symbolic"),
    "event_4ms": ({"sim": {"dt": 4e-3, **EVENT}, "contact": SYM},
                  "bodies, event, 4 ms, symbolic (not validated beyond Table 4.1)"),
    "ancf16_step": ({"beam": {"kind": "ancf"}, "sim": {"contact_update": "step"}},
                    "ANCF 16, step update, 1 ms (fails the 1 % rule)"),
    "ancf16": ({"beam": {"kind": "ancf"}}, "ANCF 16, default (auto = event update), 1 ms"),
    "ancf16_fast": ({"beam": {"kind": "ancf"}, "sim": FAST_ANCF},
                    "ANCF 16, event, 2 ms, rel 1e-3 (sim=fast_ancf)"),
    "ancf16_fast_symbolic": ({"beam": {"kind": "ancf"}, "sim": FAST_ANCF, "contact": SYM},
                             "ANCF 16, sim=fast_ancf, symbolic contact"),
    "ancf8_fast": ({"beam": {"kind": "ancf", "n_elements": 8}, "sim": FAST_ANCF},
                   "ANCF 8, sim=fast_ancf"),
}


def params(omega: float, groups: dict) -> HopperParams:
    g = {k: dict(v) for k, v in groups.items()}
    g.setdefault("sim", {})["t_end"] = 10.0
    g.setdefault("design", {})["omega"] = omega
    return HopperParams().replace(**g)


def model_key(p: HopperParams) -> str:
    """The key of :func:`bench_ancf.references`: "kind:n_elements"."""
    return f"{p.beam.kind}:{p.beam.n_elements}"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--variants", nargs="*", default=list(VARIANTS))
    a = ap.parse_args(argv)
    names = ["plain"] + [v for v in a.variants if v != "plain"]
    refs = references(20.0)
    ref1945 = reference(19.45, load_cache(), verbose=False)["v_ref"]
    rows = []
    for name in names:
        groups, desc = VARIANTS[name]
        walls, cpus = [], []
        for _ in range(a.repeats):
            w, c, res, m = measure(params(20.0, groups))
            walls.append(w)
            cpus.append(c)
        p = res.params
        v_ref = refs.get(model_key(p), float("nan"))
        row = {"name": name, "desc": desc, "wall": statistics.median(walls),
               "cpu": statistics.median(cpus), "newton": res.newton_iterations / max(1, res.steps),
               "steps": res.steps, "nominal": round(p.sim.t_end / p.sim.dt), "ok": res.ok,
               "v20": m["speed"], "err20": m["speed"] / v_ref - 1.0,  # NaN: no reference
               "v1945": float("nan"), "err1945": float("nan")}
        if p.beam.kind == "rigid_chain":
            _, _, res2, m2 = measure(params(19.45, groups))
            row["ok"] = row["ok"] and res2.ok
            row["v1945"] = m2["speed"]
            row["err1945"] = m2["speed"] - ref1945
        row["rtf"] = p.sim.t_end / row["wall"]
        rows.append(row)
        print(f"  {name}: {row['wall']:.3f} s", file=sys.stderr, flush=True)
    base = rows[0]
    print("converged references (omega = 20; a model without one prints n/a): "
          + ", ".join(f"{k} {v:.6f} m/s" for k, v in refs.items())
          + f"; rigid omega = 19.45: {ref1945:.6f} m/s; {a.repeats} repeats, median")
    hdr = (f"{'variant':<21} {'wall[s]':>7} {'cpu[s]':>6} {'RTF':>5} {'it/step':>7}"
           f" {'steps':>11} {'v(20)':>8} {'err20':>7} {'err19.45':>9} {'t/plain':>7}  description")
    print(hdr)
    print("-" * len(hdr))
    for r in rows:
        e20 = "n/a" if r["err20"] != r["err20"] else f"{100 * r['err20']:+6.2f}%"
        e1945 = "" if r["err1945"] != r["err1945"] else f"{1e3 * r['err1945']:+.2f}mm/s"
        print(f"{r['name']:<21} {r['wall']:7.3f} {r['cpu']:6.3f} {r['rtf']:5.1f}"
              f" {r['newton']:7.2f} {r['steps']:>5}/{r['nominal']:<5} {r['v20']:8.5f}"
              f" {e20:>7} {e1945:>9} {r['wall'] / base['wall']:7.2f}"
              f"  {r['desc']}{'' if r['ok'] else ' (FAILED)'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
