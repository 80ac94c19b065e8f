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
  (pythonfmu alone can only return fmi2Discard or fmi2Fatal; see :mod:`cbh_exu.fmu_slave`).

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

from .console import say

GROUPS = ("design", "foot", "head", "contact", "beam", "sim")

#: ``group.field`` → (unit, description); "" for dimensionless/strings. Every scalar field.
PARAMETER_INFO: dict[str, tuple[str, str]] = {
    "design.shape": ("", "beam shape: ellipse, circle, ellipse_trim, triangle or polyline"),
    "design.depth": ("m", "depth a/2 of the beam shape (horizontal semi-axis of the ellipse)"),
    "design.height": ("m", "height b of the beam shape (full height)"),
    "design.thickness": ("m", "beam thickness t"),
    "design.width": ("m", "beam width w (out of plane)"),
    "design.omega": ("rad/s", "rotor speed omega_rot commanded at t = 0"),
    "design.offset_angle": ("rad", "beam angle at the foot Alpha_offs, + = counter-clockwise"),
    "design.material": ("", "beam material: aluminium or steel"),
    "design.youngs_modulus": ("Pa", "Young's modulus E; 0 = the material's"),
    "design.density": ("kg/m3", "density rho; 0 = the material's"),
    "design.yield_strength": ("Pa", "yield strength sigma_y; 0 = the material's (unused by the"
                                    " FMU)"),
    "design.radius": ("m", "radius R (shape circle)"),
    "design.total_length": ("m", "beam length N*l_elem (shapes ellipse_trim, triangle)"),
    "design.end_x": ("m", "end point x_trim (shapes ellipse_trim, triangle)"),
    "design.end_z": ("m", "end point y_trim (shapes ellipse_trim, triangle)"),
    "foot.length_L": ("m", "foot length L_foot (running direction)"),
    "foot.width_W": ("m", "foot width W_foot (out of plane)"),
    "foot.mass_M": ("kg", "foot mass M_foot"),
    "head.mass_top_M": ("kg", "head mass M_top"),
    "head.rotor_mass_m": ("kg", "rotor point mass M_rot"),
    "head.link_mass_m": ("kg", "rotor link mass M_link"),
    "head.rotor_radius_r": ("m", "rotor radius r_rot"),
    "head.gain_k_ctrl": ("N.m.s/rad", "rotor speed controller gain k_ctrl"),
    "head.direction": ("", "sense of rotation: +1 counter-clockwise, -1 clockwise"),
    "head.initial_speed": ("rad/s", "rotor speed at t = 0 relative to the head"),
    "head.initial_angle": ("rad", "rotor angle at t = 0"),
    "contact.mu_slide": ("", "sliding friction coefficient mu_slide"),
    "contact.mu_stick": ("", "sticking friction coefficient mu_stick"),
    "contact.k_z": ("N/m", "normal contact stiffness k_z per foot corner"),
    "contact.d_z": ("N.s/m", "normal contact damping d_z per foot corner"),
    "contact.k_xy": ("N/m", "tangential (stick) stiffness k_xy per foot corner"),
    "contact.d_xy": ("N.s/m", "tangential (stick) damping d_xy per foot corner"),
    "contact.stickyness": ("m", "stance hysteresis height stickynessVal"),
    "contact.points": ("", "number of contact points, 2 or 4"),
    "contact.backend": ("", "contact force evaluation: python or symbolic"),
    "beam.kind": ("", "beam model: rigid_chain, hencky_chain or ancf"),
    "beam.n_elements": ("", "number of beam elements N"),
    "beam.joint_damping_d": ("N.m.s/rad", "beam joint damping d_elem"),
    "beam.formulation": ("", "chain assembly: tree (minimal coordinates) or bodies (redundant)"),
    "sim.t_end": ("s", "nominal end time (sets the solver's step count; the run may go on)"),
    "sim.dt": ("s", "solver step; a communication step that is not a multiple of it is"
                    " integrated in equal sub-steps of at most sim.dt"),
    "sim.spectral_radius": ("", "spectral radius rho_inf of generalized-alpha"),
    "sim.newton_rel_tol": ("", "relative Newton tolerance"),
    "sim.newton_abs_tol": ("N", "absolute Newton residual tolerance"),
    "sim.newton_max_iter": ("", "maximum Newton iterations"),
    "sim.gravity_g": ("m/s2", "gravity g"),
    "sim.speed_window": ("s", "speed window of the metrics (unused by the FMU)"),
    "sim.record_every": ("", "trajectory sample interval in steps (unused by the FMU)"),
    "sim.contact_update": ("", "contact state update: step (after each step), event (a step"
                               " that switches the contact is re-solved) or auto (event for"
                               " ANCF, step for chains)"),
}

#: parameters that may be None in params.py: 0 in the FMU means None
OPTIONAL_FLOATS = ("design.youngs_modulus", "design.density", "design.yield_strength")
#: parameters that fix the FMU's interface (number of outputs)
STRUCTURAL = ("contact.points",)

