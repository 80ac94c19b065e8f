"""Build ``CurvedBeamHopper.fmu`` (FMI 2.0 co-simulation, pythonfmu) from a parameter set.

``python -m cbh_exu task=fmu`` runs :func:`run_from_config`: it writes the FMU into the run's output
directory (``task.dest`` overrides it). :func:`build_fmu` is the Python API:

- the slave ``cbh_exu/fmu/CurvedBeamHopper.py``, the ``cbh_exu`` package, ``requirements.txt`` (for
  ``pythonfmu deploy -f CurvedBeamHopper.fmu``) and ``defaults.json`` (the parameters the FMU was
  built from: the parameters' start values) go into the FMU's resources;
- pythonfmu writes no units and no bounds: the ``modelDescription.xml`` inside the zip is
  post-processed to add ``UnitDefinitions``, each Real variable's ``unit`` (:data:`PARAMETER_INFO`,
  :data:`OUTPUT_UNITS`) and ``min``/``max`` (:data:`PARAMETER_BOUNDS`: the bounds that
  :func:`cbh_exu.params.problems` enforces; tests/test_fmu_hosts.py checks them against it);
- on Linux the status shim ``cbh_exu/fmu/shim/fmi2_status_shim.c`` is compiled (``cc``) and becomes
  ``binaries/linux64/CurvedBeamHopper.so`` in front of pythonfmu's wrapper, which moves to
  ``binaries/linux64/libpythonfmu-export.so``: it turns the slave's logged errors into fmi2Error
  (pythonfmu alone can only return fmi2Discard or fmi2Fatal; see :mod:`cbh_exu.fmu.slave`).

The tables below name every FMU parameter: each scalar field of the groups design, foot, head,
contact, beam and sim (``design.points`` is not scalar and stays at the built value).
"""

from __future__ import annotations

import json
import logging
import os
import shutil
import subprocess
import sys
import tempfile
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path
from typing import Any

from ..console import say
from ..params import GROUP_CLASSES
from ..recording import SIGNALS
from . import SOURCES

#: the parameter groups, in HopperParams' order (the FMU's variable order)
GROUPS = tuple(GROUP_CLASSES)
assert GROUPS == ("design", "foot", "head", "contact", "beam", "sim", "start")  # value references

#: parameters that may be None in cbh_exu.params: 0 in the FMU means None
OPTIONAL_FLOATS = ("design.youngs_modulus", "design.density", "design.yield_strength")
#: parameters that fix the FMU's interface (number of outputs)
STRUCTURAL = ("contact.points",)

#: what the FMU adds to a parameter's description (its own reading of it)
FMU_NOTES: dict[str, str] = {
    "design.yield_strength": "unused by the FMU",
    "sim.t_end": "nominal end time: sets the solver's step count; the run may go on",
    "sim.dt": "a communication step that is not a multiple of it is integrated in equal"
              " sub-steps of at most sim.dt",
    "sim.speed_window": "unused by the FMU",
    "sim.record_every": "unused by the FMU",
}


def _parameter_info() -> dict[str, tuple[str, str]]:
    """``group.field`` → (FMI unit, description) of every scalar parameter, from its facts."""
    from ..beams.registry import beam_kinds_text
    from ..params import fmi_unit, parameter_facts

    out: dict[str, tuple[str, str]] = {}
    for key, (f, fact) in parameter_facts().items():
        if isinstance(f.default, tuple) or key.split(".")[0] not in GROUPS:
            continue  # design.points is not scalar: it stays as built
        desc = f"{fact.doc} ({fact.symbol})" if fact.symbol else fact.doc
        if key == "beam.kind":  # the kinds are the registry's (as in --help)
            desc = f"{desc}: {beam_kinds_text()}"
        if key in OPTIONAL_FLOATS:
            desc = desc.replace("null = ", "0 = ")
        if key in FMU_NOTES:
            desc = f"{desc}; {FMU_NOTES[key]}"
        out[key] = (fmi_unit(fact.unit), desc)
    return out


