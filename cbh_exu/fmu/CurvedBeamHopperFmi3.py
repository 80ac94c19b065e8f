"""FMI 3.0 co-simulation slave of the curved-beam hopper (pythonfmu3 entry point).

Built by :mod:`cbh_exu.fmu.build` (``python -m cbh_exu task=fmu task.fmi=3``) as the FMI 2.0 FMU
is (the same resources: the ``cbh_exu`` package, ``requirements.txt``, ``defaults.json``), with
pythonfmu3. The model is the FMI 2.0 FMU's, :class:`cbh_exu.fmu.slave.SlaveModel`: this file
loads the FMU's own copy of the package (:mod:`cbh_exu.fmu.loader`), registers the model's
variables with pythonfmu3's and forwards the FMI calls. Its module name differs from the FMI 2.0
entry point's (``CurvedBeamHopper``), so a host can load both FMUs in one process; the model
identifier is the same (``CurvedBeamHopper``, the class name).

What pythonfmu3 0.3.4 does differently (fmu/README.md, "FMI 3.0")
-----------------------------------------------------------------
- Log messages reach the host without debug logging; fmi3DoStep returns the status of the
  step's :class:`~pythonfmu3.Fmi3StepResult` (a refused or failed step is fmi3Error). The other
  calls have no status of their own: a Python exception is fmi3Fatal, after which pythonfmu3
  releases the instance's Python objects twice at fmi3FreeInstance (a crash). So nothing here
  raises; a refused call logs its error (see :mod:`cbh_exu.fmu.slave`).
- fmi3EnterInitializationMode's startTime never reaches Python: the model takes the first
  fmi3DoStep's communication point as its start time.
- pythonfmu3 resets its static interpreter state from its library's ELF destructor, which at
  process exit runs after that state's own C++ destructor (the "corrupted double-linked list"
  abort that the FMI 2.0 FMU's status shim prevents for pythonfmu). In a Python host an exit
  handler resets it first (:func:`_reset_at_exit`).
"""

from __future__ import annotations

import atexit
import ctypes
import hashlib
import importlib.util
import os
import sys
from pathlib import Path
from typing import Any

from pythonfmu3 import (
    Boolean,
    Float64,
    Fmi3Causality,
    Fmi3Slave,
    Fmi3Status,
    Fmi3StepResult,
    Fmi3Variability,
    Int32,
    Int64,
    String,
)
from pythonfmu3.default_experiment import DefaultExperiment
from pythonfmu3.enums import Fmi3Initial
from pythonfmu3.logmsg import LogMsg

#: the model's variable types as pythonfmu3 classes (an Enumeration is an Int64 to pythonfmu3:
#: the build declares its type in modelDescription.xml)
_CLASSES = {"Real": Float64, "Integer": Int32, "Enumeration": Int64, "String": String,
            "Boolean": Boolean}
_EXIT_HANDLERS: set[str] = set()


def _loader(resources: Path):
    """cbh_exu/fmu/loader.py of these resources, executed once per process and content."""
    path = resources / "cbh_exu" / "fmu" / "loader.py"
    data = path.read_bytes()
    name = "_cbh_loader_" + hashlib.sha256(data).hexdigest()[:16]
    if name not in sys.modules:
        spec = importlib.util.spec_from_file_location(name, path)
        module = importlib.util.module_from_spec(spec)
        sys.modules[name] = module
        spec.loader.exec_module(module)
    return sys.modules[name]


def _reset_at_exit(resources: Path) -> None:
    """Register (once per library) an exit handler that resets pythonfmu3's interpreter state
    (``finalizePythonInterpreter``) while the process is still whole (module doc). Only in a
    Python host: elsewhere pythonfmu3 runs the interpreter itself and finalizes it from there."""
    if not sys.platform.startswith("linux"):
        return
    lib = resources.parent / "binaries" / "x86_64-linux" / "CurvedBeamHopper.so"
    try:
        is_python = os.path.realpath("/proc/self/exe") == os.path.realpath(sys.executable)
    except OSError:
        is_python = False
    key = os.path.realpath(lib)
    if not is_python or key in _EXIT_HANDLERS:
        return
    _EXIT_HANDLERS.add(key)

    def reset() -> None:
        import _ctypes

        try:  # only if it is still loaded
            handle = ctypes.CDLL(str(lib), mode=os.RTLD_NOLOAD | os.RTLD_NOW)
        except OSError:
            return
        try:
            handle.finalizePythonInterpreter()
        finally:
            _ctypes.dlclose(handle._handle)

    atexit.register(reset)


def _variable(v: Any):
    """A pythonfmu3 variable of a :class:`cbh_exu.fmu.slave.Variable`."""
    kw: dict[str, Any] = dict(
        causality=getattr(Fmi3Causality, v.causality),
        variability=getattr(Fmi3Variability, v.variability),
        start=v.start, description=v.description, getter=v.getter)
    if v.setter is not None:
        kw["setter"] = v.setter
    if v.exact:
        kw["initial"] = Fmi3Initial.exact
    return _CLASSES[v.type](v.name, **kw)


