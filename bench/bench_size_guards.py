"""What the size guards of :mod:`cbh_exu.checks` stand on: the cost of a run against its size.

Prints, for the default rigid chain and for ANCF at several ``beam.n_elements``, the build time
of the robot and the wall time per time step (the difference of a 0.1 s and a 0.05 s run over
their 50 extra steps, after a warm-up run: the build cancels), and the time
of the parameter check for several ``design.head_n_chords`` (the curve is cut into that many
equal chords), beyond the limits (``CBH_ALLOW_LARGE=1`` set here). The figures are in
bench/RESULTS.md, section "Nothing lost, round two".

    python bench/bench_size_guards.py
"""

from __future__ import annotations

import os
import time

from cbh_exu.checks import problems
from cbh_exu.params import HopperParams
from cbh_exu.robots import build_robot
from cbh_exu.simulation import simulate

T_SHORT, T_LONG = 0.05, 0.1  # [s] 50 and 100 steps at the default 1 ms


def main() -> None:
    os.environ["CBH_ALLOW_LARGE"] = "1"  # measure beyond the limits
    print("kind          N   build [s]   per step [ms]   10 s run at 1 ms [s]")
    for kind, counts in (("rigid_chain", (16, 64, 256, 1024)), ("ancf", (16, 64, 256, 1024))):
        for n in counts:
            p = HopperParams().replace(beam={"kind": kind, "n_elements": n})
            t0 = time.perf_counter()
            build_robot(p)
            build = time.perf_counter() - t0
            simulate(p.replace(sim={"t_end": 0.002}))  # warm: the layout and robot caches
            walls, steps = [], []
            for t_end in (T_SHORT, T_LONG):
                t0 = time.perf_counter()
                res = simulate(p.replace(sim={"t_end": t_end}))
                walls.append(time.perf_counter() - t0)
                steps.append(res.steps)
            step = (walls[1] - walls[0]) / max(steps[1] - steps[0], 1)
            print(f"{kind:<12} {n:4d}  {build:9.2f}   {1e3 * step:13.2f}   {1e4 * step:18.0f}",
                  flush=True)
    print("\ndesign.head_n_chords   check [s]")
    for n in (16, 256, 1024, 4096):
        p = HopperParams().replace(design={"head_n_chords": n})
        t0 = time.perf_counter()
        problems(p)
        print(f"{n:20d}   {time.perf_counter() - t0:9.2f}", flush=True)


if __name__ == "__main__":
    main()