def _parameter_bounds() -> tuple[dict[str, tuple[float | None, float | None]], frozenset[str]]:
    """The facts' bounds of the FMU's parameters, and the parameters whose minimum is excluded."""
    from ..params import parameter_facts

    bounds, strict = {}, set()
    for key, (_, fact) in parameter_facts().items():
        if key not in PARAMETER_INFO or (fact.lower is None and fact.upper is None):
            continue
        bounds[key] = (fact.lower, fact.upper)
        if fact.above:
            strict.add(key)
    return bounds, frozenset(strict)


#: ``group.field`` → (FMI unit, description); "" for dimensionless/strings. Every scalar
#: parameter, from the facts of :mod:`cbh_exu.params` (unit, doc, report symbol) and FMU_NOTES.
PARAMETER_INFO: dict[str, tuple[str, str]] = _parameter_info()

#: ``group.field`` → (min, max) for FMI's ``min``/``max`` (None: unbounded): the facts' bounds,
#: the ones :func:`cbh_exu.params.problems` enforces. FMI bounds are inclusive; where the
#: validation demands > 0 (:data:`STRICT_MIN`, the facts' ``above``), min is 0 and 0 itself is
#: refused at initialization (the description says "> 0"); contact.k_z and sim.gravity_g are
#: refused at 0 by the physical check (a contact that cannot carry the robot, no gravity).
PARAMETER_BOUNDS, STRICT_MIN = _parameter_bounds()

#: output name (without the ``contact{j}_`` prefix) → (unit, description)
#: (from the signal table :data:`cbh_exu.recording.SIGNALS`; the contact outputs'
#: short names fn/ft/state are the trajectory's contact_fz/fx/state)
OUTPUT_UNITS: dict[str, tuple[str, str]] = {
    name: SIGNALS[signal] for name, signal in {
        "foot_x": "foot_x", "foot_z": "foot_z", "foot_pitch": "foot_pitch", "head_x": "head_x",
        "head_z": "head_z", "rotor_angle": "rotor_angle", "rotor_speed": "rotor_speed",
        "forward_speed": "forward_speed", "fn": "contact_fz", "ft": "contact_fx",
        "state": "contact_state"}.items()}

#: unit name → exponents of SI base units for <BaseUnit>
UNIT_DEFINITIONS: dict[str, dict[str, int]] = {
    "m": {"m": 1}, "s": {"s": 1}, "kg": {"kg": 1}, "rad": {"rad": 1},
    "rad/s": {"rad": 1, "s": -1}, "m/s": {"m": 1, "s": -1}, "m/s2": {"m": 1, "s": -2},
    "N": {"kg": 1, "m": 1, "s": -2}, "N/m": {"kg": 1, "s": -2}, "N.s/m": {"kg": 1, "s": -1},
    "N.m.s/rad": {"kg": 1, "m": 2, "s": -1, "rad": -1}, "Pa": {"kg": 1, "m": -1, "s": -2},
    "kg/m3": {"kg": 1, "m": -3},
}

#: the cbh_exu package: the FMU carries a copy of it in its resources
PACKAGE = Path(__file__).resolve().parent.parent
#: the FMU's sources are package data (cbh_exu/fmu/; the repository's fmu/ links there)
SLAVE = SOURCES / "CurvedBeamHopper.py"
REQUIREMENTS = SOURCES / "requirements.txt"
SHIM_SOURCE = SOURCES / "shim" / "fmi2_status_shim.c"
FMU_NAME = "CurvedBeamHopper.fmu"
#: the FMU's linux64 binary (the shim when there is one) and pythonfmu's wrapper behind it
LINUX_BINARY = "binaries/linux64/CurvedBeamHopper.so"
LINUX_INNER = "binaries/linux64/libpythonfmu-export.so"

log = logging.getLogger(__name__)


def default_step_size(dt: float) -> float:
    """DefaultExperiment stepSize [s]: the multiple of ``dt`` nearest to 10 ms, at least ``dt``
    (100 output samples per simulated second at the default sim.dt = 1 ms)."""
    k = max(1, round(0.01 / dt))
    return float(f"{k * dt:.12g}")


