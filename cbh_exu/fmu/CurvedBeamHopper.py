"""FMI 2.0 co-simulation slave of the curved-beam hopper (pythonfmu entry point).

Built by :mod:`cbh_exu.fmu.build` (``python -m cbh_exu task=fmu``), which ships this file, the
``cbh_exu`` package, ``requirements.txt`` and ``defaults.json`` (the parameters of the config the
FMU was built from) in the FMU's resources. The model is :class:`cbh_exu.fmu.slave.SlaveModel`,
shared with the FMI 3.0 entry point; this file loads the FMU's own copy of the package
(:mod:`cbh_exu.fmu.loader`: why, and how), registers the model's variables with pythonfmu's and
forwards the FMI calls. See fmu/README.md.

Memory: one class for all instances
-----------------------------------
pythonfmu 0.7's native wrapper executes this file's source once more for *every* instance
(``findClass``: it compiles the file and evaluates it with the module's globals and fresh locals,
to find the Fmi2Slave subclass among the locals), and keeps a reference to every class it finds
there (a list of each class's ``__mro__`` that it never releases): the classes defined by that
evaluation, with their functions, were never freed (memory grew with every instance,
bench/RESULTS.md). It also releases
one reference to the module's globals too many per evaluation (it decrefs the borrowed result of
``PyModule_GetDict``). So the evaluation (recognized by ``locals() is not globals()``) defines
nothing: it only binds the class of the first import to a local name for ``findClass`` to find,
and gives the globals back the reference that ``findClass`` takes away. The locals of the
evaluation are modules and that one class: what pythonfmu keeps of it per instance is one list of
four entries (tests/system/test_fmu_reliability.py bounds 500 instances).
"""

from __future__ import annotations

import ctypes
import hashlib
import importlib.util
import os
import sys

if locals() is not globals() and "CurvedBeamHopper" in globals():
    # pythonfmu's findClass evaluation (module doc): no new class, and the reference it drops
    ctypes.pythonapi.Py_IncRef(ctypes.py_object(globals()))
    CurvedBeamHopper = globals()["CurvedBeamHopper"]
