"""The CurvedBeamHopper FMU's model: one core behind the FMI 2.0 and the FMI 3.0 front ends.

The FMU's entry points (``fmu/CurvedBeamHopper.py`` for FMI 2.0 with pythonfmu,
``fmu/fmi3/CurvedBeamHopperFmi3.py`` for FMI 3.0 with pythonfmu3) are thin: they load the FMU's own
copy of this package from the instance's resources, register the :class:`Variable` list of a
:class:`SlaveModel` with their library's variable classes and hand every FMI call to it. The model
knows no FMI library: it describes its variables, answers the calls and reports a failed call
through the ``log_error`` callback of its front end.

Status protocol
---------------
A failed call logs its reason (:meth:`SlaveModel.fail`, one line) and returns normally; the
instance stays usable where that makes sense (a refused step or input changes nothing) and says
why not where it does not (after a solver failure: fmi*Reset or fmi*SetFMUstate). The front ends
turn that into statuses:

- FMI 2.0 behind the linux64 status shim (``fmu/shim/fmi2_status_shim.c``): the logged error
  makes the call's status fmi2Error.
- FMI 2.0 without the shim (win64, a build without a C compiler): pythonfmu 0.7 can only return
  fmi2OK, fmi2Discard (a failed step) or fmi2Fatal (a Python exception): ``raise_refusals`` makes
  a refused parameter or input raise (fmi2Fatal), and the message also goes to stderr (pythonfmu
  drops log messages unless debug logging is on).
- FMI 3.0 (pythonfmu3 0.3.4): fmi3DoStep returns the step's status (fmi3Error); the other calls
  have no status of their own in pythonfmu3 (an exception would be fmi3Fatal, after which
  pythonfmu3 releases the instance's Python objects twice at fmi3FreeInstance), so they log the
  error and return: an instance whose initialization was refused refuses every step, naming why.

Bounds of one fmi*DoStep: :data:`MAX_STEP_SOLVER_STEPS` solver steps (fmu/README.md).
"""

from __future__ import annotations

import json
import logging
import math
from collections.abc import Callable
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any

from ..checks import problems
from ..params import HopperParams
from ..simulation.stepper import Stepper, n_contact_points, output_names
from .build import (
    GROUPS,
    OPTIONAL_FLOATS,
    OUTPUT_UNITS,
    PARAMETER_INFO,
    STRUCTURAL,
    default_step_size,
    enumeration_items,
)
from .checkpoint import CheckpointedRun

log = logging.getLogger(__name__)

#: solver steps (of sim.dt) one communication step may take at most: a larger step is refused
#: (fmi2Error/fmi3Error, nothing changed) instead of running for hours without a way to stop it
#: (doStep(0, 1e9) was 1e12 steps). 100 s simulated at the default sim.dt = 1 ms; the wall time
#: of such a step is in bench/RESULTS.md (section "FMU reliability and FMI 3.0").
MAX_STEP_SOLVER_STEPS = 100_000

_INITIAL_CACHE: dict[str, dict[str, float]] = {}


def _initial_outputs(p: HopperParams) -> dict[str, float]:
    """The outputs at t = 0 of a parameter set (the outputs' start values), cached."""
    key = json.dumps(p.to_dict(), sort_keys=True)
    if key not in _INITIAL_CACHE:
        st = Stepper(p, record=False).initialize()
        _INITIAL_CACHE[key] = st.outputs()
        st.close()
    return _INITIAL_CACHE[key]


def solver_steps(h: float, dt: float) -> int:
    """Solver steps of a communication step ``h`` [s] at ``sim.dt`` = ``dt`` [s]: h/dt for a
    multiple of dt, else ceil(h/dt) (the stepper's equal sub-steps)."""
    k = h / dt
    if round(k) >= 1 and abs(k - round(k)) <= 1e-6 * max(1.0, k):  # as Stepper decides
        return int(round(k))
    return max(1, math.ceil(k))


class CallFailedError(RuntimeError):
    """An FMI call failed (raised only when the front end asks for it: FMI 2.0 without the
    status shim, where pythonfmu makes it fmi2Fatal)."""


