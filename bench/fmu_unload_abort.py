"""Reproduce the "corrupted double-linked list" abort at interpreter exit after an FMU unload.

    python bench/fmu_unload_abort.py [--runs 40] [--no-malloc-check]

Each run is a fresh ``python`` that instantiates CurvedBeamHopper.fmu twice with fmpy
(``FMU2Slave``, five 10 ms steps each), terminates the first one and frees it either with fmpy's
``freeInstance()`` (``fmi2FreeInstance`` and ``dlclose`` of the FMU binary) or with
``fmi2FreeInstance`` alone (the binary stays loaded), then exits normally. The script counts the
exit statuses (134 = SIGABRT). glibc's heap checks (``libc_malloc_debug.so`` with
``MALLOC_CHECK_=3``, when present) make the abort frequent enough to count.

Measured (2 shared cores, glibc 2.36, pythonfmu 0.7.0, fmpy 0.3.32, exudyn 1.13.6): with
``dlclose`` 5 of 40 runs aborted, without it 0 of 40; without the malloc checks 0 of 40 either
way. The abort is at exit, after all Python code: ``_dl_fini`` → OpenBLAS ``gotoblas_quit`` →
``pthread_join`` → ``__nptl_free_stacks`` → ``_dl_deallocate_tls`` → ``free`` of a thread's TLS
block finds the heap corrupted. A pure-Python pythonfmu FMU (0 of 30) and one that only builds an
Exudyn system (0 of 12) did not abort; one that steps cbh_exu's Stepper (a solver thread parked in
Exudyn's SolveSteps) did (1 of 12); Steppers without an FMU did not (0 of 48). libcosim
(fmu/cosim_run.py without its ``os._exit``, the FMU unloaded at teardown): 1 of 30 with the checks.
"""

from __future__ import annotations

import argparse
import collections
import os
import subprocess
import sys
import tempfile
from pathlib import Path

RUN = """
import sys
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave

fmu, mode = sys.argv[1], sys.argv[2]


def instance():
    md = read_model_description(fmu)
    s = FMU2Slave(guid=md.guid, unzipDirectory=extract(fmu),
                  modelIdentifier=md.coSimulation.modelIdentifier, instanceName="x")
    s.instantiate()
    s.setupExperiment(startTime=0.0)
    s.enterInitializationMode()
    s.exitInitializationMode()
    for k in range(5):
        s.doStep(currentCommunicationPoint=k * 0.01, communicationStepSize=0.01)
    return s


a, b = instance(), instance()
a.terminate()
if mode == "dlclose":
    a.freeInstance()  # fmi2FreeInstance, then dlclose of the FMU binary
else:
    a.fmi2FreeInstance(a.component)  # the binary stays loaded
print("python done", flush=True)
"""

MALLOC_DEBUG = Path("/lib/x86_64-linux-gnu/libc_malloc_debug.so.0")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=40)
    ap.add_argument("--no-malloc-check", action="store_true")
    args = ap.parse_args()
    from cbh_exu.fmu.build import build_fmu
    from cbh_exu.params import HopperParams

    env = dict(os.environ)
    if MALLOC_DEBUG.exists() and not args.no_malloc_check:
        env.update(LD_PRELOAD=str(MALLOC_DEBUG), MALLOC_CHECK_="3")
    with tempfile.TemporaryDirectory() as tmp:
        fmu = build_fmu(HopperParams().replace(sim={"t_end": 0.5}, beam={"n_elements": 4}), tmp)
        counts: dict[str, collections.Counter] = {m: collections.Counter()
                                                   for m in ("dlclose", "keep")}
        for _ in range(args.runs):
            for mode, counter in counts.items():
                out = subprocess.run([sys.executable, "-c", RUN, str(fmu), mode], env=env,
                                     capture_output=True, text=True, timeout=300)
                counter[out.returncode if out.returncode >= 0 else 128 - out.returncode] += 1
    checks = "with" if "LD_PRELOAD" in env else "without"
    for mode, counter in counts.items():
        print(f"{mode:8s} ({checks} malloc checks): exit statuses {dict(sorted(counter.items()))}"
              f" of {args.runs} runs")


if __name__ == "__main__":
    main()
