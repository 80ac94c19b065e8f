"""Build ``CurvedBeamHopper.fmu``: FMI 2.0 (pythonfmu) or FMI 3.0 (pythonfmu3) co-simulation.

``python -m cbh_exu task=fmu [task.fmi=3]`` runs :func:`run_from_config`: it writes the FMU into
the run's output directory (``task.dest`` overrides it). :func:`build_fmu` is the Python API:

- the entry point (``cbh_exu/fmu/CurvedBeamHopper.py`` for FMI 2.0,
  ``cbh_exu/fmu/CurvedBeamHopperFmi3.py`` for FMI 3.0; both run :class:`cbh_exu.fmu.slave.
  SlaveModel`), the ``cbh_exu`` package, ``requirements.txt`` (for ``pythonfmu deploy -f
  CurvedBeamHopper.fmu``) and ``defaults.json`` (the parameters the FMU was built from: the
  parameters' start values) go into the FMU's resources;
- the libraries write no units, bounds or enumerations: ``modelDescription.xml`` is
  post-processed (:func:`finish_model_description`) to add ``UnitDefinitions``, each real
  variable's ``unit`` (:data:`PARAMETER_INFO`, :data:`OUTPUT_UNITS`), ``min``/``max``
  (:data:`PARAMETER_BOUNDS`: the bounds that :func:`cbh_exu.checks.problems` enforces;
  tests/system/test_fmu_hosts.py checks them against it) and the ``TypeDefinitions`` of the
  parameters that take one of a few values (:func:`enumeration_items`: the choices of their facts);
- FMI 2.0 on Linux: the status shim ``cbh_exu/fmu/shim/fmi2_status_shim.c`` is compiled (``cc``)
  and becomes ``binaries/linux64/CurvedBeamHopper.so`` in front of pythonfmu's wrapper, which
  moves to ``binaries/linux64/libpythonfmu-export.so``: it turns the slave's logged errors into
  fmi2Error (pythonfmu alone can only return fmi2Discard or fmi2Fatal; see
  :mod:`cbh_exu.fmu.slave`) and decodes the resource location (see the shim).
- The FMU is written next to its destination as a temporary file and renamed into place: a full
  disk (or a file-size limit, a read-only folder) leaves no half-written FMU behind, and
  :func:`run_from_config` reports it in one line ("cannot write …: no space left on device").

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
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from ..params import GROUP_CLASSES
from ..simulation.recording import SIGNALS
from . import SOURCES

#: the parameter groups, in HopperParams' order (the FMU's variable order)
GROUPS = tuple(GROUP_CLASSES)
assert GROUPS == ("design", "foot", "head", "contact", "beam", "sim", "start",
                  "robot")  # value references: a new group goes last

#: parameters that may be None in cbh_exu.params: 0 in the FMU means None
OPTIONAL_FLOATS = ("design.youngs_modulus", "design.density", "design.yield_strength",
                   "design.poisson_ratio")
#: parameters that fix the FMU's interface (its outputs: the contact points, the spatial
#: robot's four corners and lateral outputs)
STRUCTURAL = ("contact.points", "robot.kind")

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
#: the ones :func:`cbh_exu.checks.problems` enforces. FMI bounds are inclusive; where the
#: validation demands > 0 (:data:`STRICT_MIN`, the facts' ``above``), min is 0 and 0 itself is
#: refused at initialization (the description says "> 0"); contact.k_z and sim.gravity_g are
#: refused at 0 by the physical check (a contact that cannot carry the robot, no gravity).
PARAMETER_BOUNDS, STRICT_MIN = _parameter_bounds()

#: item names of parameters whose numeric choices are an enumeration in the FMU (value -> name)
ITEM_NAMES: dict[str, dict[int, str]] = {
    "head.direction": {-1: "clockwise", 1: "counterclockwise"},
}


def enumeration_items(key: str, value: Any = None) -> tuple[tuple[Any, int, str], ...] | None:
    """The FMU's enumeration of parameter ``key``: (choice, item value, item name) of every item,
    or None for a parameter that is not one.

    Enumerations are the parameters whose facts have string ``choices`` (items 1, 2, ... named
    as the choices, in their order), ``beam.kind`` (the registry's kinds) and those of
    :data:`ITEM_NAMES` (their own values). ``value``, the built value, is added as the last item
    when it is not a choice (a custom ``design.material``: its E, rho and sigma_y are set).
    """
    from ..params import parameter_facts

    if key in ITEM_NAMES:
        return tuple((v, v, name) for v, name in sorted(ITEM_NAMES[key].items()))
    if key == "beam.kind":
        from ..beams.registry import beam_kinds

        choices: tuple[Any, ...] = beam_kinds()
    else:
        entry = parameter_facts().get(key)
        choices = entry[1].choices if entry is not None else ()
        if not choices or not all(isinstance(c, str) for c in choices):
            return None
    items = [(c, i + 1, c) for i, c in enumerate(choices)]
    if value is not None and value not in choices:
        items.append((value, len(items) + 1, str(value)))
    return tuple(items)


#: the enumerated parameters (see :func:`enumeration_items`)
ENUMERATIONS: tuple[str, ...] = tuple(k for k in PARAMETER_INFO if enumeration_items(k))

#: output name (without the ``contact{j}_`` prefix) → (unit, description)
#: (from the signal table :data:`cbh_exu.recording.SIGNALS`; the contact outputs'
#: short names fn/ft/state are the trajectory's contact_fz/fx/state)
OUTPUT_UNITS: dict[str, tuple[str, str]] = {
    name: SIGNALS[signal] for name, signal in {
        "foot_x": "foot_x", "foot_z": "foot_z", "foot_pitch": "foot_pitch", "head_x": "head_x",
        "head_z": "head_z", "rotor_angle": "rotor_angle", "rotor_speed": "rotor_speed",
        "forward_speed": "forward_speed", "fn": "contact_fz", "ft": "contact_fx",
        "state": "contact_state", "foot_y": "foot_y", "foot_yaw": "foot_yaw",
        "foot_roll": "foot_roll"}.items()}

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
#: the FMI 3.0 FMU's default file name (its modelIdentifier is CurvedBeamHopper too)
FMU3_NAME = "CurvedBeamHopper_fmi3.fmu"
#: the FMI 3.0 entry point (its own module name: a host may load both FMUs in one process)
SLAVE3 = SOURCES / "CurvedBeamHopperFmi3.py"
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
    """FMU variable name → unit, for every real variable that has one."""
    from ..simulation.stepper import LATERAL_OUTPUT_NAMES, OUTPUT_NAMES

    units = {k: u for k, (u, _) in PARAMETER_INFO.items() if u}
    units["omega_command"] = "rad/s"
    units["time"] = "s"  # FMI 3.0's independent variable
    for name in OUTPUT_NAMES + LATERAL_OUTPUT_NAMES:
        if OUTPUT_UNITS[name][0]:
            units[name] = OUTPUT_UNITS[name][0]
    for j in range(4):
        units[f"contact{j}_fn"] = "N"
        units[f"contact{j}_ft"] = "N"
    return units


def _variables(root: ET.Element) -> Iterator[tuple[ET.Element, ET.Element]]:
    """(variable element, type element) of every model variable: FMI 2.0's ScalarVariable and
    its Real/Integer/... child; FMI 3.0's Float64/Int64/... element (both at once)."""
    mv = root.find("ModelVariables")
    if mv is None:
        return
    for var in mv:
        if var.tag == "ScalarVariable":
            typ = next(iter(var), None)
            if typ is not None:
                yield var, typ
        else:
            yield var, var


def _bound_text(value: float, integer: bool) -> str:
    return str(int(value)) if integer else repr(float(value))


def _insert_after_cosimulation(root: ET.Element, elem: ET.Element, before: tuple[str, ...]):
    """Put ``elem`` where the schema wants it: before the first child named in ``before``."""
    children = list(root)
    pos = next((i for i, c in enumerate(children) if c.tag in before), len(children))
    root.insert(pos, elem)


def finish_model_description(model_description: bytes,
                             enumerations: dict[str, tuple[tuple[Any, int, str], ...]]) -> bytes:
    """modelDescription.xml (FMI 2.0 or 3.0) with what the libraries leave out:

    - ``UnitDefinitions`` and each real variable's ``unit`` (:func:`variable_units`);
    - ``min``/``max`` of the parameters of :data:`PARAMETER_BOUNDS` and of the contact states
      (0 … 2); a parameter that must be > 0 says so in its description (FMI's min is
      inclusive), except the optional ones whose 0 means "unset" (their facts say it);
    - the enumerated parameters (``enumerations``: :func:`enumeration_items` of each) as
      ``Enumeration`` variables of their own ``TypeDefinitions`` type (named as the parameter),
      accessed as integers (FMI 2.0: fmi2Get/SetInteger; FMI 3.0: fmi3Get/SetInt64).
    """
    root = ET.fromstring(model_description)
    fmi3 = root.get("fmiVersion", "2.0").startswith("3")
    real, integers = ("Float64", ("Int32", "Int64")) if fmi3 else ("Real", ("Integer",))
    units = variable_units()
    used: set[str] = set()
    for var, typ in _variables(root):
        name = var.get("name", "")
        unit = units.get(name)
        if unit and typ.tag == real:
            typ.set("unit", unit)
            used.add(unit)
        if name in enumerations:
            typ.tag = "Enumeration"
            typ.set("declaredType", name)
        bounds = PARAMETER_BOUNDS.get(name)
        if bounds is None and name.startswith("contact") and name.endswith("_state"):
            bounds = (0, 2)
        if bounds is None or typ.tag not in (real, "Enumeration", *integers):
            continue
        for attr, value in zip(("min", "max"), bounds, strict=True):
            if value is not None:
                typ.set(attr, _bound_text(value, typ.tag != real))
        if name in STRICT_MIN and name in PARAMETER_INFO and name not in OPTIONAL_FLOATS:
            desc = var.get("description", "")
            if "> 0" not in desc:  # min is inclusive in FMI
                var.set("description", f"{desc} (must be > 0)")
    following = ("TypeDefinitions", "LogCategories", "DefaultExperiment", "VendorAnnotations",
                 "ModelVariables")
    old = root.find("UnitDefinitions")
    if old is not None:
        root.remove(old)
    ud = ET.Element("UnitDefinitions")
    for name in sorted(used):
        u = ET.SubElement(ud, "Unit", name=name)
        ET.SubElement(u, "BaseUnit", {k: str(v) for k, v in UNIT_DEFINITIONS[name].items()})
    _insert_after_cosimulation(root, ud, following)
    if enumerations:
        td = root.find("TypeDefinitions")
        if td is None:
            td = ET.Element("TypeDefinitions")
            _insert_after_cosimulation(root, td, following[1:])
        for name, items in enumerations.items():
            if fmi3:
                parent = ET.SubElement(td, "EnumerationType", name=name)
            else:
                parent = ET.SubElement(ET.SubElement(td, "SimpleType", name=name), "Enumeration")
            for choice, value, item in items:
                ET.SubElement(parent, "Item", name=item, value=str(value),
                              description=f"{name} = {choice}")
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


def _finish_fmu(fmu: Path, out: Path, shim: Path | None,
                enumerations: dict[str, tuple[tuple[Any, int, str], ...]]) -> None:
    """Write ``out`` from the zip the library wrote (``fmu``): the model description finished
    (:func:`finish_model_description`); for FMI 2.0 the status shim (when built) in front of
    pythonfmu's linux64 wrapper."""
    with zipfile.ZipFile(fmu) as zin, zipfile.ZipFile(out, "w", zipfile.ZIP_DEFLATED) as zout:
        for item in zin.infolist():
            data = zin.read(item.filename)
            if item.filename == "modelDescription.xml":
                data = finish_model_description(data, enumerations)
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


class FmuWriteError(OSError):
    """The FMU could not be written (a full disk, a file-size limit, a read-only folder): its
    message is one line, ``cannot write <FMU>: <reason>``."""


def _write_error(target: Path, exc: OSError) -> FmuWriteError:
    reason = exc.strerror or str(exc) or type(exc).__name__
    reason = reason[:1].lower() + reason[1:]
    err = FmuWriteError(exc.errno, f"cannot write {target}: {reason}")
    err.filename = str(target)
    return err


def build_fmu(params: Any = None, dest: str | Path = ".", *, fmi: int = 2,
              can_get_and_set_state: bool = True, status_shim: bool | None = None) -> Path:
    """Build the FMU with ``params`` (a HopperParams; default: the parameters' defaults).

    ``fmi``: 2 (FMI 2.0, pythonfmu) or 3 (FMI 3.0, pythonfmu3). ``dest`` is a directory (the FMU
    is ``dest/CurvedBeamHopper.fmu``, for FMI 3.0 ``dest/CurvedBeamHopper_fmi3.fmu``) or a
    ``.fmu`` path. ``status_shim`` (FMI 2.0): None builds the linux64 status shim when a C
    compiler is there (with a warning when not), True requires it (RuntimeError when it cannot be
    built), False leaves pythonfmu's statuses (fmi2Discard/fmi2Fatal). Returns the FMU's path.

    The FMU is built in a temporary folder beside it and renamed into place; a file-system error
    (full disk, file-size limit, read-only folder) removes what was written and raises
    :class:`FmuWriteError` (an existing FMU of that name stays as it was).
    """
    from ..checks import validate
    from ..params import HopperParams

    if fmi not in (2, 3):
        raise ValueError(f"task.fmi must be 2 or 3 (FMI 2.0 or 3.0), got {fmi!r}")
    p = validate(params if params is not None else HopperParams())
    dest = Path(dest)
    target = dest if dest.suffix == ".fmu" else dest / (FMU_NAME if fmi == 2 else FMU3_NAME)
    try:
        target.parent.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryDirectory(prefix=".cbh_fmu_", dir=target.parent) as tmpd:
            tmp = Path(tmpd)
            built, shim = _build_into(p, tmp, fmi, can_get_and_set_state, status_shim)
            enumerations = {k: items for k in ENUMERATIONS
                            if (items := enumeration_items(k, _value(p, k))) is not None}
            out = tmp / "final.fmu"
            _finish_fmu(built, out, shim, enumerations)
            os.replace(out, target)
    except FmuWriteError:
        raise
    except OSError as exc:
        raise _write_error(target, exc) from exc
    return target


def _build_into(p: Any, tmp: Path, fmi: int, can_get_and_set_state: bool,
                status_shim: bool | None) -> tuple[Path, Path | None]:
    """Run pythonfmu (or pythonfmu3) on the sources copied into ``tmp``: the zip it wrote and
    the compiled status shim (None: without)."""
    slave = SLAVE if fmi == 2 else SLAVE3
    src = tmp / "src"
    src.mkdir()
    shutil.copy2(slave, src / slave.name)
    pkg = src / "cbh_exu"
    shutil.copytree(PACKAGE, pkg, ignore=shutil.ignore_patterns("__pycache__", "*.pyc"))
    defaults = src / "defaults.json"
    defaults.write_text(json.dumps(p.to_dict(), indent=1))
    req = src / "requirements.txt"
    shutil.copy2(REQUIREMENTS, req)
    shim: Path | None = None
    if fmi == 2 and status_shim is not False:
        shim = tmp / "shim.so"
        why = build_status_shim(shim)
        if why:
            if status_shim:
                raise RuntimeError(f"cannot build the FMU's status shim: {why}")
            log.warning("FMU without the status shim (%s): hosts get pythonfmu's statuses,"
                        " fmi2Discard for a failed step and fmi2Fatal for invalid input, and a"
                        " host that unpacks it under a path with a non-ASCII character or a"
                        " '%%' crashes in fmi2Instantiate (fmu/README.md)", why)
            shim = None
    sys_path = list(sys.path)
    try:
        if fmi == 2:
            from pythonfmu.builder import FmuBuilder

            out = FmuBuilder.build_FMU(src / slave.name, dest=tmp / "out",
                                       project_files=[pkg, defaults, req],
                                       canGetAndSetFMUstate=can_get_and_set_state)
        else:
            from pythonfmu3.builder import FmuBuilder as Fmu3Builder

            # (pythonfmu3 0.3.4 writes canHandleVariableCommunicationStepSize="false" unless
            # told: it copies the last common option's value)
            out = Fmu3Builder.build_FMU(src / slave.name, dest=tmp / "out",
                                        project_files=[pkg, defaults, req],
                                        canGetAndSetFMUState=can_get_and_set_state,
                                        canHandleVariableCommunicationStepSize=True)
    finally:  # the builders leave their folders on sys.path and the entry point imported
        sys.path[:] = sys_path
        sys.modules.pop(slave.stem, None)
    return Path(out), shim


def _value(p: Any, key: str) -> Any:
    group, name = key.split(".")
    return getattr(getattr(p, group), name)