class CurvedBeamHopper(Fmi3Slave):
    """Curved-beam hopper (planar, Exudyn): input omega_command, outputs foot/head/rotor/contact."""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.author = "cbh_exu"
        self.description = ("Curved-beam hopper robot (Exudyn multibody model): commanded rotor"
                            " speed in, foot, head, rotor and ground-contact outputs")
        self.version = "0.1.0"
        res = (Path(os.path.realpath(self.resources)) if self.resources
               else Path(__file__).resolve().parent)
        self._sys_path_entry = str(self.resources) if self.resources else None
        module = _loader(res).load_package(res / "cbh_exu")
        queue = self.log_queue
        self._model = module.SlaveModel(
            res, name=str(self.instance_name), fmi="fmi3",
            log_error=lambda msg: queue.append(
                LogMsg(Fmi3Status.error, "logStatusError", msg, False)))
        m = self._model
        # FMI 3.0 wants its independent variable declared: the host's time [s]
        self.register_variable(Float64(
            "time", causality=Fmi3Causality.independent, variability=Fmi3Variability.continuous,
            description="simulation time [s]", getter=lambda: m.host_time), nested=False)
        for var in m.take_variables():
            self.register_variable(_variable(var), nested=False)
        start, stop, step = self._model.default_experiment
        self.default_experiment = DefaultExperiment(start_time=start, stop_time=stop,
                                                    step_size=step)
        self._first_step = True
        _reset_at_exit(res)

    def _leave_sys_path(self) -> None:
        """pythonfmu3 puts each instance's resources folder first on sys.path and leaves it
        there; nothing needs it after instantiation (the package is in memory)."""
        entry, self._sys_path_entry = self._sys_path_entry, None
        if entry is not None and entry in sys.path:
            sys.path.remove(entry)

    # every FMI call goes to the model; none of them raises ----------------------------------
    def enter_initialization_mode(self):
        self._leave_sys_path()

    def exit_initialization_mode(self):
        m = self._model
        m.guard("fmi3ExitInitializationMode", m.exit_initialization_mode)
        self._first_step = True

    def do_step(self, current_time: float, step_size: float):
        m = self._model
        if self._first_step and m.run is not None:  # the start time (module doc)
            m.guard("fmi3DoStep", lambda: m.setup_experiment(current_time))
        self._first_step = False
        ok = bool(m.guard("fmi3DoStep", lambda: m.do_step(current_time, step_size), False))
        return Fmi3StepResult(status=Fmi3Status.ok if ok else Fmi3Status.error)

    def terminate(self):
        m = self._model
        m.guard("fmi3Terminate", m.close)

    def get_float64(self, vrs):
        return self._model.guard("fmi3GetFloat64", lambda: Fmi3Slave.get_float64(self, vrs),
                                 [float("nan")] * len(vrs))

    def get_int32(self, vrs):
        return self._model.guard("fmi3GetInt32", lambda: Fmi3Slave.get_int32(self, vrs),
                                 [0] * len(vrs))

    def get_int64(self, vrs):
        return self._model.guard("fmi3GetInt64", lambda: Fmi3Slave.get_int64(self, vrs),
                                 [0] * len(vrs))

    def get_boolean(self, vrs):
        return self._model.guard("fmi3GetBoolean", lambda: Fmi3Slave.get_boolean(self, vrs),
                                 [False] * len(vrs))

    def get_string(self, vrs):
        return self._model.guard("fmi3GetString", lambda: Fmi3Slave.get_string(self, vrs),
                                 [""] * len(vrs))

    def set_float64(self, vrs, values):
        self._model.guard("fmi3SetFloat64", lambda: Fmi3Slave.set_float64(self, vrs, values))

    def set_int32(self, vrs, values):
        self._model.guard("fmi3SetInt32", lambda: Fmi3Slave.set_int32(self, vrs, values))

    def set_int64(self, vrs, values):
        self._model.guard("fmi3SetInt64", lambda: Fmi3Slave.set_int64(self, vrs, values))

    def set_boolean(self, vrs, values):
        self._model.guard("fmi3SetBoolean", lambda: Fmi3Slave.set_boolean(self, vrs, values))

    def set_string(self, vrs, values):
        self._model.guard("fmi3SetString", lambda: Fmi3Slave.set_string(self, vrs, values))

    def _get_fmu_state(self):
        m = self._model
        return m.guard("fmi3GetFMUState", lambda: {"model": m.get_state(),
                                                    "first_step": self._first_step}, {})

    def _set_fmu_state(self, state):
        m = self._model
        m.guard("fmi3SetFMUState", lambda: m.set_state(state["model"]))
        self._first_step = bool(state.get("first_step", False))