else:
    from pathlib import Path
    from typing import Any

    from pythonfmu import Boolean, Fmi2Causality, Fmi2Slave, Fmi2Variability, Integer, Real, String
    from pythonfmu.default_experiment import DefaultExperiment
    from pythonfmu.enums import Fmi2Initial, Fmi2Status
    from pythonfmu.logmsg import LogMsg

    _CLASSES = {"Real": Real, "Integer": Integer, "Enumeration": Integer, "String": String,
                "Boolean": Boolean}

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

    def behind_status_shim(resources: Path) -> bool:
        """Whether the host loaded this FMU's status shim (binaries/linux64, fmu/README.md)."""
        if not sys.platform.startswith("linux"):
            return False
        import _ctypes

        lib = resources.parent / "binaries" / "linux64" / "CurvedBeamHopper.so"
        try:  # only if the host has loaded it: RTLD_NOLOAD
            handle = ctypes.CDLL(str(lib), mode=os.RTLD_NOLOAD | os.RTLD_NOW)
        except OSError:
            return False
        try:
            return hasattr(handle, "cbh_fmi2_status_shim_version")
        finally:  # give back the reference dlopen took, so that the host can unload the library
            _ctypes.dlclose(handle._handle)

    def _variable(v: Any):
        """A pythonfmu variable of a :class:`cbh_exu.fmu.slave.Variable` (an Enumeration is an
        Integer to pythonfmu; the build declares its type in modelDescription.xml)."""
        kw: dict[str, Any] = dict(
            causality=getattr(Fmi2Causality, v.causality),
            variability=getattr(Fmi2Variability, v.variability),
            start=v.start, description=v.description, getter=v.getter)
        if v.setter is not None:
            kw["setter"] = v.setter
        if v.exact:
            kw["initial"] = Fmi2Initial.exact
        return _CLASSES[v.type](v.name, **kw)

    class CurvedBeamHopper(Fmi2Slave):
        """Curved-beam hopper (planar, Exudyn): input omega_command, outputs foot/head/rotor/
        contact."""

        author = "cbh_exu"
        description = ("Curved-beam hopper robot (Exudyn multibody model): commanded rotor speed"
                       " in, foot, head, rotor and ground-contact outputs")
        version = "0.1.0"

        def __init__(self, **kwargs):
            super().__init__(**kwargs)
            # the status shim may pass the folder as /proc/self/fd/N (a path pythonfmu would
            # mangle, fmu/shim): the real path, for the binaries beside it
            res = (Path(os.path.realpath(self.resources)) if self.resources
                   else Path(__file__).resolve().parent)
            self._sys_path_entry = str(self.resources) if self.resources else None
            shim = behind_status_shim(res)
            queue = self.log_queue
            try:
                module = _loader(res).load_package(res / "cbh_exu")
            except ImportError as exc:
                if not shim:  # pythonfmu shows its messages only with debug logging on
                    print(f"CurvedBeamHopper: {exc}", file=sys.stderr)
                raise
            self._model = module.SlaveModel(
                res, name=str(self.instance_name), raise_refusals=not shim, echo=not shim,
                fmi="fmi2",
                log_error=lambda msg: queue.append(
                    LogMsg(Fmi2Status.error, "logStatusError", msg)))
            for var in self._model.take_variables():
                self.register_variable(_variable(var))
            start, stop, step = self._model.default_experiment
            self.default_experiment = DefaultExperiment(start_time=start, stop_time=stop,
                                                        step_size=step)

        def _leave_sys_path(self) -> None:
            """pythonfmu's wrapper puts each instance's resources folder first on sys.path and
            leaves it there: a host's later ``import cbh_exu`` would find this instance's
            temporary copy. Nothing needs it after instantiation (the package is in memory)."""
            entry, self._sys_path_entry = self._sys_path_entry, None
            if entry is not None and entry in sys.path:
                sys.path.remove(entry)

        # every FMI call goes to the model; behind the status shim none of them raises --------
        def setup_experiment(self, start_time, stop_time=None, tolerance=None):
            self._leave_sys_path()
            m = self._model
            return m.guard("fmi2SetupExperiment", lambda: m.setup_experiment(start_time))

        def enter_initialization_mode(self):
            self._leave_sys_path()

        def exit_initialization_mode(self):
            m = self._model
            m.guard("fmi2ExitInitializationMode", m.exit_initialization_mode)

        def do_step(self, current_time: float, step_size: float) -> bool:
            m = self._model
            return bool(m.guard("fmi2DoStep", lambda: m.do_step(current_time, step_size),
                                False))

        def terminate(self):
            m = self._model
            return m.guard("fmi2Terminate", m.close)

        def get_real(self, vrs):
            return self._model.guard("fmi2GetReal", lambda: Fmi2Slave.get_real(self, vrs),
                                     [float("nan")] * len(vrs))

        def get_integer(self, vrs):
            return self._model.guard("fmi2GetInteger",
                                     lambda: Fmi2Slave.get_integer(self, vrs), [0] * len(vrs))

        def get_boolean(self, vrs):
            return self._model.guard("fmi2GetBoolean",
                                     lambda: Fmi2Slave.get_boolean(self, vrs),
                                     [False] * len(vrs))

        def get_string(self, vrs):
            return self._model.guard("fmi2GetString", lambda: Fmi2Slave.get_string(self, vrs),
                                     [""] * len(vrs))

        def set_real(self, vrs, values):
            return self._model.guard("fmi2SetReal",
                                     lambda: Fmi2Slave.set_real(self, vrs, values))

        def set_integer(self, vrs, values):
            return self._model.guard("fmi2SetInteger",
                                     lambda: Fmi2Slave.set_integer(self, vrs, values))

        def set_boolean(self, vrs, values):
            return self._model.guard("fmi2SetBoolean",
                                     lambda: Fmi2Slave.set_boolean(self, vrs, values))

        def set_string(self, vrs, values):
            return self._model.guard("fmi2SetString",
                                     lambda: Fmi2Slave.set_string(self, vrs, values))

        def _get_fmu_state(self):
            m = self._model
            return m.guard("fmi2GetFMUstate", m.get_state, {})

        def _set_fmu_state(self, state):
            m = self._model
            return m.guard("fmi2SetFMUstate", lambda: m.set_state(state))
