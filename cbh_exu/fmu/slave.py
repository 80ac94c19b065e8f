"""The CurvedBeamHopper FMU's model: what ``fmu/CurvedBeamHopper.py`` (the pythonfmu slave) runs.

The slave file is only an entry point: it loads the FMU's own copy of this package (from the
instance's resources, see that file) and hands every FMI call to a :class:`SlaveModel`. Keeping the
model here means each instance runs the code of the FMU it came from, and nothing of it has to be
read from disk after instantiation.

Status protocol
---------------
pythonfmu 0.7 can only return fmi2OK, fmi2Discard (do_step returned False) or fmi2Fatal (a Python
exception; pythonfmu then also frees the instance's Python objects, and a later
fmi2FreeInstance frees them again). The FMU's linux64 binary is a status shim
(``fmu/shim/fmi2_status_shim.c``) in front of pythonfmu's: a call during which the model logged a
message with status fmi2Error returns fmi2Error. So, behind the shim, the model never raises: a
failed call logs its reason (:meth:`SlaveModel.fail`) and returns normally; the instance stays
usable where that makes sense (a refused step or input changes nothing) and says why not where
it does not (after a solver failure: fmi2Reset or fmi2SetFMUstate). Without the shim (win64, or
an FMU built without a C compiler) it falls back to pythonfmu's statuses: fmi2Discard for a failed
step, fmi2Fatal (an exception) for invalid parameters or input, with the message also on stderr.
"""

from __future__ import annotations

import json
import logging
import math
import os
from collections.abc import Callable
from dataclasses import fields
from pathlib import Path
from typing import Any

from pythonfmu import Fmi2Causality, Fmi2Variability, Integer, Real, String
from pythonfmu.default_experiment import DefaultExperiment
from pythonfmu.enums import Fmi2Initial, Fmi2Status
from pythonfmu.logmsg import LogMsg

from ..checks import problems
from ..params import HopperParams
from ..simulation.stepper import OUTPUT_NAMES, Stepper, contact_output_names
from .build import (
    GROUPS,
    OPTIONAL_FLOATS,
    OUTPUT_UNITS,
    PARAMETER_INFO,
    STRUCTURAL,
    default_step_size,
)

log = logging.getLogger(__name__)

_INITIAL_CACHE: dict[str, dict[str, float]] = {}


def _initial_outputs(p: HopperParams) -> dict[str, float]:
    """The outputs at t = 0 of a parameter set (the outputs' start values), cached."""
    key = json.dumps(p.to_dict(), sort_keys=True)
    if key not in _INITIAL_CACHE:
        st = Stepper(p, record=False).initialize()
        _INITIAL_CACHE[key] = st.outputs()
        st.close()
    return _INITIAL_CACHE[key]


class CallFailedError(RuntimeError):
    """An FMI call failed (raised only without the status shim: pythonfmu makes it fmi2Fatal)."""


