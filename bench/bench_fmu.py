"""Communication-step overhead of the FMU path vs. the physics.

``PYTHONPATH=. python bench/bench_fmu.py [--t-end 2] [--elements 16]`` times, for the same model:

1. ``simulate`` (one continuous Exudyn run: the physics);
2. ``Stepper`` at communication steps h = 1e-3, 1e-2, 5e-2 s (thread hand-over per step);
3. the FMU through fmpy (adds FMI calls, input/output handling per step).

and prints the wall time per communication step above the physics, in microseconds.
"""

from __future__ import annotations

import argparse
import tempfile
import time


def main() -> None:
    from fmpy import simulate_fmu

    from cbh_exu.fmu_build import build_fmu
    from cbh_exu.params import HopperParams
    from cbh_exu.simulation import simulate
    from cbh_exu.stepper import Stepper

    ap = argparse.ArgumentParser()
    ap.add_argument("--t-end", type=float, default=2.0)
    ap.add_argument("--elements", type=int, default=16)
    ap.add_argument("--repeat", type=int, default=3)
    a = ap.parse_args()
    p = HopperParams().replace(sim={"t_end": a.t_end}, beam={"n_elements": a.elements})

    def best(f):
        times = []
        for _ in range(a.repeat):
            t0 = time.perf_counter()
            f()
            times.append(time.perf_counter() - t0)
        return min(times)

    physics = best(lambda: simulate(p, with_metrics=False))
    n_dt = round(a.t_end / p.sim.dt)
    print(f"physics (simulate): {physics:.3f} s for {n_dt} steps of {p.sim.dt} s"
          f" = {1e6 * physics / n_dt:.0f} us per solver step")
    with tempfile.TemporaryDirectory() as tmp:
        fmu = str(build_fmu(p, tmp))
        for h in (1e-3, 1e-2, 5e-2):
            n = round(a.t_end / h)

            def stepped(h=h, n=n):
                st = Stepper(p, record=False).initialize()
                t = 0.0
                for _ in range(n):
                    st.do_step(t, h)
                    t += h
                st.close()

            ts = best(stepped)
            tf = best(lambda h=h: simulate_fmu(fmu, stop_time=a.t_end, step_size=h,
                                               output_interval=h))
            print(f"h = {h:g} s ({n} steps): Stepper {ts:.3f} s"
                  f" (+{1e6 * (ts - physics) / n:.0f} us/step), fmpy+FMU {tf:.3f} s"
                  f" (+{1e6 * (tf - physics) / n:.0f} us/step over the physics)")


if __name__ == "__main__":
    main()
