"""What the size guards of :mod:`cbh_exu.checks` stand on: the cost of a run against its size.

Prints, for the default rigid chain and for ANCF at several ``beam.n_elements``, the build time
of the robot and the wall time per time step (a 0.05 s run, the build subtracted), and the time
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

T_END = 0.05  # [s] 50 steps at the default 1 ms


def main() -> None:
    os.environ["CBH_ALLOW_LARGE"] = "1"  # measure beyond the limits
    print("kind          N   build [s]   per step [ms]   10 s run at 1 ms [s]")
    for kind, counts in (("rigid_chain", (16, 64, 256, 1024)), ("ancf", (16, 64, 256, 1024))):
        for n in counts:
            p = HopperParams().replace(beam={"kind": kind, "n_elements": n},
                                       sim={"t_end": T_END})
            t0 = time.perf_counter()
            build_robot(p)
            build = time.perf_counter() - t0
            t0 = time.perf_counter()
            res = simulate(p)
            step = (time.perf_counter() - t0 - build) / max(res.steps, 1)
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
