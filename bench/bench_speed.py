"""Wall time of a 10 s hop (Table 4.1 design, rigid chain, 16 elements) for solver/contact variants.

Prints ONE table: per variant the median wall time over ``--repeats`` runs (one process, runs in
sequence), the real-time factor, Newton iterations per step, Jacobian updates, steps taken (more
than t_end/dt means adaptive step halving was triggered), the speed error versus the converged
reference (``bench/convergence_study.py``: Richardson extrapolation of dt = 1e-4 / 5e-5 with tight
Newton tolerances; error scale max(|v_ref|, 0.1 m/s)), for ω = 20 (timed) and ω = 19.45 (one run,
accuracy only), and the time ratio against the plain Python-contact rigid chain (the current
defaults, variant ``baseline``) measured in the same run. Median CPU time is printed too: the
machine is shared and wall time is noisy.

    PYTHONPATH=. python bench/bench_speed.py [--repeats 5] [--variants baseline tuned ...]
"""

from __future__ import annotations

import argparse
import statistics
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from convergence_study import load_cache, reference, speed_error  # noqa: E402
from timing import measure  # noqa: E402

from cbh_exu.params import HopperParams  # noqa: E402

#: name -> (sim overrides, contact overrides, description)
VARIANTS: dict[str, tuple[dict, dict, str]] = {
    "baseline": ({}, {}, "current defaults: python contact, dt 1e-3, rel 1e-8"),
    "rel1e-4": ({"newton_rel_tol": 1e-4}, {}, "python, dt 1e-3, newton_rel_tol 1e-4"),
    "rel1e-4_dt8e-4": ({"newton_rel_tol": 1e-4, "dt": 8e-4}, {},
                       "python, dt 8e-4, newton_rel_tol 1e-4"),
    "rel1e-4_dt2e-3": ({"newton_rel_tol": 1e-4, "dt": 2e-3}, {},
                       "python, dt 2e-3, rel 1e-4 (fails the 1 % rule)"),
    "symbolic": ({}, {"backend": "symbolic"}, "symbolic contact, dt 1e-3, rel 1e-8"),
    "symbolic_rel1e-4": ({"newton_rel_tol": 1e-4}, {"backend": "symbolic"},
                         "symbolic contact, dt 1e-3, rel 1e-4"),
}


def params(omega: float, sim: dict, contact: dict) -> HopperParams:
    return HopperParams().replace(design={"omega": omega}, sim={"t_end": 10.0, **sim},
                                  contact=contact)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--variants", nargs="*", default=list(VARIANTS))
    a = ap.parse_args(argv)
    names = ["baseline"] + [v for v in a.variants if v != "baseline"]
    cache = load_cache()
    refs = {om: reference(om, cache, verbose=False)["v_ref"] for om in (20.0, 19.45)}
    rows = []
    for name in names:
        sim, contact, desc = VARIANTS[name]
        walls, cpus, res = [], [], None
        for _ in range(a.repeats):
            w, c, res = measure(params(20.0, sim, contact))
            walls.append(w)
            cpus.append(c)
        _, _, res2 = measure(params(19.45, sim, contact))
        p = res.params
        rows.append({
            "name": name, "desc": desc, "wall": statistics.median(walls),
            "cpu": statistics.median(cpus), "rtf": p.sim.t_end / statistics.median(walls),
            "newton": res.newton_iterations / max(1, res.steps), "steps": res.steps,
            "nominal": round(p.sim.t_end / p.sim.dt), "ok": res.ok and res2.ok,
            "err20": speed_error(res.metrics["speed"], refs[20.0]),
            "err1945": speed_error(res2.metrics["speed"], refs[19.45]),
            "v20": res.metrics["speed"], "v1945": res2.metrics["speed"]})
        print(f"  {name}: {rows[-1]['wall']:.3f} s", file=sys.stderr, flush=True)
    base = rows[0]
    print(f"reference speeds: omega=20: {refs[20.0]:.6f} m/s, omega=19.45: {refs[19.45]:.6f} m/s;"
          f" {a.repeats} repeats, median")
    hdr = (f"{'variant':<18} {'wall[s]':>8} {'cpu[s]':>7} {'RTF':>6} {'newton/step':>11}"
           f" {'steps':>11} {'v(20)':>9} {'err20':>7} {'v(19.45)':>9} {'err19.45':>8}"
           f" {'t/base':>7}  description")
    print(hdr)
    print("-" * len(hdr))
    for r in rows:
        print(f"{r['name']:<18} {r['wall']:8.3f} {r['cpu']:7.3f} {r['rtf']:6.1f}"
              f" {r['newton']:11.2f} {r['steps']:>5}/{r['nominal']:<5} {r['v20']:9.5f}"
              f" {100 * r['err20']:6.2f}% {r['v1945']:9.5f} {100 * r['err1945']:7.2f}%"
              f" {r['wall'] / base['wall']:7.2f}  {r['desc']}{'' if r['ok'] else ' (FAILED)'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
