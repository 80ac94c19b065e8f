"""The parameter groups of a hopper simulation: frozen dataclasses, their defaults and facts.

Every field is declared with :func:`cbh_exu.params.facts.param`: its default plus its unit,
report symbol, one-line description and bounds (the one place of these facts; see
:mod:`cbh_exu.params.facts` for who reads them). :mod:`cbh_exu.params` is the public face.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field, fields, replace
from typing import Any

from ..geometry import SHAPES
from .facts import Fact, fact_of, param

CONTACT_BACKENDS = ("python", "symbolic")
FORMULATIONS = ("tree", "bodies")
CONTACT_UPDATES = ("auto", "step", "event")
FOOT_INERTIA_MODELS = ("report_simulation", "thin_plate")
START_KINDS = ("stress_free", "static")
#: ``robot.kind``: the planar robot (the report's plane, x-z) or the spatial one (3-D bodies)
ROBOT_KINDS = ("planar", "spatial")

#: x > 0 and x >= 0 (the bounds of most parameters)
POSITIVE = {"bounds": (0.0, None), "above": True}
NON_NEGATIVE = {"bounds": (0.0, None)}


class ParameterError(ValueError):
    """Raised for invalid parameters; the message lists every problem, one per line."""


def window_start(t_end: float, window: float) -> float:
    """Start [s] of a run's measurement window (speed, gait, stress: :mod:`cbh_exu.metrics`):
    ``t_end − window``, or ``t_end/5`` for runs shorter than the window (their last 80 %)."""
    return t_end - window if t_end > window else 0.2 * t_end


@dataclass(frozen=True)
class Material:
    """Beam material: Young's modulus E [Pa], density ρ [kg/m³], yield strength σ_y [Pa] and
    Poisson's ratio ν [-] (the shear modulus G = E/(2·(1 + ν)) of the spatial robot's torsion)."""

    name: str
    youngs_modulus_E: float
    density_rho: float
    yield_strength_sigma_y: float  # 0.2 % offset tensile yield strength [Pa]
    poisson_ratio_nu: float  # [-]


#: The report's materials (appendix D.5.1: E and ρ; aluminium is the default, section 2.1.4).
#: The report gives no yield strengths (its conclusion asks for a plastic-deformation check);
#: σ_y are the minimum specified values of common grades with the report's E and ρ:
#: aluminium 6061-T6 sheet 0.021-0.249 in thick, F_ty = 35 ksi = 241 MPa (ASTM B209 /
#: Aluminum Association mechanical property limits; typical 276 MPa); structural steel
#: ASTM A36, F_y = 36 ksi = 248 MPa (ASTM A36/A36M). A spring-steel or 7075 beam yields far
#: higher: set design.yield_strength.
#: The report gives no Poisson's ratio (its planar chain needs none); ν are the standard values of
#: the same grades: aluminium 6061 ν = 0.33 (ASM Aerospace Specification Metals, 6061-T6 data
#: sheet; Aluminum Association), structural steel ν = 0.30 (AISC 360 / Eurocode 3, EN 1993-1-1
#: 3.2.6). Only the spatial robot's torsion springs G·J/l use it.
MATERIALS: dict[str, Material] = {
    "aluminium": Material("aluminium", 69e9, 2.7e3, 241e6, 0.33),
    "steel": Material("steel", 200e9, 7.8e3, 248e6, 0.30),
}




@dataclass(frozen=True)
class Design:
    """The optimized design parameters (Table 4.1) and the beam's shape and material.

    The shape's own keys apply to their shapes only: depth and height to ``ellipse``, radius to
    ``circle``, total_length/end_x/end_z to ``ellipse_trim`` and ``triangle``, points to
    ``polyline``. youngs_modulus, density, yield_strength and poisson_ratio override the
    material's values. ``clamp_yaw`` is a perturbation of the spatial robot only.
    """

    shape: str = param("ellipse", doc="centre curve of the beam", choices=SHAPES)
    depth: float = param(0.1516, unit="m", symbol="a/2", **POSITIVE,
                         doc="depth of the beam shape: horizontal semi-axis of the ellipse")
    height: float = param(0.3032, unit="m", symbol="b", **POSITIVE,
                          doc="full height of the beam shape")
    thickness: float = param(1.1e-3, unit="m", symbol="t", **POSITIVE,
                             doc="beam thickness (bending)")
    width: float = param(30e-3, unit="m", symbol="w", **POSITIVE,
                         doc="beam width (out of plane)")
    omega: float = param(19.45, unit="rad/s", symbol="omega_rot", **POSITIVE,
                         doc="commanded rotor speed omega_des")
    offset_angle: float = param(0.0, unit="rad", symbol="Alpha_offs",
                                doc="beam angle at the foot, + = counter-clockwise")
    material: str = param("aluminium", choices=tuple(MATERIALS),
                          doc="beam material (a custom one: set youngs_modulus and density)")
    # unset (None) = the material's value; a value that is set must be > 0 (POSITIVE). The FMU
    # has no "unset" for a number: there 0 stands for it (fmu.build.OPTIONAL_FLOATS)
    youngs_modulus: float | None = param(None, unit="Pa", symbol="E", **POSITIVE,
                                         doc="Young's modulus; unset = the material's (null"
                                             " in a config, 0 in the FMU)")
    density: float | None = param(None, unit="kg/m^3", symbol="rho", **POSITIVE,
                                  doc="density; unset = the material's (null in a config, 0 in"
                                      " the FMU)")
    yield_strength: float | None = param(None, unit="Pa", symbol="sigma_y", **POSITIVE,
                                         doc="yield strength (yield check); unset = the"
                                             " material's (null in a config, 0 in the FMU)")
    radius: float = param(0.15, unit="m", symbol="R", **POSITIVE, doc="radius (shape circle)")
    total_length: float = param(0.5, unit="m", symbol="N*l_elem", **POSITIVE,
                                doc="arc length (shapes ellipse_trim, triangle)")
    end_x: float = param(0.0, unit="m", symbol="x_trim",
                         doc="end point x (shapes ellipse_trim, triangle)")
    end_z: float = param(0.30, unit="m", symbol="y_trim",
                         doc="end point height z (shapes ellipse_trim, triangle)")
    points: tuple[tuple[float, float], ...] = param((), unit="m",
                                                    doc="[[x, z], ...] (shape polyline)")
    head_n_chords: int = param(16, unit="-", symbol="N", bounds=(2, None),
                               doc="the head is the last of this many equal chords of the curve")
    poisson_ratio: float | None = param(None, unit="-", symbol="nu", bounds=(0.0, 0.5),
                                        doc="Poisson's ratio (spatial robot: torsion G = E/(2"
                                            " (1 + nu))); unset = the material's (null in a"
                                            " config, 0 in the FMU)")
    clamp_yaw: float = param(0.0, unit="rad", bounds=(-0.5 * math.pi, 0.5 * math.pi),
                             doc="yaw of the beam's clamp on the foot about the vertical, + ="
                                 " counter-clockwise seen from above (robot.kind=spatial)")

    @property
    def E(self) -> float:
        """Young's modulus [Pa] (custom value or the material's)."""
        if self.youngs_modulus is not None:
            return float(self.youngs_modulus)
        return MATERIALS[self.material].youngs_modulus_E

    @property
    def rho(self) -> float:
        """Density [kg/m³] (custom value or the material's)."""
        if self.density is not None:
            return float(self.density)
        return MATERIALS[self.material].density_rho

    @property
    def sigma_y(self) -> float:
        """Yield strength σ_y [Pa] (custom value or the material's; NaN for a custom material
        without ``yield_strength``: then no yield check is possible)."""
        if self.yield_strength is not None:
            return float(self.yield_strength)
        m = MATERIALS.get(self.material)
        return m.yield_strength_sigma_y if m is not None else math.nan

    @property
    def nu(self) -> float:
        """Poisson's ratio ν [-] (custom value or the material's; NaN for a custom material
        without ``poisson_ratio``)."""
        if self.poisson_ratio is not None:
            return float(self.poisson_ratio)
        m = MATERIALS.get(self.material)
        return m.poisson_ratio_nu if m is not None else math.nan

    @property
    def G(self) -> float:
        """Shear modulus G = E/(2·(1 + ν)) [Pa]."""
        return self.E / (2.0 * (1.0 + self.nu))

    @property
    def second_moment_I(self) -> float:
        """Area moment of inertia of the cross-section w·t³/12 [m⁴] (bending in the plane of
        the curve, about the lateral axis)."""
        return self.width * self.thickness**3 / 12.0

    @property
    def second_moment_out_of_plane(self) -> float:
        """Area moment of inertia t·w³/12 [m⁴] about the section's axis in the plane of the
        curve (out-of-plane bending, the spatial robot)."""
        return self.thickness * self.width**3 / 12.0

    @property
    def torsion_constant_J(self) -> float:
        """Saint-Venant torsion constant of the rectangular section [m⁴]:
        J ≈ a·b³/3·(1 − 0.63·b/a), a ≥ b the longer and shorter sides (Roark's formula for a
        solid rectangle without its b⁴/(12·a⁴) correction, negligible for the thin strip:
        Table 4.1 has w/t = 27)."""
        a, b = max(self.width, self.thickness), min(self.width, self.thickness)
        return a * b**3 / 3.0 * (1.0 - 0.63 * b / a)

    def curve_params(self) -> dict[str, Any]:
        """The keyword arguments of :func:`cbh_exu.geometry.make_curve` for this shape."""
        if self.shape == "ellipse":
            return {"depth": self.depth, "height": self.height}
        if self.shape == "circle":
            return {"radius": self.radius}
        if self.shape in ("ellipse_trim", "triangle"):
            return {"total_length": self.total_length, "end_x": self.end_x, "end_z": self.end_z}
        return {"points": self.points}


@dataclass(frozen=True)
class Foot:
    """The foot plate (Table 2.2); the beam is clamped at its middle.

    Pitch inertia (about the lateral axis), ``pitch_inertia_model``:

    - ``"report_simulation"`` (default): M·(L² + W²)/12 [kg·m²] = 8.34e-4 kg·m² for Table 2.2.
      The report's SimMechanics model is y-up (the contact function C.5 takes F_y as the normal
      force; ``current_param.m``: "ground reaction parameters (y-Axis)"), and its foot tensor
      ``I.B = 1/12*M.B*[B.B^2 0 0; 0 L.B^2 0; 0 0 (B.B^2+L.B^2)]`` is the thin plate's tensor of a
      z-up plate; entered in the y-up model its entry about the lateral axis (z there) is
      M·(L² + W²)/12. That is the value the report's simulation ran with.
    - ``"thin_plate"``: M·L²/12 [kg·m²] = 4.60e-4 kg·m², the physical thin plate's pitch inertia
      (the tensor's middle entry, read z-up).
    """

    length_L: float = param(0.275, unit="m", symbol="L_foot", **POSITIVE,
                            doc="foot length along x (running direction)")
    width_W: float = param(0.248, unit="m", symbol="W_foot", **POSITIVE,
                           doc="foot width along y (out of plane)")
    mass_M: float = param(0.073, unit="kg", symbol="M_foot", **POSITIVE, doc="foot mass")
    pitch_inertia_model: str = param("report_simulation", choices=FOOT_INERTIA_MODELS,
                                     doc="foot pitch inertia: M (L^2 + W^2)/12 as the report's"
                                         " simulation, or the thin plate's M L^2/12")

    @property
    def pitch_inertia(self) -> float:
        """I_foot about the lateral axis [kg·m²], see ``pitch_inertia_model``."""
        if self.pitch_inertia_model == "thin_plate":
            return self.mass_M * self.length_L**2 / 12.0
        return self.mass_M * (self.length_L**2 + self.width_W**2) / 12.0

    @property
    def inertia_tensor(self) -> tuple[float, float, float]:
        """Principal inertias about the foot's middle [kg·m²]: about the forward axis (roll),
        the vertical (yaw) and the lateral axis (pitch, :attr:`pitch_inertia`), for the spatial
        robot.

        ``report_simulation``: the report's tensor ``1/12·M·diag(W², L², W² + L²)`` read in its
        y-up SimMechanics frame (x forward, y up, z lateral; README "Reading the report", row 2):
        roll M·W²/12, yaw M·L²/12, pitch M·(L² + W²)/12. ``thin_plate``: the physical plate, the
        same tensor read z-up: roll M·W²/12, yaw M·(L² + W²)/12, pitch M·L²/12.
        """
        m, length, width = self.mass_M, self.length_L, self.width_W
        roll = m * width**2 / 12.0
        if self.pitch_inertia_model == "thin_plate":
            return roll, m * (length**2 + width**2) / 12.0, self.pitch_inertia
        return roll, m * length**2 / 12.0, self.pitch_inertia


@dataclass(frozen=True)
class Head:
    """Head (top mass) and the eccentric rotor with its speed controller (Table 2.4, 2.1.4).

    The rotor turns about the lateral axis through the middle of the top element, driven by
    T = k_ctrl·(ω_des − ω) where ω is its speed relative to the head (what a motor encoder
    measures). ``direction`` = +1 spins it counter-clockwise in the (x right, z up) view.
    """

    mass_top_M: float = param(0.088, unit="kg", symbol="M_top", **POSITIVE,
                              doc="head mass, distributed on the top beam element")
    rotor_mass_m: float = param(0.0334, unit="kg", symbol="M_rot", **NON_NEGATIVE,
                                doc="rotor point mass at r_rot")
    link_mass_m: float = param(0.008, unit="kg", symbol="M_link", **NON_NEGATIVE,
                               doc="rotor link mass, a uniform rod from the axis to r_rot")
    rotor_radius_r: float = param(0.035, unit="m", symbol="r_rot", **POSITIVE,
                                  doc="rotor radius")
    gain_k_ctrl: float = param(0.1, unit="N m s/rad", symbol="k_ctrl", **NON_NEGATIVE,
                               doc="rotor speed controller gain")
    direction: int = param(-1, unit="-", choices=(1, -1),
                           doc="sense of rotation: +1 counter-clockwise, -1 clockwise (hops"
                               " forward, +x)")
    initial_speed: float = param(0.0, unit="rad/s",
                                 doc="rotor speed at t = 0, relative to the head")
    initial_angle: float = param(0.0, unit="rad",
                                 doc="rotor angle at t = 0, from the top element's axis")
    rotor_offset_y: float = param(0.0, unit="m",
                                  doc="lateral offset of the rotor plane from the beam's"
                                      " mid-plane, + = left (+y); 0 = symmetric"
                                      " (robot.kind=spatial)")


@dataclass(frozen=True)
class Contact:
    """Ground contact law (section 2.1.5, Table 2.5); values are per foot corner.

    ``points`` = 2 models the four corners as two contact points (front, back) carrying two corners
    each, which is exact in the plane; ``points`` = 4 models every corner separately.
    """

    mu_slide: float = param(0.4, unit="-", symbol="mu_slide", **NON_NEGATIVE,
                            doc="sliding (Coulomb) friction coefficient")
    mu_stick: float = param(0.5, unit="-", symbol="mu_stick", **NON_NEGATIVE,
                            doc="sticking friction coefficient: slides when |F_xy| > mu_stick F_z")
    # k_z = 0 is refused by physical_problems (with the smallest k_z that carries the robot)
    k_z: float = param(140.0, unit="N/m", symbol="k_z", **POSITIVE,
                       doc="normal contact stiffness per foot corner")
    d_z: float = param(15.0, unit="N s/m", symbol="d_z", **NON_NEGATIVE,
                       doc="normal contact damping per foot corner")
    k_xy: float = param(20.0, unit="N/m", symbol="k_xy", **NON_NEGATIVE,
                        doc="tangential stiffness while sticking, per foot corner")
    d_xy: float = param(8.0, unit="N s/m", symbol="d_xy", **NON_NEGATIVE,
                        doc="tangential damping while sticking, per foot corner")
    stickyness: float = param(1e-4, unit="m", symbol="stickynessVal", **NON_NEGATIVE,
                              doc="stance hysteresis: a point stays in stance up to this height")
    points: int = param(2, unit="-", choices=(2, 4),
                        doc="contact points of the planar robot: 2 (back/front edge, two corners"
                            " each) or 4 (every corner); the spatial robot has the 4 corners")
    backend: str = param("python", choices=CONTACT_BACKENDS,
                         doc="contact law in a Python user function or symbolic (C++)")


@dataclass(frozen=True)
class BeamModel:
    """How the curved beam is discretized (section 2.1.3)."""

    # the allowed kinds are the registry's (cbh_exu.beams.registry.beam_kinds)
    kind: str = param("rigid_chain", doc="beam model (beams/registry.py)")
    # N, counted as the report counts its chain: the rigid head (fixed by the design, see
    # Design.head_n_chords) is the N-th element; the elastic beam has N - 1 elements
    n_elements: int = param(16, unit="-", symbol="N", bounds=(2, None),
                            doc="beam elements, the head included (even for ellipse, circle,"
                                " ellipse_trim, triangle)")
    joint_damping_d: float = param(0.003, unit="N m s/rad", symbol="d_elem", **NON_NEGATIVE,
                                   doc="damping of every element joint (ancf: of the bending)")
    # chain models' assembly: "bodies" (rigid bodies + revolute joints, redundant coordinates,
    # robots/chain_bodies.py; faster: analytic joint Jacobians, constant mass matrix) or
    # "tree" (one minimal-coordinate ObjectKinematicTree, robots/chain_tree.py); the same
    # equations of motion (tests/sim/test_robot_bodies.py). Ignored for ancf (always bodies).
    # Timings: bench/RESULTS.md, section "Chain formulation: bodies vs tree".
    formulation: str = param("bodies", choices=FORMULATIONS,
                             doc="chain assembly: bodies (rigid bodies + joints) or tree"
                                 " (kinematic tree); ignored for ancf and robot.kind=spatial")


@dataclass(frozen=True)
class Sim:
    """Time integration (implicit generalized-α at a fixed step, see simulation.py)."""

    t_end: float = param(10.0, unit="s", **POSITIVE, doc="simulated time")
    dt: float = param(1e-3, unit="s", **POSITIVE, doc="fixed time step")
    spectral_radius: float = param(0.8, unit="-", symbol="rho_inf", bounds=(0.0, 1.0),
                                   doc="generalized-alpha's numerical damping of high modes")
    # 1e-4: the speed barely moves against 1e-8 at less CPU (bench/RESULTS.md, section
    # "Sim presets, the Newton tolerance, the contact-update default")
    newton_rel_tol: float = param(1e-4, unit="-", **POSITIVE, doc="relative Newton tolerance")
    newton_abs_tol: float = param(1e-7, unit="N", **POSITIVE,
                                  doc="absolute Newton residual tolerance |r|/n_coords")
    newton_max_iter: int = param(25, unit="-", bounds=(1, None),
                                 doc="Newton iterations per step, at most")
    # g = 0 is refused by physical_problems (a hopper needs gravity)
    gravity_g: float = param(9.81, unit="m/s^2", symbol="g", **POSITIVE, doc="gravity")
    speed_window: float = param(8.0, unit="s", **POSITIVE,
                                doc="speed = distance over the run's last speed_window seconds")
    record_every: int = param(1, unit="-", bounds=(1, None), doc="trajectory sample every n steps")
    # where the contact state advances (see simulation.py): "step" = once after each accepted
    # step (a switch acts from the next step on); "event" = event-consistent steps (a step whose
    # end state switches the contact force is re-solved with the new state; every beam kind);
    # "auto" = event for every beam kind (HopperParams.contact_update_mode)
    contact_update: str = param("auto", choices=CONTACT_UPDATES,
                                doc="contact state update: step (after each step), event (a step"
                                    " that switches the contact is re-solved) or auto (event)")


@dataclass(frozen=True)
class Start:
    """Where a run starts (:mod:`cbh_exu.simulation.start`): the robot's state at t = 0 and the
    rotor command.

    ``kind``:

    - ``"stress_free"`` (default, the report's start): the undeformed (stress-free) shape at rest
      with the foot plate on the ground (z = 0, not yet carrying the weight), contact airborne,
      the rotor at ``head.initial_speed``. The shape is not at rest under gravity: a run starts
      with a fall onto the ground and into the beam.
    - ``"static"``: the robot placed in static equilibrium on the ground (gravity on, the foot's
      contact points in stick at their initial x, the rotor held at ``head.initial_angle`` relative
      to the head and at rest), solved by Exudyn's static solver; the run starts from there, every
      velocity zero, the contact points in stick where the static solve held them.

    ``spin_up_time``: the rotor command ω_des ramps from 0 to ``design.omega`` over this time
    with the C¹ smoothstep 3u² − 2u³ (u = t/spin_up_time; zero slope at both ends), set once
    per step for the step's end time; 0 is the step command of the report (full ω_des from t = 0).
    """

    kind: str = param("stress_free", choices=START_KINDS,
                      doc="initial state: stress_free (the report's: undeformed shape on the"
                          " ground) or static (static equilibrium on the ground, at rest)")
    spin_up_time: float = param(0.0, unit="s", **NON_NEGATIVE,
                                doc="the rotor command ramps from 0 to design.omega over this time"
                                    " (smoothstep); 0 = full command from t = 0 (the report's)")


@dataclass(frozen=True)
class Robot:
    """Which robot is assembled: the planar one or the spatial one, and the spatial robot's
    initial attitude (perturbations of its symmetric start).

    ``planar`` (default): the report's plane (x forward, z up), the foot's four corners as two
    edge points, no lateral coordinate (:mod:`cbh_exu.robots.chain_bodies`, ``chain_tree``,
    ``ancf``). ``spatial``: foot, beam elements, head and rotor as 3-D rigid bodies with the
    report's inertia tensors, the contact law at the four corners with the tangential force in
    the ground plane, the beam's out-of-plane bending and torsion springs
    (:mod:`cbh_exu.robots.spatial`; chain beams, ``beam.formulation`` ignored). A symmetric
    spatial robot moves as the planar one; ``head.rotor_offset_y``, ``design.clamp_yaw``,
    ``initial_roll`` and ``initial_yaw`` break the symmetry and need ``kind = spatial``.
    """

    kind: str = param("planar", choices=ROBOT_KINDS,
                      doc="planar (x-z plane) or spatial (3-D rigid bodies, lateral motion)")
    initial_roll: float = param(0.0, unit="rad", bounds=(-0.5 * math.pi, 0.5 * math.pi),
                                doc="roll of the robot about the forward axis at t = 0, + = left"
                                    " side up; it rests on the lower long edge (a static start:"
                                    " its equilibrium tilted onto that edge, released at rest)"
                                    " (spatial)")
    initial_yaw: float = param(0.0, unit="rad",
                               doc="heading at t = 0, + = counter-clockwise seen from above"
                                   " (spatial)")


@dataclass(frozen=True)
class HopperParams:
    """Everything a single simulation needs."""

    design: Design = field(default_factory=Design)
    foot: Foot = field(default_factory=Foot)
    head: Head = field(default_factory=Head)
    contact: Contact = field(default_factory=Contact)
    beam: BeamModel = field(default_factory=BeamModel)
    sim: Sim = field(default_factory=Sim)
    start: Start = field(default_factory=Start)
    robot: Robot = field(default_factory=Robot)

    def to_dict(self) -> dict[str, Any]:
        """Plain nested dict (YAML/JSON friendly)."""
        d = asdict(self)
        d["design"]["points"] = [list(p) for p in self.design.points]
        return d

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> HopperParams:
        """Build from a nested dict; unknown keys raise :class:`ParameterError` naming them."""
        groups = {f.name: f.type for f in fields(cls)}
        kwargs: dict[str, Any] = {}
        problems_: list[str] = []
        for key, value in (data or {}).items():
            if key not in groups:
                problems_.append(f"unknown group '{key}' (allowed: {', '.join(groups)})")
                continue
            sub = GROUP_CLASSES[key]
            allowed = {f.name for f in fields(sub)}
            unknown = set(value) - allowed
            for u in sorted(unknown):
                problems_.append(f"unknown key '{key}.{u}' (allowed: {', '.join(sorted(allowed))})")
            clean = {k: v for k, v in value.items() if k in allowed}
            if key == "design" and "points" in clean and clean["points"] is not None:
                clean["points"] = tuple(tuple(float(c) for c in p) for p in clean["points"])
            kwargs[key] = sub(**clean)
        if problems_:
            raise ParameterError("\n".join(problems_))
        return cls(**kwargs)

    @property
    def contact_update_mode(self) -> str:
        """The contact update a run uses: ``sim.contact_update`` with ``"auto"`` resolved.

        ``"auto"`` is ``"event"`` for every beam kind. On the report's robot (which hops, exact
        Table 4.1 geometry) the step update misses the 1 % rule at the default 1 ms on the rigid
        chain while event meets it up to 2.5 ms at a similar cost; the ANCF beam's step update is
        off by more (bench/RESULTS.md, section "Step size and contact update").
        """
        mode = self.sim.contact_update
        if mode == "auto":
            return "event"
        return mode

    def replace(self, **groups: dict[str, Any]) -> HopperParams:
        """Copy with some fields of some groups changed: ``p.replace(design={"width": 0.04})``."""
        new = {name: replace(getattr(self, name), **chg) for name, chg in groups.items()}
        return replace(self, **new)


#: group name → its dataclass, in the order of :class:`HopperParams`
GROUP_CLASSES: dict[str, type] = {f.name: f.default_factory for f in fields(HopperParams)}


def parameter_facts() -> dict[str, tuple[Any, Fact]]:
    """``"group.field"`` → (the dataclass field, its :class:`Fact`) of every parameter."""
    return {f"{group}.{f.name}": (f, fact_of(f))
            for group, cls in GROUP_CLASSES.items() for f in fields(cls)}
