"""Wall time of a 10 s Table 4.1 run: ANCF at 8 and 16 elements next to the chain models.

    PYTHONPATH=. python bench/bench_ancf.py [--repeat 3] [--models ancf:8,ancf:16,rigid_chain:16]

Prints the median wall time [s] of ``repeat`` runs per model, with steps and Newton iterations
(fixed step sim.dt = 1e-3 s; a run whose step was halved shows more than 10000 steps).
"""

from __future__ import annotations

import argparse
import statistics

from cbh_exu.params import HopperParams
from cbh_exu.simulation import simulate


def bench(kind: str, n: int, repeat: int) -> dict:
    p = HopperParams().replace(beam={"kind": kind, "n_elements": n})
    walls, res = [], None
    for _ in range(repeat):
        res = simulate(p)
        if not res.ok:
            raise RuntimeError(f"{kind} N={n}: {res.reason}")
        walls.append(res.wall_time)
    return {"model": kind, "n": n, "median_wall": statistics.median(walls), "min": min(walls),
            "steps": res.steps, "newton": res.newton_iterations,
            "speed": res.metrics["speed"]}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--models", default="rigid_chain:16,hencky_chain:16,ancf:8,ancf:16")
    a = ap.parse_args()
    print(f"{'model':13s} {'N':>3s} {'median [s]':>10s} {'min [s]':>8s} {'steps':>6s} "
          f"{'newton':>7s} {'speed [m/s]':>11s}")
    for item in a.models.split(","):
        kind, n = item.split(":")
        r = bench(kind, int(n), a.repeat)
        print(f"{r['model']:13s} {r['n']:3d} {r['median_wall']:10.2f} {r['min']:8.2f} "
              f"{r['steps']:6d} {r['newton']:7d} {r['speed']:11.4f}", flush=True)


if __name__ == "__main__":
    main()
