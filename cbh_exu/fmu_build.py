"""Build ``CurvedBeamHopper.fmu`` (FMI 2.0 co-simulation, pythonfmu) from a parameter set.

``python -m cbh_exu task=fmu`` runs :func:`run_from_config`: it writes the FMU into the run's output
directory (``task.dest`` overrides it). :func:`build_fmu` is the Python API:

- the slave ``fmu/CurvedBeamHopper.py``, the ``cbh_exu`` package, ``fmu/requirements.txt`` (for
  ``pythonfmu deploy -f CurvedBeamHopper.fmu``) and ``defaults.json`` (the parameters the FMU was
  built from: the parameters' start values) go into the FMU's resources;
- pythonfmu writes no units: the ``modelDescription.xml`` inside the zip is post-processed to add
  ``UnitDefinitions`` and each Real variable's ``unit`` (:data:`PARAMETER_INFO`,
  :data:`OUTPUT_UNITS`).

The tables below name every FMU parameter: each scalar field of the groups design, foot, head,
contact, beam and sim (``design.points`` is not scalar and stays at the built value).
"""

from __future__ import annotations

import json
import shutil
import tempfile
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path
from typing import Any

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
    "sim.dt": ("s", "fixed solver step; communication steps must be multiples of it"),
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

REPO = Path(__file__).resolve().parent.parent
SLAVE = REPO / "fmu" / "CurvedBeamHopper.py"
REQUIREMENTS = REPO / "fmu" / "requirements.txt"
PACKAGE = Path(__file__).resolve().parent
FMU_NAME = "CurvedBeamHopper.fmu"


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


def _rewrite_model_description(fmu: Path) -> None:
    tmp = fmu.with_suffix(".tmp")
    with zipfile.ZipFile(fmu) as zin, zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as zout:
        for item in zin.infolist():
            data = zin.read(item.filename)
            if item.filename == "modelDescription.xml":
                data = add_units(data)
            zout.writestr(item, data)
    tmp.replace(fmu)


def build_fmu(params: Any = None, dest: str | Path = ".", *,
              can_get_and_set_state: bool = True) -> Path:
    """Build the FMU with ``params`` (a HopperParams; default: params.py's defaults) as defaults.

    ``dest`` is a directory (the FMU is ``dest/CurvedBeamHopper.fmu``) or a ``.fmu`` path.
    Returns the FMU's path.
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
        out = FmuBuilder.build_FMU(tmp / SLAVE.name, dest=tmp / "out",
                                   project_files=[pkg, defaults, req],
                                   canGetAndSetFMUstate=can_get_and_set_state)
        _rewrite_model_description(Path(out))
        shutil.move(str(out), target)
    return target


def run_from_config(cfg: Any, params: Any, outdir: Path) -> int:
    """Task ``fmu``: build ``CurvedBeamHopper.fmu`` into ``outdir`` (or ``task.dest``)."""
    task = cfg.get("task", {}) if hasattr(cfg, "get") else {}
    dest = task.get("dest") or outdir
    state = bool(task.get("can_get_and_set_state", True))
    path = build_fmu(params, dest, can_get_and_set_state=state)
    print(f"FMU: {path}")
    if task.get("validate", True):
        from fmpy.validation import validate_fmu

        found = validate_fmu(str(path))
        for msg in found:
            print(f"fmpy validate: {msg}")
        if found:
            return 1
        print("fmpy validate: no problems")
    return 0
