"""CPU time of a 10 s hop for ``beam.formulation`` tree vs bodies (Table 4.1 design, ω = 20).

Per variant (beam kind x formulation) the median over ``--repeats`` runs of :func:`simulate` (one
process, runs interleaved so that machine load hits all variants alike): CPU and wall time of the
whole call (build, solve, metrics), the solver alone (``Result.wall_time``), Newton iterations
per step, µs of CPU per step, the forward speed and its difference from the tree's.

    PYTHONPATH=. python bench/bench_formulation.py [--repeats 5] [--kinds rigid_chain hencky_chain]

Measured figures and the findings of the body prototype that preceded robot_bodies.py:
bench/RESULTS.md, section "Chain formulation: bodies vs tree".
"""

from __future__ import annotations

import argparse
import statistics
import sys

from timing import measure  # bench/timing.py (the script's folder is on sys.path)

from cbh_exu.params import HopperParams

FORMULATIONS = ("tree", "bodies")


def params(kind: str, formulation: str) -> HopperParams:
    return HopperParams().replace(design={"omega": 20.0}, sim={"t_end": 10.0},
                                  beam={"kind": kind, "formulation": formulation})


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--kinds", nargs="*", default=["rigid_chain", "hencky_chain"])
    a = ap.parse_args(argv)
    variants = [(k, f) for k in a.kinds for f in FORMULATIONS]
    runs: dict[tuple[str, str], list] = {v: [] for v in variants}
    for _ in range(a.repeats):
        for v in variants:
            runs[v].append(measure(params(*v)))
            print(f"  {v[0]}/{v[1]}: {runs[v][-1][1]:.3f} s CPU", file=sys.stderr, flush=True)
    hdr = (f"{'kind':<13} {'formulation':<11} {'cpu[s]':>7} {'wall[s]':>8} {'solve[s]':>8}"
           f" {'newton/step':>11} {'us/step':>8} {'speed[m/s]':>10} {'dv/tree':>8}"
           f" {'cpu/tree':>8}")
    print(f"10 s hop, design.omega = 20, dt = {HopperParams().sim.dt:g} s, median of {a.repeats}")
    print(hdr)
    print("-" * len(hdr))
    for kind in a.kinds:
        ref_cpu = ref_v = None
        for f in FORMULATIONS:
            rs = runs[(kind, f)]
            res = rs[-1][2]
            cpu = statistics.median(r[1] for r in rs)
            wall = statistics.median(r[0] for r in rs)
            solve = statistics.median(r[2].wall_time for r in rs)
            v = rs[-1][3]["speed"]
            if f == "tree":
                ref_cpu, ref_v = cpu, v
            print(f"{kind:<13} {f:<11} {cpu:7.3f} {wall:8.3f} {solve:8.3f}"
                  f" {res.newton_iterations / max(1, res.steps):11.2f}"
                  f" {1e6 * cpu / max(1, res.steps):8.1f} {v:10.6f}"
                  f" {100 * (v - ref_v) / ref_v:7.3f}% {cpu / ref_cpu:8.2f}"
                  f"{'' if all(r[2].ok for r in rs) else '  FAILED'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
