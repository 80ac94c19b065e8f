"""Speed of ``task=search``: a 200-trial CMA-ES study of 10 s hops with the ``sim=fast`` preset.

    python bench/bench_search.py [--trials 200] [--workers 1 2] [--sampler cmaes] [--sim fast]
        [--t-end 10] [--storage sqlite|journal]

For each number of workers: the wall time of ``run_search`` (the target is <= 60 s for 200 trials
on 2 cores), the CPU time of this process (Optuna, its storage, the sampler) and of the worker
processes (the simulations), the sum of the trials' solver wall times, trials per
second, and the best feasible speed found. Wall times on a shared machine are noisy (the load
average is printed): the CPU times say what the study costs. Plots are off (they are written once
at the end, not part of the study's scaling).
"""

from __future__ import annotations

import argparse
import os
import resource
import tempfile
import time
from dataclasses import replace
from pathlib import Path

import yaml

from cbh_exu.params import HopperParams
from cbh_exu.studies.pool import shutdown_pools
from cbh_exu.studies.search import run_search, settings_from_task

ROOT = Path(__file__).resolve().parent.parent


def _children_cpu() -> float:
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--trials", type=int, default=200)
    ap.add_argument("--workers", type=int, nargs="+", default=[os.cpu_count() or 1])
    ap.add_argument("--sampler", default="cmaes")
    ap.add_argument("--sim", default="fast", help="conf/sim preset")
    ap.add_argument("--t-end", type=float, default=10.0)
    ap.add_argument("--storage", default="sqlite", help="sqlite | journal")
    args = ap.parse_args()
    preset = yaml.safe_load((ROOT / "conf" / "sim" / f"{args.sim}.yaml").read_text())
    preset.pop("defaults", None)
    base = HopperParams().replace(sim={**preset, "t_end": args.t_end})
    spec = yaml.safe_load((ROOT / "conf" / "task" / "search.yaml").read_text())
    s = replace(settings_from_task(spec, base), sampler=args.sampler, n_trials=args.trials,
                plots=False, storage=None if args.storage == "sqlite" else args.storage)
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    print(f"{args.trials} trials of {args.sampler}, sim={args.sim}, t_end {args.t_end:g} s,"
          f" storage {args.storage}; {os.cpu_count()} cores, load average {load:.1f} (other"
          " work on the machine skews the wall times)")
    for w in args.workers:
        with tempfile.TemporaryDirectory() as tmp:
            c_self, c_kids, t0 = time.process_time(), _children_cpu(), time.perf_counter()
            res = run_search(base, s, tmp, workers=w, progress=False)
            wall = time.perf_counter() - t0
            cpu_self = time.process_time() - c_self
            shutdown_pools()  # reap the workers: their CPU time is counted once they end
            cpu_kids = _children_cpu() - c_kids
        sims = sum(float(r.get("sim_wall_time") or 0.0) for r in res.rows)
        best = res.best["speed"] if res.best else float("nan")
        print(f"  workers {w}: wall {wall:6.1f} s ({len(res.rows) / wall:.2f} trials/s);"
              f" CPU: this process {cpu_self:5.1f} s (Optuna, storage, sampler"
              f"{'' if w > 1 else ', simulations'}), workers {cpu_kids:5.1f} s (incl. start-up);"
              f" ideal wall on {w} idle core(s) {(cpu_self + cpu_kids) / w:5.1f} s; solver wall"
              f" times sum to {sims:5.1f} s; best feasible speed {best:.4g} m/s,"
              f" {sum(1 for r in res.rows if not r['feasible'])} infeasible")


if __name__ == "__main__":
    main()
