"""Communication-step overhead of the FMU path vs. the physics; the FMU's reliability figures.

``PYTHONPATH=. python bench/bench_fmu.py [--t-end 2] [--elements 16]`` times, for the same model:

1. ``simulate`` (one continuous Exudyn run: the physics);
2. ``Stepper`` at communication steps h = 1e-3, 1e-2, 5e-2 s (thread hand-over per step);
3. the FMU through fmpy (adds FMI calls, input/output handling per step).

Each path's wall time is ``physics + start-up + n_steps · overhead``; the start-up (building the
model, starting the solver thread, for fmpy also unpacking and instantiating the FMU) and the
overhead per communication step are fitted by least squares over the three h, and the table
gives the overhead next to the physics of one communication step (h / dt solver steps).

``PYTHONPATH=. python bench/bench_fmu.py --reliability`` measures what issues 19/21 were about,
through fmpy where a host sees it (run it with ``PYTHONPATH=<an older checkout>`` for the figures
before; the script needs only ``build_fmu`` of the package):

1. RSS growth per 100 instantiate/free cycles (tiny model, after 100 cycles of warm-up; gc and
   ``malloc_trim`` before each reading, in a fresh process);
2. the bound of one fmi2DoStep: the time of a refused absurd step and of the longest accepted
   one (``MAX_STEP_SOLVER_STEPS`` solver steps, default robot);
3. the state after 40 s simulated (default robot, h = 10 ms): its size (pickled, the Python
   object pythonfmu keeps) and the time of fmi2SetFMUstate;
4. what the checkpoints cost: the worst fmi2SetFMUstate, the run's wall time with and without
   them, and the departure of the checkpointed run from the uninterrupted one.
"""

from __future__ import annotations

import argparse
import tempfile
import time

import numpy as np

CYCLES = r"""
import ctypes, gc, json, sys
import fmpy
from fmpy.fmi2 import FMU2Slave
fmu, n, warm = sys.argv[1], int(sys.argv[2]), int(sys.argv[3])
md = fmpy.read_model_description(fmu)
unzip = fmpy.extract(fmu)
libc = ctypes.CDLL("libc.so.6")
def rss():
    gc.collect()
    libc.malloc_trim(0)
    for line in open("/proc/self/status"):
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) / 1024
out = []
for k in range(warm + n):
    s = FMU2Slave(guid=md.guid, unzipDirectory=unzip,
                  modelIdentifier=md.coSimulation.modelIdentifier, instanceName="c")
    s.instantiate()
    s.setupExperiment(startTime=0.0); s.enterInitializationMode(); s.exitInitializationMode()
    s.doStep(0.0, 0.01)
    s.terminate(); s.freeInstance()
    if k + 1 == warm or (k + 1 > warm and (k + 1 - warm) % 100 == 0):
        out.append([k + 1, rss()])
print(json.dumps(out))
"""


def reliability() -> None:
    """The figures of bench/RESULTS.md, "FMU reliability and FMI 3.0 (issue 19/21)"."""
    import json
    import os
    import pickle
    import subprocess
    import sys

    import fmpy
    from fmpy.fmi1 import FMICallException
    from fmpy.fmi2 import FMU2Slave

    from cbh_exu.fmu.build import build_fmu
    from cbh_exu.params import HopperParams

    print("package:", os.path.dirname(__import__("cbh_exu").__file__))
    with tempfile.TemporaryDirectory() as tmp:
        tiny = build_fmu(HopperParams().replace(sim={"t_end": 0.02}, beam={"n_elements": 2}),
                         os.path.join(tmp, "tiny"))
        out = subprocess.run([sys.executable, "-c", CYCLES, str(tiny), "500", "100"],
                             capture_output=True, text=True, check=True)
        rows = json.loads(out.stdout.strip().splitlines()[-1])
        steps = [b[1] - a[1] for a, b in zip(rows, rows[1:], strict=False)]
        print(f"1. RSS after {rows[0][0]} cycles {rows[0][1]:.1f} MB, then per 100 cycles: "
              + ", ".join(f"{d:+.2f}" for d in steps)
              + f" MB; 500 cycles: {rows[-1][1] - rows[0][1]:+.2f} MB")

        p = HopperParams().replace(sim={"t_end": 40.0})
        path = str(build_fmu(p, os.path.join(tmp, "default")))
        md = fmpy.read_model_description(path)

        def instance():
            s = FMU2Slave(guid=md.guid, unzipDirectory=fmpy.extract(path),
                          modelIdentifier=md.coSimulation.modelIdentifier, instanceName="b")
            s.instantiate()
            s.setupExperiment(startTime=0.0)
            s.enterInitializationMode()
            s.exitInitializationMode()
            return s

        try:
            from cbh_exu.fmu.slave import MAX_STEP_SOLVER_STEPS
        except ImportError:
            MAX_STEP_SOLVER_STEPS = None  # noqa: N806 -- the code before the bound
        if MAX_STEP_SOLVER_STEPS is None:
            print("2. no bound: doStep(0, 1e9) is 1e12 solver steps (not run)")
        else:
            s = instance()
            t0 = time.perf_counter()
            try:
                s.doStep(0.0, 1e9)
            except FMICallException as exc:
                status = exc.status
            refused = time.perf_counter() - t0
            h_max = MAX_STEP_SOLVER_STEPS * p.sim.dt
            t0 = time.perf_counter()
            s.doStep(0.0, h_max)
            longest = time.perf_counter() - t0
            s.terminate()
            s.freeInstance()
            print(f"2. doStep(0, 1e9): status {status} after {1e3 * refused:.2f} ms;"
                  f" the longest accepted step, h = {h_max:g} s ({MAX_STEP_SOLVER_STEPS}"
                  f" solver steps): {longest:.1f} s")

        s = instance()
        h, n = 0.01, 4000
        t0 = time.perf_counter()
        for k in range(n):
            s.doStep(k * h, h)
        run = time.perf_counter() - t0
        t0 = time.perf_counter()
        state = s.getFMUstate()
        t_get = time.perf_counter() - t0
        t0 = time.perf_counter()
        s.setFMUstate(state)
        t_set = time.perf_counter() - t0
        s.freeFMUstate(state)
        s.terminate()
        s.freeInstance()
        size = _state_size(p, h, n, pickle)
        print(f"3. 40 s simulated ({n} steps of {h} s) in {run:.1f} s; fmi2GetFMUstate"
              f" {1e3 * t_get:.1f} ms, fmi2SetFMUstate {t_set:.2f} s; the state's journal"
              f" {size[0]} entries, {size[1] / 1e3:.0f} kB pickled")
    _checkpoint_costs()