def variable_units() -> dict[str, str]:
    """FMU variable name → unit, for every Real variable that has one."""
    from ..stepper import OUTPUT_NAMES

    units = {k: u for k, (u, _) in PARAMETER_INFO.items() if u}
    units["omega_command"] = "rad/s"
    for name in OUTPUT_NAMES:
        if OUTPUT_UNITS[name][0]:
            units[name] = OUTPUT_UNITS[name][0]
    for j in range(4):
        units[f"contact{j}_fn"] = "N"
        units[f"contact{j}_ft"] = "N"
    return units


def add_units(model_description: bytes) -> bytes:
    """modelDescription.xml with ``UnitDefinitions`` and the Real variables' ``unit``."""
    root = ET.fromstring(model_description)
    units = variable_units()
    used: set[str] = set()
    for sv in root.iter("ScalarVariable"):
        unit = units.get(sv.get("name", ""))
        real = sv.find("Real")
        if unit and real is not None:
            real.set("unit", unit)
            used.add(unit)
    old = root.find("UnitDefinitions")
    if old is not None:
        root.remove(old)
    ud = ET.Element("UnitDefinitions")
    for name in sorted(used):
        u = ET.SubElement(ud, "Unit", name=name)
        ET.SubElement(u, "BaseUnit", {k: str(v) for k, v in UNIT_DEFINITIONS[name].items()})
    # schema order: ModelExchange?, CoSimulation?, UnitDefinitions?, ... ModelVariables
    children = list(root)
    pos = next((i + 1 for i, c in enumerate(children) if c.tag == "CoSimulation"), 0)
    root.insert(pos, ud)
    ET.indent(root)
    return ET.tostring(root, encoding="UTF-8", xml_declaration=True)


def _bound_text(value: float, integer: bool) -> str:
    return str(int(value)) if integer else repr(float(value))


def add_bounds(model_description: bytes) -> bytes:
    """modelDescription.xml with ``min``/``max`` on the parameters of :data:`PARAMETER_BOUNDS`
    and on the contact states (0 … 2)."""
    root = ET.fromstring(model_description)
    for sv in root.iter("ScalarVariable"):
        name = sv.get("name", "")
        bounds = PARAMETER_BOUNDS.get(name)
        if bounds is None and name.startswith("contact") and name.endswith("_state"):
            bounds = (0, 2)
        if bounds is None:
            continue
        elem = sv.find("Real")
        integer = elem is None
        if integer:
            elem = sv.find("Integer")
        if elem is None:
            continue
        for attr, value in zip(("min", "max"), bounds, strict=True):
            if value is not None:
                elem.set(attr, _bound_text(value, integer))
        if name in STRICT_MIN and name in PARAMETER_INFO:
            desc = sv.get("description", "")
            if "> 0" not in desc:  # min is inclusive in FMI
                sv.set("description", f"{desc} (must be > 0)")
    ET.indent(root)
    return ET.tostring(root, encoding="UTF-8", xml_declaration=True)


def build_status_shim(out: Path) -> str:
    """Compile the status shim into the shared library ``out``; "" when done, else why not."""
    if not sys.platform.startswith("linux"):
        return f"the status shim is built on Linux only (this is {sys.platform})"
    cc = os.environ.get("CC") or shutil.which("cc") or shutil.which("gcc")
    if not cc:
        return "no C compiler (cc, gcc or $CC) found"
    cmd = [cc, "-shared", "-fPIC", "-O2", "-fvisibility=hidden", "-o", str(out),
           str(SHIM_SOURCE), "-ldl", "-lpthread"]
    try:
        proc = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    except (OSError, subprocess.TimeoutExpired) as exc:
        return f"{cc} failed: {exc}"
    if proc.returncode != 0:
        lines = (proc.stderr or proc.stdout).strip().splitlines()
        return f"{cc} failed: {lines[-1] if lines else proc.returncode}"
    return ""