class SlaveModel:
    """Everything the CurvedBeamHopper slave does, for one FMU instance.

    ``slave`` is the pythonfmu ``Fmi2Slave``: the model registers the FMU's variables on it and
    writes log messages into its queue. The model keeps no reference to the slave (the slave
    refers to the model): when pythonfmu drops the instance (fmi2Reset, fmi2FreeInstance) both
    are freed at once and the model's solver thread ends (:meth:`close`), with no garbage cycle
    left for a later collection. ``shim`` tells whether the host talks to the status shim.
    """

    def __init__(self, slave: Any, *, shim: bool):
        self.shim = shim
        self._queue: list = slave.log_queue
        self._name = str(slave.instance_name)
        res = Path(slave.resources) if slave.resources else None
        path = res / "defaults.json" if res is not None else None
        if path is not None and path.is_file():
            data = json.loads(path.read_text())
        else:
            data = HopperParams().to_dict()
        self._base = HopperParams.from_dict(data)
        self._values: dict[str, object] = {}
        self._kinds: dict[str, type] = {}
        for group in GROUPS:
            sub = getattr(self._base, group)
            for f in fields(sub):
                key = f"{group}.{f.name}"
                if key not in PARAMETER_INFO:
                    continue
                value = getattr(sub, f.name)
                if key in OPTIONAL_FLOATS and value is None:
                    value = 0.0
                self._values[key] = value
                slave.register_variable(self._parameter(key, value))
        self._n_points = int(self._base.contact.points)
        self._omega_input = float(self._base.design.omega)
        self._omega_input_set = False
        slave.register_variable(Real(
            "omega_command", causality=Fmi2Causality.input, variability=Fmi2Variability.continuous,
            start=self._omega_input, getter=lambda: self._omega_input, setter=self._set_omega,
            description="commanded rotor speed omega_des [rad/s] (magnitude; head.direction sets"
                        " the sense); until set, design.omega"))
        self._out: dict[str, float] = {}
        names = list(OUTPUT_NAMES) + contact_output_names(self._n_points)
        initial = _initial_outputs(self._base)  # the outputs at t = 0 of the built defaults
        for name in names:
            self._out[name] = int(initial[name]) if name.endswith("_state") else initial[name]
            _, desc = OUTPUT_UNITS[name.split("_", 1)[1] if name.startswith("contact") else name]
            if name.startswith("contact"):
                desc = f"contact point {name[7]} (0 = back): {desc}"
            cls = Integer if name.endswith("_state") else Real
            var = Fmi2Variability.discrete if cls is Integer else Fmi2Variability.continuous
            slave.register_variable(cls(
                name, causality=Fmi2Causality.output, variability=var,
                initial=Fmi2Initial.exact, start=self._out[name], description=desc,
                getter=lambda n=name: self._out[n]))
        s = self._base.sim
        slave.default_experiment = DefaultExperiment(
            start_time=0.0, stop_time=float(s.t_end), step_size=default_step_size(s.dt))
        self.stepper: Stepper | None = None
        self._t0 = 0.0  # [s] the host's start time: model time = host time - _t0
        self._failed = ""  # why the model cannot go on (a solver failure); "" while it can

    # ----------------------------------------------------------------------------------------
    def _parameter(self, key: str, value: object):
        unit, desc = PARAMETER_INFO[key]
        if key in STRUCTURAL:
            desc += " (structural: fixed when the FMU was built)"
        kw: dict[str, Any] = dict(
            causality=Fmi2Causality.parameter, variability=Fmi2Variability.fixed,
            description=f"{desc} [{unit}]" if unit else desc,
            getter=lambda: self._values[key], setter=lambda v: self._set_parameter(key, v))
        if isinstance(value, (bool, str)):
            self._kinds[key] = str
            return String(key, start=str(value), **kw)
        if isinstance(value, int):
            self._kinds[key] = int
            return Integer(key, start=int(value), **kw)
        self._kinds[key] = float
        return Real(key, start=float(value), **kw)

    def _set_parameter(self, key: str, value: object) -> None:
        value = self._kinds[key](value)
        if self.stepper is not None:
            if value != self._values[key]:
                self.fail(f"parameter {key} is fixed once the model is initialized (set it before"
                          " fmi2ExitInitializationMode, or fmi2Reset first); the value"
                          f" {self._values[key]!r} is kept")
                self._refuse()
            return
        self._values[key] = value

    def _set_omega(self, value: float) -> None:
        w = float(value)
        if not math.isfinite(w):
            self.fail(f"omega_command must be a finite number [rad/s] (got {w!r}); the value"
                      f" {self._omega_input!r} rad/s is kept")
            self._refuse()
            return
        self._omega_input = w
        self._omega_input_set = True
        if self.stepper is not None and self.stepper.solver is not None:
            self.stepper.set_omega_command(w)

    def _params(self) -> tuple[HopperParams | None, list[str]]:
        data = self._base.to_dict()
        for key, value in self._values.items():
            group, name = key.split(".")
            if key in OPTIONAL_FLOATS:
                value = None if float(value) == 0.0 else float(value)
            data[group][name] = value
        found = []
        if int(self._values["contact.points"]) != self._n_points:
            found.append(f"contact.points is structural: this FMU was built with"
                         f" {self._n_points} contact points"
                         f" (outputs contact0..{self._n_points - 1});"
                         f" rebuild it with contact.points={self._values['contact.points']}")
        try:
            p = HopperParams.from_dict(data)
        except Exception as exc:  # noqa: BLE001 -- reported as problems
            return None, found + [str(exc)]
        return p, found + problems(p)

    # ----------------------------------------------------------------------------------------
    def fail(self, msg: str) -> None:
        """Report a failed call: an fmi2Error log message (the shim makes it the call's status)."""
        self._queue.append(LogMsg(Fmi2Status.error, "logStatusError", msg))
        if not self.shim:  # pythonfmu shows messages only with debug logging on
            log.error("[%s] %s", self._name, msg)

    def _refuse(self) -> None:
        """End a failed call: behind the shim the logged error is the status; without it, only
        an exception (fmi2Fatal) stops the host."""
        if not self.shim:
            raise CallFailedError("; ".join(m.msg for m in self._queue[-1:]))

    def guard(self, what: str, call: Callable[[], Any], default: Any = None) -> Any:
        """Run one FMI call; an unexpected exception becomes an fmi2Error message (behind the
        shim) so that it never reaches pythonfmu as fmi2Fatal."""
        try:
            return call()
        except CallFailedError:
            raise
        except Exception as exc:  # noqa: BLE001 -- every failure is reported to the host
            if not self.shim:
                raise
            msg = str(exc).strip().splitlines()
            self.fail(f"{what} failed: {type(exc).__name__}: {msg[-1] if msg else exc!r}")
            return default

    # ----------------------------------------------------------------------------------------
    def setup_experiment(self, start_time: float, stop_time: float | None,
                         tolerance: float | None) -> None:
        if not math.isfinite(float(start_time)):
            self.fail(f"the start time must be a finite number [s] (got {start_time!r})")
            self._refuse()
            return
        self._t0 = float(start_time)

    def exit_initialization_mode(self) -> None:
        p, found = self._params()
        if found:
            for msg in found:
                self.fail(f"invalid parameter: {msg}")
            self._refuse()
            return
        record = os.environ.get("CBH_FMU_RECORD", "0") == "1"
        self.close()
        self.stepper = Stepper(p, record=record).initialize()
        self._failed = ""
        if self._omega_input_set:
            self.stepper.set_omega_command(self._omega_input)
        else:
            self._omega_input = float(p.design.omega)
        self._update_outputs()

    def do_step(self, current_time: float, step_size: float) -> bool:
        st = self.stepper
        if st is None:
            self.fail("fmi2DoStep before the model was initialized (fmi2ExitInitializationMode"
                      " did not succeed)")
            return False
        t = float(current_time) - self._t0
        if self._failed:
            self.fail(f"{self._failed}; it cannot continue from there: fmi2Reset the instance or"
                      " fmi2SetFMUstate to a state saved before")
            return False
        problem = st.step_problem(t, float(step_size))
        if problem:
            self.fail(f"step refused: {problem}; the model stays at t ="
                      f" {st.time + self._t0!r} s")
            return False
        if not st.do_step(t, float(step_size)):
            self._failed = (f"the model failed in the step from t = {current_time:.9g} s:"
                            f" {st.failure}")
            self.fail(f"{self._failed}; it cannot continue from there: fmi2Reset the instance or"
                      " fmi2SetFMUstate to a state saved before")
            return False
        return self._update_outputs()

    def _update_outputs(self) -> bool:
        out = self.stepper.outputs()
        bad = [n for n in self._out if isinstance(out[n], float) and not math.isfinite(out[n])]
        for name in self._out:
            v = out[name]
            self._out[name] = int(v) if name.endswith("_state") else float(v)
        if bad:
            self._failed = (f"the model's state became non-finite ({', '.join(bad)}) at t ="
                            f" {self.stepper.time + self._t0:.9g} s")
            self.fail(self._failed)
            return False
        return True

    def close(self) -> None:
        """End the solver thread and drop the Exudyn system (fmi2Terminate; idempotent)."""
        if self.stepper is not None:
            self.stepper.close()
            self.stepper = None

    def __del__(self):
        try:
            self.close()
        except Exception:  # noqa: BLE001 -- never raise from a finalizer
            pass

    # ----------------------------------------------------------------------------------------
    def get_state(self) -> dict[str, Any]:
        """fmi2GetFMUstate: parameters, input, failure and the stepper's exact state."""
        return {"values": dict(self._values), "omega": [self._omega_input, self._omega_input_set],
                "t0": self._t0, "failed": self._failed,
                "stepper": self.stepper.get_state() if self.stepper is not None else None}

    def set_state(self, state: dict[str, Any]) -> None:
        """fmi2SetFMUstate: back to a state of :meth:`get_state` (replays the journal)."""
        self._values.update(state["values"])
        omega, omega_set = state["omega"]
        self._omega_input, self._omega_input_set = float(omega), bool(omega_set)
        self._t0 = float(state["t0"])
        st = state["stepper"]
        if st is None:
            self.close()
            self._failed = str(state["failed"])
            return
        if self.stepper is None:
            p, found = self._params()
            if found:
                self.fail("cannot restore the state: " + "; ".join(found))
                self._refuse()
                return
            self.stepper = Stepper(p, record=False)
        self.stepper.set_state(st)
        self._failed = str(state["failed"])
        self._update_outputs()