def _checkpoint_costs() -> None:
    """4. What the checkpoints cost (default robot, h = 10 ms, 10 s): the worst fmi2SetFMUstate
    (a state just before a checkpoint: the longest replay), the wall time with and without
    checkpoints, and how far the checkpointed run departs from the uninterrupted one."""
    try:
        from cbh_exu.fmu.checkpoint import CHECKPOINT_STEPS, CheckpointedRun
    except ImportError:
        print("4. no checkpoints in this code")
        return
    from cbh_exu.params import HopperParams

    p = HopperParams()
    h, n = 0.01, 1000
    runs, walls = {}, {}
    for name, every in (("uninterrupted", 10**12), ("checkpointed", CHECKPOINT_STEPS)):
        run = CheckpointedRun(p, every=every)
        xs = []
        t0 = time.perf_counter()
        worst = None
        for k in range(n):
            if run.steps + 20 >= CHECKPOINT_STEPS and worst is None and name == "checkpointed":
                worst = run.get_state()  # the last communication point before the checkpoint
            run.do_step(k * h, h)
            xs.append(run.outputs()["foot_x"])
        walls[name] = time.perf_counter() - t0
        runs[name] = (xs, run.n_checkpoints)
        if worst is not None:
            t0 = time.perf_counter()
            run.set_state(worst)
            t_worst = time.perf_counter() - t0
        run.close()
    (xa, _), (xb, n_cp) = runs["uninterrupted"], runs["checkpointed"]
    diff = max(abs(a - b) for a, b in zip(xa, xb, strict=True))
    speed = [(x[-1] - x[199]) / 8.0 for x in (xa, xb)]
    print(f"4. checkpoint every {CHECKPOINT_STEPS} solver steps: worst fmi2SetFMUstate (replay"
          f" of {CHECKPOINT_STEPS - 20}+ steps) {t_worst:.2f} s; 10 s simulated in"
          f" {walls['uninterrupted']:.1f} s without checkpoints, {walls['checkpointed']:.1f} s"
          f" with {n_cp}; max |foot_x difference| {diff:.2g} m, speed (last 8 s)"
          f" {speed[0]:.5f} vs {speed[1]:.5f} m/s")


def _state_size(p, h: float, n: int, pickle) -> tuple[int, int]:
    """(journal entries, pickled bytes) of the FMU's state after n steps of h, as the slave
    keeps it (the checkpointed run; before it, the stepper's whole journal)."""
    try:
        from cbh_exu.fmu.checkpoint import CheckpointedRun as run_class
    except ImportError:
        from cbh_exu.simulation.stepper import Stepper

        def run_class(q):
            return Stepper(q, record=False).initialize()
    run = run_class(p)
    for k in range(n):
        run.do_step(k * h, h)
    state = run.get_state()
    run.close()
    return len(state["journal"]), len(pickle.dumps(state))


def main() -> None:
    import sys

    if "--reliability" in sys.argv:
        reliability()
        return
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
