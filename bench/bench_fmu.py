"""Communication-step overhead of the FMU path vs. the physics.

``PYTHONPATH=. python bench/bench_fmu.py [--t-end 2] [--elements 16]`` times, for the same model:

1. ``simulate`` (one continuous Exudyn run: the physics);
2. ``Stepper`` at communication steps h = 1e-3, 1e-2, 5e-2 s (thread hand-over per step);
3. the FMU through fmpy (adds FMI calls, input/output handling per step).

Each path's wall time is ``physics + start-up + n_steps · overhead``; the start-up (building the
model, starting the solver thread, for fmpy also unpacking and instantiating the FMU) and the
overhead per communication step are fitted by least squares over the three h, and the table
gives the overhead next to the physics of one communication step (h / dt solver steps).
"""

from __future__ import annotations

import argparse
import tempfile
import time

import numpy as np


def main() -> None:
    from fmpy import simulate_fmu

    from cbh_exu.fmu.build import build_fmu
    from cbh_exu.params import HopperParams
    from cbh_exu.simulation import simulate
    from cbh_exu.simulation.stepper import Stepper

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

    physics = best(lambda: simulate(p))
    n_dt = round(a.t_end / p.sim.dt)
    print(f"physics (simulate): {physics:.3f} s for {n_dt} steps of {p.sim.dt} s"
          f" = {1e6 * physics / n_dt:.0f} us per solver step")
    hs = (1e-3, 1e-2, 5e-2)
    totals: dict[str, list[float]] = {"Stepper": [], "fmpy+FMU": []}
    with tempfile.TemporaryDirectory() as tmp:
        fmu = str(build_fmu(p, tmp))
        for h in hs:
            n = round(a.t_end / h)

            def stepped(h=h, n=n):
                st = Stepper(p, record=False).initialize()
                t = 0.0
                for _ in range(n):
                    st.do_step(t, h)
                    t += h
                st.close()

            totals["Stepper"].append(best(stepped))
            totals["fmpy+FMU"].append(best(lambda h=h: simulate_fmu(
                fmu, stop_time=a.t_end, step_size=h, output_interval=h)))
    ns = np.array([round(a.t_end / h) for h in hs], dtype=float)
    per_solver_step = physics / n_dt
    print(f"{'path':10s} {'start-up':>10s} {'per comm. step':>15s}   overhead vs physics of one"
          " communication step")
    for name, ts in totals.items():
        extra = np.array(ts) - physics
        c, fixed = np.polyfit(ns, extra, 1)
        ratios = ", ".join(f"h={h:g}: {100 * c / (per_solver_step * h / p.sim.dt):.0f} %"
                           for h in hs)
        print(f"{name:10s} {1e3 * fixed:8.1f} ms {1e6 * c:12.0f} us   {ratios}")
        print("           raw: " + ", ".join(f"h={h:g} {t:.3f} s" for h, t in zip(hs, ts,
                                                                                  strict=True)))


if __name__ == "__main__":
    main()