#: ``group.field`` → (min, max) for FMI's ``min``/``max`` (None: unbounded): the static bounds of
#: :func:`cbh_exu.params.problems`. FMI bounds are inclusive; where the validation demands > 0,
#: min is 0 and 0 itself is refused at initialization (the description says "> 0").
PARAMETER_BOUNDS: dict[str, tuple[float | None, float | None]] = {
    **{f"design.{k}": (0.0, None) for k in (
        "depth", "height", "thickness", "width", "omega", "youngs_modulus", "density", "radius",
        "total_length")},
    **{f"foot.{k}": (0.0, None) for k in ("length_L", "width_W", "mass_M")},
    **{f"head.{k}": (0.0, None) for k in (
        "mass_top_M", "rotor_mass_m", "link_mass_m", "rotor_radius_r", "gain_k_ctrl")},
    "head.direction": (-1, 1),
    **{f"contact.{k}": (0.0, None) for k in (
        "mu_slide", "mu_stick", "k_z", "d_z", "k_xy", "d_xy", "stickyness")},
    "contact.points": (2, 4),
    "beam.n_elements": (2, None),  # N counts the head (issue 10)
    "beam.joint_damping_d": (0.0, None),
    **{f"sim.{k}": (0.0, None) for k in (
        "t_end", "dt", "newton_rel_tol", "newton_abs_tol", "gravity_g", "speed_window")},
    "sim.spectral_radius": (0.0, 1.0),
    "sim.newton_max_iter": (1, None),
    "sim.record_every": (1, None),
}
#: parameters whose validation excludes the bound itself (``> 0``)
STRICT_MIN = frozenset({
    *(f"design.{k}" for k in ("depth", "height", "thickness", "width", "omega", "youngs_modulus",
                              "density", "radius", "total_length")),
    "foot.length_L", "foot.width_W", "foot.mass_M", "head.mass_top_M", "head.rotor_radius_r",
    "sim.t_end", "sim.dt", "sim.newton_rel_tol", "sim.newton_abs_tol", "sim.speed_window",
    # issue 12 has these refused at 0 (a contact that cannot carry the robot, no gravity)
    "contact.k_z", "sim.gravity_g",
})

#: output name (without the ``contact{j}_`` prefix) → (unit, description)
OUTPUT_UNITS: dict[str, tuple[str, str]] = {
    "foot_x": ("m", "forward position x of the foot's middle"),
    "foot_z": ("m", "height z of the foot's middle (underside of the plate)"),
    "foot_pitch": ("rad", "pitch angle of the foot, + = counter-clockwise"),
    "head_x": ("m", "forward position x of the head (centre of the top element)"),
    "head_z": ("m", "height z of the head"),
    "rotor_angle": ("rad", "rotor angle relative to the head, in the commanded sense"),
    "rotor_speed": ("rad/s", "rotor speed relative to the head, in the commanded sense"),
    "forward_speed": ("m/s", "forward speed: foot velocity vx"),
    "fn": ("N", "normal contact force"),
    "ft": ("N", "tangential contact force (+ = forward)"),
    "state": ("", "contact state: 0 air, 1 stick, 2 slide"),
}

#: unit name → exponents of SI base units for <BaseUnit>
UNIT_DEFINITIONS: dict[str, dict[str, int]] = {
    "m": {"m": 1}, "s": {"s": 1}, "kg": {"kg": 1}, "rad": {"rad": 1},
    "rad/s": {"rad": 1, "s": -1}, "m/s": {"m": 1, "s": -1}, "m/s2": {"m": 1, "s": -2},
    "N": {"kg": 1, "m": 1, "s": -2}, "N/m": {"kg": 1, "s": -2}, "N.s/m": {"kg": 1, "s": -1},
    "N.m.s/rad": {"kg": 1, "m": 2, "s": -1, "rad": -1}, "Pa": {"kg": 1, "m": -1, "s": -2},
    "kg/m3": {"kg": 1, "m": -3},
}

PACKAGE = Path(__file__).resolve().parent
#: the FMU's sources are package data (cbh_exu/fmu/; the repository's fmu/ links there)
SLAVE = PACKAGE / "fmu" / "CurvedBeamHopper.py"
REQUIREMENTS = PACKAGE / "fmu" / "requirements.txt"
SHIM_SOURCE = PACKAGE / "fmu" / "shim" / "fmi2_status_shim.c"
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
    from .stepper import OUTPUT_NAMES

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
    """Build the FMU with ``params`` (a HopperParams; default: params.py's defaults) as defaults.

    ``dest`` is a directory (the FMU is ``dest/CurvedBeamHopper.fmu``) or a ``.fmu`` path.
    ``status_shim``: None builds the linux64 status shim when a C compiler is there (with a
    warning when not), True requires it (RuntimeError when it cannot be built), False leaves
    pythonfmu's statuses (fmi2Discard/fmi2Fatal). Returns the FMU's path.
    """
    from pythonfmu.builder import FmuBuilder

    from .params import HopperParams, validate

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
