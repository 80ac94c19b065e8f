"""Run CurvedBeamHopper.fmu in libcosim (libcosimpy), an FMI master that is not FMPy.

``python fmu/cosim_run.py X.fmu --stop 0.5 --step 0.01 [--omega t:w ...] [--set name=value ...]``
prints one JSON object {"time": [...], "<output>": [...]} with the outputs after every step.
"""

from __future__ import annotations

import argparse
import json
import os
import sys


def run(fmu: str, stop: float, step: float, omega: list[tuple[float, float]] | None = None,
        start_values: dict[str, float] | None = None, outputs: list[str] | None = None) -> dict:
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimManipulator import CosimManipulator
    from libcosimpy.CosimObserver import CosimObserver
    from libcosimpy.CosimSlave import CosimLocalSlave

    log_output_level(CosimLogLevel.WARNING)
    ns = 1_000_000_000
    execution = CosimExecution.from_step_size(step_size=round(step * ns))
    slave = CosimLocalSlave(fmu_path=str(fmu), instance_name="hopper")
    idx = execution.add_local_slave(local_slave=slave)
    refs = {v.name.decode(): v.reference for v in execution.slave_variables(idx)}
    for name, value in (start_values or {}).items():
        execution.real_initial_value(idx, refs[name], float(value))
    observer = CosimObserver.create_last_value()
    execution.add_observer(observer=observer)
    manipulator = CosimManipulator.create_override()
    execution.add_manipulator(manipulator=manipulator)
    outputs = outputs or ["foot_x", "foot_z", "rotor_speed", "forward_speed"]
    result: dict[str, list[float]] = {"time": []}
    for name in outputs:
        result[name] = []
    schedule = sorted(omega or [])
    n = round(stop / step)
    for k in range(n):
        t = k * step
        while schedule and schedule[0][0] <= t + 1e-12:
            manipulator.slave_real_values(idx, [refs["omega_command"]], [schedule.pop(0)[1]])
        if not execution.step():
            raise RuntimeError(f"libcosim step {k} failed")
        values = observer.last_real_values(idx, [refs[o] for o in outputs])
        result["time"].append((k + 1) * step)
        for name, v in zip(outputs, values, strict=True):
            result[name].append(v)
    return result


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("fmu")
    ap.add_argument("--stop", type=float, default=0.5)
    ap.add_argument("--step", type=float, default=0.01)
    ap.add_argument("--omega", nargs="*", default=[], help="t:w input changes")
    ap.add_argument("--set", nargs="*", default=[], help="name=value start values")
    a = ap.parse_args()
    omega = [tuple(float(x) for x in s.split(":")) for s in a.omega]
    sv = {s.split("=")[0]: float(s.split("=")[1]) for s in a.set}
    print(json.dumps(run(a.fmu, a.stop, a.step, omega, sv)))
    sys.stdout.flush()
    sys.stderr.flush()
    # libcosim unloads the FMU's native wrapper during interpreter teardown while Python objects
    # it created still exist; under load this aborted now and then ("corrupted double-linked
    # list") after all results were out. The results are complete here: skip that teardown.
    os._exit(0)


if __name__ == "__main__":
    main()