def _finish_fmu(fmu: Path, shim: Path | None) -> None:
    """Post-process the zip pythonfmu wrote: units and bounds in the model description; the
    status shim (when built) in front of pythonfmu's linux64 wrapper."""
    tmp = fmu.with_suffix(".tmp")
    with zipfile.ZipFile(fmu) as zin, zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as zout:
        for item in zin.infolist():
            data = zin.read(item.filename)
            if item.filename == "modelDescription.xml":
                data = add_bounds(add_units(data))
            if item.filename == LINUX_BINARY and shim is not None:
                inner = zipfile.ZipInfo(LINUX_INNER, date_time=item.date_time)
                inner.external_attr = item.external_attr or (0o755 << 16)
                inner.compress_type = zipfile.ZIP_DEFLATED
                zout.writestr(inner, data)
                outer = zipfile.ZipInfo(LINUX_BINARY, date_time=item.date_time)
                outer.external_attr = 0o755 << 16
                outer.compress_type = zipfile.ZIP_DEFLATED
                zout.writestr(outer, shim.read_bytes())
                continue
            zout.writestr(item, data)
    tmp.replace(fmu)


def build_fmu(params: Any = None, dest: str | Path = ".", *,
              can_get_and_set_state: bool = True, status_shim: bool | None = None) -> Path:
    """Build the FMU with ``params`` (a HopperParams; default: the parameters' defaults).

    ``dest`` is a directory (the FMU is ``dest/CurvedBeamHopper.fmu``) or a ``.fmu`` path.
    ``status_shim``: None builds the linux64 status shim when a C compiler is there (with a
    warning when not), True requires it (RuntimeError when it cannot be built), False leaves
    pythonfmu's statuses (fmi2Discard/fmi2Fatal). Returns the FMU's path.
    """
    from pythonfmu.builder import FmuBuilder

    from ..params import HopperParams, validate

    p = validate(params if params is not None else HopperParams())
    dest = Path(dest)
    target = dest if dest.suffix == ".fmu" else dest / FMU_NAME
    target.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix="cbh_fmu_") as tmpd:
        tmp = Path(tmpd)
        shutil.copy2(SLAVE, tmp / SLAVE.name)
        pkg = tmp / "cbh_exu"
        shutil.copytree(PACKAGE, pkg, ignore=shutil.ignore_patterns("__pycache__", "*.pyc"))
        defaults = tmp / "defaults.json"
        defaults.write_text(json.dumps(p.to_dict(), indent=1))
        req = tmp / "requirements.txt"
        shutil.copy2(REQUIREMENTS, req)
        shim: Path | None = None
        if status_shim is not False:
            shim = tmp / "shim.so"
            why = build_status_shim(shim)
            if why:
                if status_shim:
                    raise RuntimeError(f"cannot build the FMU's status shim: {why}")
                log.warning("FMU without the status shim (%s): hosts get pythonfmu's statuses,"
                            " fmi2Discard for a failed step and fmi2Fatal for invalid input", why)
                shim = None
        try:
            out = FmuBuilder.build_FMU(tmp / SLAVE.name, dest=tmp / "out",
                                       project_files=[pkg, defaults, req],
                                       canGetAndSetFMUstate=can_get_and_set_state)
        finally:
            while str(tmp) in sys.path:  # pythonfmu's builder leaves its folder on sys.path
                sys.path.remove(str(tmp))
        _finish_fmu(Path(out), shim)
        shutil.move(str(out), target)
    return target


def run_from_config(cfg: Any, params: Any, outdir: Path) -> int:
    """Task ``fmu``: build ``CurvedBeamHopper.fmu`` into ``outdir`` (or ``task.dest``)."""
    task = cfg.get("task", {}) if hasattr(cfg, "get") else {}
    dest = task.get("dest") or outdir
    state = bool(task.get("can_get_and_set_state", True))
    path = build_fmu(params, dest, can_get_and_set_state=state)
    say(f"FMU: {path}")
    if task.get("validate", True):
        from fmpy.validation import validate_fmu

        found = validate_fmu(str(path))
        for msg in found:
            say(f"fmpy validate: {msg}")
        if found:
            return 1
        say("fmpy validate: no problems")
    return 0