@dataclass
class Variable:
    """One FMU variable as the model sees it; the front end makes it its library's variable.

    ``type``: ``Real``, ``Integer``, ``Enumeration`` (accessed as an integer: the item's value)
    or ``String`` (FMI 2.0's names; FMI 3.0: Float64, Int32, Enumeration, String).
    ``causality``: parameter, input or output; ``variability``: fixed, continuous or discrete.
    Units, bounds and the enumerations' items are the build's (:mod:`cbh_exu.fmu.build`).
    """

    name: str
    type: str
    causality: str
    variability: str
    start: Any
    description: str
    getter: Callable[[], Any]
    setter: Callable[[Any], None] | None = None
    exact: bool = False  # initial="exact" (the outputs: their start values are the t = 0 state)


class SlaveModel:
    """Everything the CurvedBeamHopper slave does, for one FMU instance (module doc).

    ``resources``: the FMU's resources folder (``defaults.json``: the parameters' start values);
    ``log_error(msg)``: report a failed call to the host through the front end's logger;
    ``raise_refusals``: raise :class:`CallFailedError` after a refused parameter or input (FMI 2.0
    without the shim); ``echo``: also log failures to Python's logging (stderr) because the front
    end's messages may never reach the host; ``fmi``: "fmi2" or "fmi3", for the messages.

    The model keeps no reference to the front end's slave object nor to its variables (the slave
    refers to the model, :meth:`take_variables`): when the library drops the instance (reset,
    free) both go at once and the model's solver thread ends (:meth:`close`), with no garbage
    cycle left for a later collection.
    """

    def __init__(self, resources: Path | None, *, log_error: Callable[[str], None],
                 name: str = "", raise_refusals: bool = False, echo: bool = False,
                 fmi: str = "fmi2"):
        self._log_error = log_error
        self._last_failure = ""
        self._name = name
        self.raise_refusals = raise_refusals
        self.echo = echo
        self.fmi = fmi
        path = resources / "defaults.json" if resources is not None else None
        if path is not None and path.is_file():
            data = json.loads(path.read_text())
        else:
            data = HopperParams().to_dict()
        self._base = HopperParams.from_dict(data)
        self._values: dict[str, object] = {}
        self._kinds: dict[str, type] = {}
        self._items: dict[str, dict[int, object]] = {}  # enumeration: item value -> choice
        self._item_names: dict[str, str] = {}  # enumeration: "1 ellipse, 2 circle, ..."
        variables: list[Variable] = []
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
                variables.append(self._parameter(key, value))
        self._n_points = n_contact_points(self._base)
        self._omega_input = float(self._base.design.omega)
        self._omega_input_set = False
        variables.append(Variable(
            "omega_command", "Real", "input", "continuous", self._omega_input,
            "commanded rotor speed omega_des [rad/s], signed: in the sense of head.direction"
            " (a negative command turns the rotor the other way and rotor_speed follows it,"
            " 0 stops it); until set, design.omega",
            getter=lambda: self._omega_input, setter=self._set_omega))
        self._out: dict[str, float] = {}
        names = output_names(self._base)
        spatial = self._base.robot.kind == "spatial"
        initial = _initial_outputs(self._base)  # the outputs at t = 0 of the built defaults
        for name in names:
            self._out[name] = int(initial[name]) if name.endswith("_state") else initial[name]
            _, desc = OUTPUT_UNITS[name.split("_", 1)[1] if name.startswith("contact") else name]
            if name.startswith("contact") and spatial:
                desc = (f"foot corner {name[7]} (0 back left, 1 back right, 2 front left,"
                        f" 3 front right): {desc}")
            elif name.startswith("contact"):
                desc = f"contact point {name[7]} (0 = back): {desc}"
            integer = name.endswith("_state")
            variables.append(Variable(
                name, "Integer" if integer else "Real", "output",
                "discrete" if integer else "continuous", self._out[name], desc,
                getter=lambda n=name: self._out[n], exact=True))
        # handed over once (take_variables): the front end's variables hold the getters, which
        # refer to the model; the model holding them too would be a cycle, and a cycle would keep
        # a freed instance's solver thread alive until the next garbage collection
        self._variables: list[Variable] | None = variables
        s = self._base.sim
        #: (start [s], stop [s], step [s]) of the DefaultExperiment
        self.default_experiment = (0.0, float(s.t_end), default_step_size(s.dt))
        self.run: CheckpointedRun | None = None
        self._t0 = 0.0  # [s] the host's start time: model time = host time - _t0
        self._failed = ""  # why the model cannot go on (a solver failure); "" while it can
        self._not_initialized = ""  # why the last initialization was refused

    def take_variables(self) -> list[Variable]:
        """The FMU's variables, in value-reference order (once: the front end keeps them)."""
        variables, self._variables = self._variables, None
        if variables is None:
            raise RuntimeError("the variables were handed over already")
        return variables

    # ----------------------------------------------------------------------------------------
    def _parameter(self, key: str, value: object) -> Variable:
        unit, desc = PARAMETER_INFO[key]
        if key in STRUCTURAL:
            desc += " (structural: fixed when the FMU was built)"
        description = f"{desc} [{unit}]" if unit else desc
        items = enumeration_items(key, value)
        if items is not None:
            self._kinds[key] = type(value)
            self._items[key] = {v: choice for choice, v, _ in items}
            self._item_names[key] = ", ".join(f"{v} {name}" for _, v, name in items)
            start = next(v for choice, v, _ in items if choice == value)
            return Variable(key, "Enumeration", "parameter", "fixed", start, description,
                            getter=lambda: self._item_value(key),
                            setter=lambda v: self._set_parameter(key, v))
        if isinstance(value, (bool, str)):
            self._kinds[key] = str
            kind, start = "String", str(value)
        elif isinstance(value, int):
            self._kinds[key] = int
            kind, start = "Integer", int(value)
        else:
            self._kinds[key] = float
            kind, start = "Real", float(value)
        return Variable(key, kind, "parameter", "fixed", start, description,
                        getter=lambda: self._values[key],
                        setter=lambda v: self._set_parameter(key, v))

    def _item_value(self, key: str) -> int:
        value = self._values[key]
        return next(v for v, choice in self._items[key].items() if choice == value)

    def _set_parameter(self, key: str, value: object) -> None:
        if key in self._items:
            items = self._items[key]
            if isinstance(value, bool) or not isinstance(value, (int, float)) \
                    or int(value) != value or int(value) not in items:
                self.fail(f"{key} must be one of its enumeration's items"
                          f" ({self._item_names[key]}); got {value!r}, the value"
                          f" {self._values[key]!r} is kept")
                self._refuse()
                return
            value = items[int(value)]
        else:
            value = self._kinds[key](value)
        if self.run is not None:
            if value != self._values[key]:
                self.fail(f"parameter {key} is fixed once the model is initialized (set it"
                          f" before {self.fmi}ExitInitializationMode, or {self.fmi}Reset first);"
                          f" the value {self._values[key]!r} is kept")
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
        if self.run is not None:
            self.run.set_omega_command(w)

    def _params(self) -> tuple[HopperParams | None, list[str]]:
        data = self._base.to_dict()
        for key, value in self._values.items():
            group, name = key.split(".")
            if key in OPTIONAL_FLOATS:
                value = None if float(value) == 0.0 else float(value)
            data[group][name] = value
        found = []
        built = self._base.robot.kind
        if self._values["robot.kind"] != built:
            found.append(f"robot.kind is structural: this FMU was built for the {built} robot"
                         f" (its outputs); rebuild it with robot.kind={self._values['robot.kind']}")
        elif built != "spatial" and int(self._values["contact.points"]) != self._n_points:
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
        """Report a failed call (one line) through the front end's logger."""
        self._last_failure = msg
        self._log_error(msg)
        if self.echo:
            log.error("[%s] %s", self._name, msg)

    def _refuse(self) -> None:
        """End a refused call: only with ``raise_refusals`` an exception stops the host."""
        if self.raise_refusals:
            raise CallFailedError(self._last_failure)

    def guard(self, what: str, call: Callable[[], Any], default: Any = None) -> Any:
        """Run one FMI call; an unexpected exception becomes an error message (unless
        ``raise_refusals``) so that it never reaches the library as a fatal error."""
        try:
            return call()
        except CallFailedError:
            raise
        except Exception as exc:  # noqa: BLE001 -- every failure is reported to the host
            if self.raise_refusals:
                raise
            msg = str(exc).strip().splitlines()
            self.fail(f"{what} failed: {type(exc).__name__}: {msg[-1] if msg else exc!r}")
            return default

    @property
    def host_time(self) -> float:
        """[s] the host's time of the model's state (start time + model time)."""
        return self._t0 + (self.run.time if self.run is not None else 0.0)

    # ----------------------------------------------------------------------------------------
    def setup_experiment(self, start_time: float) -> None:
        if not math.isfinite(float(start_time)):
            self.fail(f"the start time must be a finite number [s] (got {start_time!r})")
            self._refuse()
            return
        self._t0 = float(start_time)

    def exit_initialization_mode(self) -> bool:
        """Build the model from the parameters set; False (after the messages) when refused."""
        p, found = self._params()
        if found:
            for msg in found:
                self.fail(f"invalid parameter: {msg}")
            self._not_initialized = "; ".join(found)
            self._refuse()
            return False
        self.close()
        self.run = CheckpointedRun(p)
        self._failed = ""
        self._not_initialized = ""
        if self._omega_input_set:
            self.run.set_omega_command(self._omega_input)
        else:
            self._omega_input = float(p.design.omega)
        return self._update_outputs()

    def do_step(self, current_time: float, step_size: float) -> bool:
        """One communication step; False (after the message) when it was refused or failed."""
        run = self.run
        h = float(step_size)
        if run is None:
            why = (f": invalid parameter: {self._not_initialized}" if self._not_initialized
                   else f" ({self.fmi}ExitInitializationMode did not succeed)")
            self.fail(f"{self.fmi}DoStep before the model was initialized{why}")
            return False
        t = float(current_time) - self._t0
        if self._failed:
            self.fail(f"{self._failed}; it cannot continue from there: {self.fmi}Reset the"
                      f" instance or {self.fmi}SetFMUstate to a state saved before")
            return False
        problem = run.step_problem(t, h)
        if not problem and h > 0 and solver_steps(h, run.dt) > MAX_STEP_SOLVER_STEPS:
            n = solver_steps(h, run.dt)
            problem = (f"h = {h:.6g} s is {n:.6g} solver steps of sim.dt = {run.dt:g} s, more"
                       f" than the {MAX_STEP_SOLVER_STEPS} one communication step may take;"
                       f" use steps of at most {MAX_STEP_SOLVER_STEPS * run.dt:g} s")
        if problem:
            self.fail(f"step refused: {problem}; the model stays at t ="
                      f" {run.time + self._t0!r} s")
            return False
        if not run.do_step(t, h):
            self._failed = (f"the model failed in the step from t = {current_time:.9g} s:"
                            f" {run.failure}")
            self.fail(f"{self._failed}; it cannot continue from there: {self.fmi}Reset the"
                      f" instance or {self.fmi}SetFMUstate to a state saved before")
            return False
        return self._update_outputs()

    def _update_outputs(self) -> bool:
        out = self.run.outputs()
        bad = [n for n in self._out if isinstance(out[n], float) and not math.isfinite(out[n])]
        for name in self._out:
            v = out[name]
            self._out[name] = int(v) if name.endswith("_state") else float(v)
        if bad:
            self._failed = (f"the model's state became non-finite ({', '.join(bad)}) at t ="
                            f" {self.run.time + self._t0:.9g} s")
            self.fail(self._failed)
            return False
        return True

    def close(self) -> None:
        """End the solver thread and drop the Exudyn system (terminate; idempotent)."""
        if self.run is not None:
            self.run.close()
            self.run = None

    def __del__(self):
        try:
            self.close()
        except Exception:  # noqa: BLE001 -- never raise from a finalizer
            pass

    # ----------------------------------------------------------------------------------------
    def get_state(self) -> dict[str, Any]:
        """fmi*GetFMUstate: parameters, input, failure and the run's exact state (its last
        checkpoint and the journal since it: bounded, :mod:`cbh_exu.fmu.checkpoint`)."""
        return {"values": dict(self._values), "omega": [self._omega_input, self._omega_input_set],
                "t0": self._t0, "failed": self._failed,
                "run": self.run.get_state() if self.run is not None else None}

    def set_state(self, state: dict[str, Any]) -> None:
        """fmi*SetFMUstate: back to a state of :meth:`get_state`."""
        self._values.update(state["values"])
        omega, omega_set = state["omega"]
        self._omega_input, self._omega_input_set = float(omega), bool(omega_set)
        self._t0 = float(state["t0"])
        run = state["run"]
        if run is None:
            self.close()
            self._failed = str(state["failed"])
            return
        if self.run is None:
            p, found = self._params()
            if found:
                self.fail("cannot restore the state: " + "; ".join(found))
                self._refuse()
                return
            self.run = CheckpointedRun(p)
        self.run.set_state(run)
        self._failed = str(state["failed"])
        self._update_outputs()
