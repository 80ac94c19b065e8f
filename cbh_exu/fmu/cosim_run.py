"""Run CurvedBeamHopper.fmu in libcosim (libcosimpy), an FMI master that is not FMPy.

``python fmu/cosim_run.py X.fmu --stop 0.5 --step 0.01 [--omega t:w ...] [--set name=value ...]``
prints one JSON object {"time": [...], "<output>": [...]} with the outputs after every step.

``--set`` takes any Real, Integer, String or Boolean parameter or input of the FMU with a value
of its type (``beam.n_elements=8``, ``design.thickness=1.2e-3``); the Enumeration parameters
(``beam.kind``, ``head.direction``, ...) are refused: libcosim 0.0.6 ignores FMI Enumeration
variables (they keep the values the FMU was built with); ``--omega t:w`` changes the input
omega_command [rad/s] to ``w`` from time ``t`` [s] on. Bad input is refused before the run with a
one-line message and exit status 2: an unknown name, a value of the wrong type, a non-finite
``--omega``, and start values the FMU itself refuses (checked by initializing the FMU once with
FMPy first: libcosim 0.0.6 aborts the whole process, exit 134, when an FMU refuses its
initialization, because the error is thrown on one of its worker threads). A step the FMU
refuses during the run ends it with a one-line message and exit status 1.
"""

from __future__ import annotations

import argparse
import difflib
import json
import math
import sys
from typing import Any

SETTABLE = ("parameter", "input")


class UsageError(ValueError):
    """Bad command-line input: reported in one line, exit status 2."""


def _variables(fmu: str) -> dict[str, Any]:
    import fmpy

    return {v.name: v for v in fmpy.read_model_description(fmu).modelVariables}


def parse_start_values(items: list[str], variables: dict[str, Any]) -> dict[str, Any]:
    """``name=value`` strings → {name: value of the variable's type}; UsageError when bad."""
    out: dict[str, Any] = {}
    for item in items:
        name, sep, text = item.partition("=")
        name = name.strip()
        if not sep or not name:
            raise UsageError(f"--set {item!r}: expected name=value")
        var = variables.get(name)
        if var is None:
            close = difflib.get_close_matches(name, list(variables), n=3)
            hint = f" (did you mean {', '.join(close)}?)" if close else ""
            raise UsageError(f"--set {name}: the FMU has no variable of that name{hint}")
        if var.causality not in SETTABLE:
            raise UsageError(f"--set {name}: it is an {var.causality}, not a parameter or input")
        if var.type == "Enumeration":
            raise UsageError(
                f"--set {name}: an Enumeration, and libcosim 0.0.6 ignores FMI Enumeration"
                " variables (libcosim issue #246): build the FMU with it instead (python -m"
                f" cbh_exu task=fmu {name}=<value>) or use another host (fmpy, ecospy)")
        try:
            if var.type == "Real":
                value: Any = float(text)
            elif var.type == "Integer":
                value = int(text)
            elif var.type == "Boolean":
                low = text.strip().lower()
                if low not in ("true", "false", "1", "0"):
                    raise ValueError(text)
                value = low in ("true", "1")
            else:
                value = text
        except ValueError:
            raise UsageError(f"--set {name}={text}: not a valid {var.type} value") from None
        out[name] = value
    return out


def parse_omega(items: list[str]) -> list[tuple[float, float]]:
    """``t:w`` strings → sorted [(t [s], w [rad/s])]; UsageError when bad."""
    out = []
    for item in items:
        parts = item.split(":")
        try:
            t, w = (float(x) for x in parts)
        except ValueError:
            raise UsageError(f"--omega {item!r}: expected t:w, two numbers (s, rad/s)") from None
        if not (math.isfinite(t) and t >= 0 and math.isfinite(w)):
            raise UsageError(f"--omega {item!r}: t must be a finite number >= 0 [s] and w a"
                             " finite number [rad/s]")
        out.append((t, w))
    return sorted(out)


