"""Speed of a parallel sweep: an 11-point sweep of 10 s runs vs 11 single runs divided by the cores.

    python bench/bench_sweep.py [--t-end 10] [--points 11] [--workers N] [--task stiffness]
        [--sim fast] [--contact-backend symbolic]

Prints the wall time of the 11 runs one after another in this process (the ideal parallel time is
that divided by the number of workers), the wall time of ``run_sweep`` on a process pool
(``workers``), and the parallel efficiency = ideal / actual. The sweep's extra cost is the spawn
start-up of its workers (each imports exudyn) and the uneven length of the points.
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path

import yaml

from cbh_exu.app.task_files import load_task
from cbh_exu.params import HopperParams
from cbh_exu.simulation import simulate
from cbh_exu.studies.sweep import run_sweep
from cbh_exu.studies.sweep_points import plan_points
from cbh_exu.studies.task_points import eps_values

ROOT = Path(__file__).resolve().parent.parent


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--t-end", type=float, default=10.0)
    ap.add_argument("--points", type=int, default=11)
    ap.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    ap.add_argument("--task", default="stiffness")
    ap.add_argument("--sim", default="default", help="conf/sim preset, e.g. fast")
    ap.add_argument("--contact-backend", default="python", help="python | symbolic")
    args = ap.parse_args()
    preset = yaml.safe_load((ROOT / "conf" / "sim" / f"{args.sim}.yaml").read_text())
    preset.pop("defaults", None)
    base = HopperParams().replace(sim={**preset, "t_end": args.t_end},
                                  contact={"backend": args.contact_backend})
    task = load_task(args.task)
    eps = eps_values(task, None, args.points)
    points = plan_points(task, base, eps)

    t0 = time.perf_counter()
    for pt in points:
        simulate(pt.params)
    serial = time.perf_counter() - t0

    sweeps = []
    for _ in range(2):  # the first one starts the worker pool, the second reuses it
        with tempfile.TemporaryDirectory() as tmp:
            t0 = time.perf_counter()
            res = run_sweep(task, base, eps, tmp, workers=args.workers, progress=False,
                            plot=False)
            sweeps.append(time.perf_counter() - t0)
    sweep = sweeps[1]
    ideal = serial / args.workers
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    print(f"task {task.name}, {len(points)} points of {args.t_end:g} s, {args.workers} workers"
          f" ({os.cpu_count()} cores, load average {load:.1f}: other work skews the figures)")
    print(f"  {len(points)} single runs, one after another: {serial:8.2f} s"
          f"  ({serial / len(points):.2f} s per run)")
    print(f"  ideal parallel (single runs / workers):  {ideal:8.2f} s")
    print(f"  run_sweep, first (starts the pool):      {sweeps[0]:8.2f} s"
          f"  (pool start-up ~{sweeps[0] - sweeps[1]:.2f} s)")
    print(f"  run_sweep, pool warm (the sweep itself): {sweep:8.2f} s"
          f"  (efficiency {ideal / sweep:.0%}, speed-up {serial / sweep:.2f}x,"
          f" {res.failed} failed)")


if __name__ == "__main__":
    main()
