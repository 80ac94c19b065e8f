"""Speed of ``task=search``: a 200-trial CMA-ES study of 10 s hops with the ``sim=fast`` preset.

    python bench/bench_search.py [--trials 200] [--workers 1 2] [--sampler cmaes] [--sim fast]
        [--t-end 10] [--storage journal sqlite] [--repeat 3] [--parent-only]

For each storage and number of workers, ``--repeat`` times: the wall time of ``run_search`` (the
target is <= 60 s for 200 trials on 2 cores with the default storage: met at 59.7 s and missed
at 77.2 s on the quiet machine, where the simulations' own CPU, 116-141 s, is the floor;
bench/RESULTS.md), the CPU time of this
process (Optuna, its storage, the sampler) and of the worker processes (the simulations), the
sum of the trials' solver wall times, and the best feasible speed found; then the medians side
by side. ``--parent-only`` replaces the simulation by an analytic stand-in (one process): what is
left is the study's own cost per trial (Optuna's storage calls and the sampler). Wall times on a
shared machine are noisy (the load average is printed): the CPU times say what the study costs.
Plots are off (they are written once at the end, not part of the study's scaling).
"""

from __future__ import annotations

import argparse
import math
import os
import resource
import statistics
import tempfile
import time
from dataclasses import replace
from pathlib import Path

import yaml

from cbh_exu.evaluate import Evaluation
from cbh_exu.params import HopperParams
from cbh_exu.studies.pool import shutdown_pools
from cbh_exu.studies.search import run_search, settings_from_task

ROOT = Path(__file__).resolve().parent.parent


def _children_cpu() -> float:
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def stand_in(p: HopperParams) -> Evaluation:
    """An analytic evaluation (no simulation): speed peaks at t = 1.4 mm, omega = 22 rad/s."""
    d = p.design
    speed = 0.2 - 50 * math.log(d.thickness / 1.4e-3) ** 2 - 1e-3 * (d.omega - 22) ** 2
    return Evaluation.from_metrics(p, {
        "ok": True, "success": True, "fallen": False, "yielded": False, "speed": speed,
        "stress_ratio": d.thickness / 2.2e-3, "lift_height_median": 0.02, "slide_share": 0.5,
        "gait": "hop_1to1", "wall_time": 0.0})


def one(base: HopperParams, s: object, workers: int, parent_only: bool) -> dict[str, float]:
    with tempfile.TemporaryDirectory() as tmp:
        c_self, c_kids, t0 = time.process_time(), _children_cpu(), time.perf_counter()
        res = run_search(base, s, tmp, workers=workers, progress=False,
                         evaluate_fn=stand_in if parent_only else None)
        wall = time.perf_counter() - t0
        cpu_self = time.process_time() - c_self
        shutdown_pools()  # reap the workers: their CPU time is counted once they end
        cpu_kids = _children_cpu() - c_kids
    return {"wall": wall, "parent": cpu_self, "workers": cpu_kids,
            "ideal": (cpu_self + cpu_kids) / workers,
            "solver": sum(float(r.get("sim_wall_time") or 0.0) for r in res.rows),
            "best": res.best["speed"] if res.best else math.nan,
            "infeasible": sum(1 for r in res.rows if not r["feasible"]),
            "trials": len(res.rows)}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--trials", type=int, default=200)
    ap.add_argument("--workers", type=int, nargs="+", default=[os.cpu_count() or 1])
    ap.add_argument("--sampler", default="cmaes")
    ap.add_argument("--sim", default="fast", help="conf/sim preset")
    ap.add_argument("--t-end", type=float, default=10.0)
    ap.add_argument("--storage", nargs="+", default=["journal"], help="journal (the default),"
                    " sqlite")
    ap.add_argument("--repeat", type=int, default=1)
    ap.add_argument("--parent-only", action="store_true", help="no simulation: the study's cost")
    args = ap.parse_args()
    preset = yaml.safe_load((ROOT / "conf" / "sim" / f"{args.sim}.yaml").read_text())
    preset.pop("defaults", None)
    base = HopperParams().replace(sim={**preset, "t_end": args.t_end})
    spec = yaml.safe_load((ROOT / "conf" / "task" / "search.yaml").read_text())
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    print(f"{args.trials} trials of {args.sampler}, sim={args.sim}, t_end {args.t_end:g} s"
          f"{', analytic stand-in (no simulation)' if args.parent_only else ''};"
          f" {os.cpu_count()} cores, load average {load:.1f} (other work on the machine skews"
          " the wall times)")
    table = []
    for storage in args.storage:
        s = replace(settings_from_task(spec, base), sampler=args.sampler, n_trials=args.trials,
                    plots=False, storage=None if storage == "journal" else storage)
        for w in ([1] if args.parent_only else args.workers):
            runs = []
            for k in range(args.repeat):
                r = one(base, s, w, args.parent_only)
                runs.append(r)
                print(f"  {storage}, workers {w}, run {k + 1}: wall {r['wall']:6.1f} s; CPU"
                      f" parent {r['parent']:5.1f} s ({1e3 * r['parent'] / r['trials']:.0f}"
                      f" ms/trial), workers {r['workers']:5.1f} s; ideal wall"
                      f" {r['ideal']:5.1f} s; best feasible {r['best']:.4g} m/s,"
                      f" {r['infeasible']} infeasible", flush=True)
            med = {k: statistics.median(r[k] for r in runs) for k in runs[0]}
            table.append((storage, w, len(runs), med))
    print("\n| storage | workers | runs | wall [s] | CPU parent [s] | parent per trial [ms] |"
          " CPU workers [s] | (parent + workers)/workers [s] | best [m/s] |")
    print("|---|---|---|---|---|---|---|---|---|")
    for storage, w, n, m in table:
        print(f"| {storage} | {w} | {n} | {m['wall']:.1f} | {m['parent']:.1f} |"
              f" {1e3 * m['parent'] / m['trials']:.0f} | {m['workers']:.1f} | {m['ideal']:.1f} |"
              f" {m['best']:.4g} |")


if __name__ == "__main__":
    main()
