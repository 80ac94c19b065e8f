"""Time a 10 s Table 4.1 run: wall time, real-time factor, steps and Newton iterations per step.

Usage: ``PYTHONPATH=. python bench/bench_simulate.py [--repeat 5] [--omega 19.45 20]
[--t-end 10] [--dt 1e-3]``. Each configuration is run ``--repeat`` times after one warm-up run;
the median wall time is reported (simulate's own wall time: building + integration, no metrics).
"""

from __future__ import annotations

import argparse
import platform
import statistics
import time

import exudyn as exu

from cbh_exu import HopperParams, simulate
from cbh_exu.evaluate import evaluate


def bench(omega: float, repeat: int, t_end: float, dt: float) -> dict[str, float]:
    p = HopperParams().replace(design={"omega": omega}, sim={"t_end": t_end, "dt": dt})
    simulate(p)  # warm-up (imports, first-call overheads)
    walls: list[float] = []
    res = None
    for _ in range(repeat):
        t0 = time.perf_counter()
        res = simulate(p)
        walls.append(time.perf_counter() - t0)
        if not res.ok:
            raise SystemExit(f"run failed: {res.reason}")
    wall = statistics.median(walls)
    speed = evaluate(p).metrics["speed"]
    return {"omega": omega, "wall": wall, "wall_min": min(walls), "wall_max": max(walls),
            "rtf": t_end / wall, "steps": res.steps, "newton": res.newton_iterations,
            "newton_per_step": res.newton_iterations / max(res.steps, 1), "speed": speed}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--omega", type=float, nargs="+", default=[19.45, 20.0])
    ap.add_argument("--t-end", type=float, default=10.0)
    ap.add_argument("--dt", type=float, default=1e-3)
    args = ap.parse_args()
    print(f"exudyn {exu.__version__}, python {platform.python_version()}, "
          f"{platform.machine()}, t_end {args.t_end} s, dt {args.dt} s, repeat {args.repeat}")
    print(f"{'omega':>7} {'wall[s]':>8} {'min..max':>13} {'RTF':>6} {'steps':>6} "
          f"{'newton':>7} {'newton/step':>11} {'speed[m/s]':>10}")
    for omega in args.omega:
        r = bench(omega, args.repeat, args.t_end, args.dt)
        print(f"{r['omega']:7.2f} {r['wall']:8.3f} {r['wall_min']:6.3f}..{r['wall_max']:<6.3f} "
              f"{r['rtf']:6.2f} {r['steps']:6d} {r['newton']:7d} {r['newton_per_step']:11.2f} "
              f"{r['speed']:10.5f}")


if __name__ == "__main__":
    main()
