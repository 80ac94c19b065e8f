"""FMI 2.0 co-simulation slave of the curved-beam hopper (pythonfmu entry point).

Built by :mod:`cbh_exu.fmu.build` (``python -m cbh_exu task=fmu``), which ships this file, the
``cbh_exu`` package, ``requirements.txt`` and ``defaults.json`` (the parameters of the config the
FMU was built from) in the FMU's resources. The model itself is
:class:`cbh_exu.fmu.slave.SlaveModel`; this file only loads it and forwards the FMI calls. See
fmu/README.md.

Why the package is loaded this way
----------------------------------
pythonfmu imports this file once per process (as the module ``CurvedBeamHopper``) and then
creates every instance from that class, whatever FMU file and resources folder the instance
came from; hosts extract each FMU into a temporary folder that they delete when the instance is
freed. A package imported as ``cbh_exu`` from the first instance's folder would be reused by
every later instance and would fail as soon as a submodule is imported lazily after that folder
is gone (``ModuleNotFoundError: cbh_exu.beams.ancf``). So each instance loads the ``cbh_exu`` of
its *own* resources: all of its source files are read into memory and imported under a private
name derived from their content (``_cbh_fmu_<hash>``). Instances of the same FMU share one copy;
FMUs built from different code each run their own; no file is read after instantiation; a
``cbh_exu`` the host may have imported itself is never touched.
"""

from __future__ import annotations

import ctypes
import hashlib
import importlib.abc
import importlib.util
import os
import sys
from pathlib import Path
from typing import Any

from pythonfmu import Fmi2Slave

_PREFIX = "_cbh_fmu_"


class _InMemoryPackage(importlib.abc.MetaPathFinder, importlib.abc.Loader):
    """Imports a package's modules from sources read once into memory, under a private name."""

    def __init__(self, name: str, sources: dict[str, tuple[bytes, str, bool]]):
        self.name = name
        self.sources = sources  # module name -> (source, file name, is package)

    def find_spec(self, fullname: str, path: Any = None, target: Any = None):
        entry = self.sources.get(fullname)
        if entry is None:
            return None
        return importlib.util.spec_from_loader(fullname, self, origin=entry[1],
                                               is_package=entry[2])

    def create_module(self, spec):
        return None

    def exec_module(self, module) -> None:
        source, filename, _ = self.sources[module.__name__]
        module.__file__ = filename
        exec(compile(source, filename, "exec", dont_inherit=True), module.__dict__)  # noqa: S102


def load_package(root: Path):
    """The package in folder ``root`` (the FMU's ``resources/cbh_exu``), imported from memory
    under the name ``_cbh_fmu_<sha256 of its sources>`` (once per content and process)."""
    files = sorted(p for p in root.rglob("*.py") if "__pycache__" not in p.parts)
    if not files:
        raise ImportError(f"no Python package in {root}")
    digest = hashlib.sha256()
    raw = []
    for path in files:
        rel = path.relative_to(root).as_posix()
        data = path.read_bytes()
        digest.update(rel.encode() + b"\0" + data + b"\0")
        raw.append((rel, data, str(path)))
    name = _PREFIX + digest.hexdigest()[:16]
    if name not in sys.modules:
        sources = {}
        for rel, data, filename in raw:
            parts = rel[:-3].split("/")
            is_pkg = parts[-1] == "__init__"
            if is_pkg:
                parts = parts[:-1]
            sources[".".join([name, *parts])] = (data, filename, is_pkg)
        sys.meta_path.append(_InMemoryPackage(name, sources))
        importlib.import_module(name)
    return importlib.import_module(name + ".fmu.slave")


def behind_status_shim(resources: Path) -> bool:
    """Whether the host loaded this FMU's status shim (binaries/linux64, see fmu/README.md)."""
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


class CurvedBeamHopper(Fmi2Slave):
    """Curved-beam hopper (planar, Exudyn): input omega_command, outputs foot/head/rotor/contact."""

    author = "cbh_exu"
    description = ("Curved-beam hopper robot (Exudyn multibody model): commanded rotor speed in,"
                   " foot, head, rotor and ground-contact outputs")
    version = "0.1.0"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        res = Path(self.resources) if self.resources else Path(__file__).resolve().parent
        self._sys_path_entry = str(res)
        module = load_package(res / "cbh_exu")
        self._model = module.SlaveModel(self, shim=behind_status_shim(res))

    def _leave_sys_path(self) -> None:
        """pythonfmu's wrapper puts each instance's resources folder first on sys.path and leaves
        it there: a host's later ``import cbh_exu`` would find this instance's temporary copy.
        Nothing needs the entry after instantiation (the package is in memory): remove it."""
        entry, self._sys_path_entry = self._sys_path_entry, None
        if entry is not None and entry in sys.path:
            sys.path.remove(entry)

    # every FMI call goes to the model; behind the status shim none of them raises ------------
    def setup_experiment(self, start_time, stop_time=None, tolerance=None):
        self._leave_sys_path()
        m = self._model
        return m.guard("fmi2SetupExperiment",
                       lambda: m.setup_experiment(start_time, stop_time, tolerance))

    def enter_initialization_mode(self):
        self._leave_sys_path()

    def exit_initialization_mode(self):
        m = self._model
        return m.guard("fmi2ExitInitializationMode", m.exit_initialization_mode)

    def do_step(self, current_time: float, step_size: float) -> bool:
        m = self._model
        return bool(m.guard("fmi2DoStep", lambda: m.do_step(current_time, step_size), False))

    def terminate(self):
        m = self._model
        return m.guard("fmi2Terminate", m.close)

    def get_real(self, vrs):
        return self._model.guard("fmi2GetReal", lambda: Fmi2Slave.get_real(self, vrs),
                                 [float("nan")] * len(vrs))

    def get_integer(self, vrs):
        return self._model.guard("fmi2GetInteger", lambda: Fmi2Slave.get_integer(self, vrs),
                                 [0] * len(vrs))

    def get_boolean(self, vrs):
        return self._model.guard("fmi2GetBoolean", lambda: Fmi2Slave.get_boolean(self, vrs),
                                 [False] * len(vrs))

    def get_string(self, vrs):
        return self._model.guard("fmi2GetString", lambda: Fmi2Slave.get_string(self, vrs),
                                 [""] * len(vrs))

    def set_real(self, vrs, values):
        return self._model.guard("fmi2SetReal", lambda: Fmi2Slave.set_real(self, vrs, values))

    def set_integer(self, vrs, values):
        return self._model.guard("fmi2SetInteger",
                                 lambda: Fmi2Slave.set_integer(self, vrs, values))

    def set_boolean(self, vrs, values):
        return self._model.guard("fmi2SetBoolean",
                                 lambda: Fmi2Slave.set_boolean(self, vrs, values))

    def set_string(self, vrs, values):
        return self._model.guard("fmi2SetString", lambda: Fmi2Slave.set_string(self, vrs, values))

    def _get_fmu_state(self):
        m = self._model
        return m.guard("fmi2GetFMUstate", m.get_state, {})

    def _set_fmu_state(self, state):
        m = self._model
        return m.guard("fmi2SetFMUstate", lambda: m.set_state(state))
