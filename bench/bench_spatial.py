"""CPU time of a 10 s hop: the spatial robot against the planar one (issue 20).

Table 4.1 design at ω = 20 rad/s, the defaults otherwise (bodies formulation for the planar
chain, Python contact, event update, 1 ms). Per variant the median over ``--repeats`` runs of
:func:`cbh_exu.simulation.simulate` (one process, variants interleaved so that the load of the
shared machine hits all alike): CPU and wall time of the whole call (build, solve, metrics), the
solver alone (``Result.wall_time``), Newton iterations per step, µs of CPU per step, the speed,
and the CPU ratio against the planar robot of the same beam and contact backend.

    PYTHONPATH=. nice python bench/bench_spatial.py [--repeats 5] [--kinds rigid_chain]
        [--backends python symbolic] [--t-end 10] [--model converged] [--omega 20]

``--model converged``: every run in that model (Hencky chain of 24, the static start and the
0.5 s spin-up, whatever ``--kinds`` says; the static solve is part of the run's time).

Figures: bench/RESULTS.md, section "The spatial robot (issue 20)".
"""

from __future__ import annotations

import argparse
import statistics
import sys

from timing import measure  # bench/timing.py (the script's folder is on sys.path)

from cbh_exu.analysis.metrics import compute_metrics
from cbh_exu.params import HopperParams
from cbh_exu.params.models import apply_model

ROBOTS = ("planar", "spatial")


def params(kind: str, backend: str, robot: str, t_end: float, model: str | None = None,
           omega: float = 20.0) -> HopperParams:
    p = HopperParams().replace(beam={"kind": kind})
    if model is not None:
        p = apply_model(p, model)
    return p.replace(design={"omega": omega}, sim={"t_end": t_end},
                     contact={"backend": backend}, robot={"kind": robot})


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--kinds", nargs="*", default=["rigid_chain"])
    ap.add_argument("--backends", nargs="*", default=["python"])
    ap.add_argument("--t-end", type=float, default=10.0)
    ap.add_argument("--model", choices=["report", "converged"], default=None)
    ap.add_argument("--omega", type=float, default=20.0)
    a = ap.parse_args(argv)
    if a.model == "converged":
        a.kinds = ["hencky_chain"]
    variants = [(k, b, r) for k in a.kinds for b in a.backends for r in ROBOTS]
    runs: dict[tuple[str, str, str], list] = {v: [] for v in variants}
    for i in range(a.repeats):
        for v in variants:
            runs[v].append(measure(params(*v, a.t_end, a.model, a.omega)))
            print(f"  [{i + 1}/{a.repeats}] {'/'.join(v)}: {runs[v][-1][1]:.3f} s CPU",
                  file=sys.stderr, flush=True)
    hdr = (f"{'kind':<13} {'contact':<9} {'robot':<8} {'cpu[s]':>7} {'wall[s]':>8}"
           f" {'solve[s]':>8} {'newton/step':>11} {'us/step':>8} {'speed[m/s]':>10}"
           f" {'cpu/planar':>10}")
    print(f"{a.t_end:g} s hop, design.omega = {a.omega:g}, dt = {HopperParams().sim.dt:g} s,"
          f" model {a.model or 'the report start, beam N = 16'}, median of {a.repeats}")
    print(hdr)
    print("-" * len(hdr))
    for kind in a.kinds:
        for backend in a.backends:
            ref = None
            for robot in ROBOTS:
                rs = runs[(kind, backend, robot)]
                res = rs[-1][2]
                cpu = statistics.median(r[1] for r in rs)
                wall = statistics.median(r[0] for r in rs)
                solve = statistics.median(r[2].wall_time for r in rs)
                ref = cpu if robot == "planar" else ref
                print(f"{kind:<13} {backend:<9} {robot:<8} {cpu:7.3f} {wall:8.3f} {solve:8.3f}"
                      f" {res.newton_iterations / max(1, res.steps):11.2f}"
                      f" {1e6 * cpu / max(1, res.steps):8.1f} {compute_metrics(res)['speed']:10.6f}"
                      f" {cpu / ref:10.2f}"
                      f"{'' if all(r[2].ok for r in rs) else '  FAILED'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