def check_initialization(fmu: str, start_values: dict[str, Any]) -> list[str]:
    """Initialize the FMU once with FMPy and these start values; the FMU's error messages ([]
    when it accepts them)."""
    import shutil

    import fmpy
    from fmpy.fmi1 import FMICallException
    from fmpy.fmi2 import FMU2Slave, fmi2CallbackFunctions, fmi2CallbackLoggerTYPE
    from fmpy.simulation import apply_start_values

    md = fmpy.read_model_description(fmu)
    unzip = fmpy.extract(fmu)
    messages: list[str] = []

    def logger(_env, _name, status, _category, message):
        if status >= 3:  # fmi2Error, fmi2Fatal
            messages.append(message.decode(errors="replace"))

    failed = False
    slave = FMU2Slave(guid=md.guid, unzipDirectory=unzip,
                      modelIdentifier=md.coSimulation.modelIdentifier, instanceName="check")
    callbacks = fmi2CallbackFunctions()
    callbacks.logger = fmi2CallbackLoggerTYPE(logger)
    try:
        slave.instantiate(callbacks=callbacks)
    except Exception:  # noqa: BLE001 -- fmpy: "Failed to instantiate model"
        shutil.rmtree(unzip, ignore_errors=True)
        return messages or ["the FMU could not be instantiated"]
    try:
        slave.setupExperiment(startTime=0.0)
        slave.enterInitializationMode()
        apply_start_values(slave, md, dict(start_values))
        slave.exitInitializationMode()
    except FMICallException:
        failed = True
    finally:
        try:
            slave.terminate()
        except FMICallException:
            pass
        slave.freeInstance()
        shutil.rmtree(unzip, ignore_errors=True)
    return messages or (["the FMU refused its initialization"] if failed else [])


def run(fmu: str, stop: float, step: float, omega: list[tuple[float, float]] | None = None,
        start_values: dict[str, Any] | None = None, outputs: list[str] | None = None) -> dict:
    """Run the FMU in libcosim; the outputs after every step. RuntimeError when a step fails."""
    from libcosimpy._internal import get_last_error_message
    from libcosimpy.CosimEnums import CosimVariableType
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
    desc = {v.name.decode(): v for v in execution.slave_variables(idx)}
    refs = {name: v.reference for name, v in desc.items()}
    setters = {CosimVariableType.REAL: execution.real_initial_value,
               CosimVariableType.INTEGER: execution.integer_initial_value,
               CosimVariableType.STRING: execution.string_initial_value,
               CosimVariableType.BOOLEAN: execution.boolean_initial_value}
    for name, value in (start_values or {}).items():
        setter = setters[CosimVariableType(desc[name].type)]
        if not setter(idx, refs[name], value):
            raise RuntimeError(f"libcosim refused the start value {name}={value!r}:"
                               f" {get_last_error_message().strip()}")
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
            raise RuntimeError(f"libcosim step {k} (from t = {t:.6g} s) failed:"
                               f" {get_last_error_message().strip()}")
        values = observer.last_real_values(idx, [refs[o] for o in outputs])
        result["time"].append((k + 1) * step)
        for name, v in zip(outputs, values, strict=True):
            result[name].append(v)
    return result


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("fmu")
    ap.add_argument("--stop", type=float, default=0.5, help="end time [s]")
    ap.add_argument("--step", type=float, default=0.01, help="communication step [s]")
    ap.add_argument("--omega", nargs="*", default=[], help="t:w input changes [s]:[rad/s]")
    ap.add_argument("--set", nargs="*", default=[], help="name=value start values")
    a = ap.parse_args(argv)
    try:
        for key, value in (("--stop", a.stop), ("--step", a.step)):
            if not (math.isfinite(value) and value > 0):
                raise UsageError(f"{key} must be a finite number > 0 [s] (got {value!r})")
        try:
            variables = _variables(a.fmu)
        except Exception as exc:  # noqa: BLE001 -- a missing or broken file: one line
            raise UsageError(f"cannot read the FMU {a.fmu}: {exc}") from None
        omega = parse_omega(a.omega)
        start_values = parse_start_values(a.set, variables)
        refused = check_initialization(a.fmu, start_values)
        if refused:
            raise UsageError("the FMU refused the start values: " + "; ".join(refused))
    except UsageError as exc:
        print(f"cosim_run: {exc}", file=sys.stderr)
        return 2
    try:
        result = run(a.fmu, a.stop, a.step, omega, start_values)
    except RuntimeError as exc:
        print(f"cosim_run: {exc}", file=sys.stderr)
        return 1
    print(json.dumps(result))
    return 0


if __name__ == "__main__":
    sys.exit(main())
