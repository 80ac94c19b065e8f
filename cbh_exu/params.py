"""Typed, validated parameters of a curved-beam hopper simulation.

Every number here is in SI units. The report's symbol stands next to each field so that a reader can
map the code to ``cbh-report.txt`` (chapter 2, Tables 2.1-2.5, Table 4.1). Configs (Hydra, FMU
parameters, notebooks) are turned into these objects at the edge; the physics modules only ever
see them.

Validation follows fmpy's style: :func:`problems` returns a list of human-readable problems (empty
when the parameters are fine) and :func:`validate` raises :class:`ParameterError` with all of them.

Report ambiguities decided here
-------------------------------
- ``design.depth`` is the report's "depth of the beam shape a/2": the ellipse's horizontal
  semi-axis. ``design.height`` is the report's "height b": the full height of the beam shape, i.e.
  twice the ellipse's vertical semi-axis.
- Table 4.1's depth 0.15 m and height 0.3 m are rounded: ``current_param.m`` (appendix D.5.1)
  builds the shape from ``.3032/2``, so the defaults are depth 0.1516 m and height 0.3032 m (a
  semicircle of radius 0.1516 m). See README "Reading the report".
- The foot's pitch inertia is read in the report simulation's y-up frame (see :class:`Foot`).
- The head (the report's top element, carrying M_top) is a part of the design: the last of the
  ``design.head_n_chords`` = 16 equal chords of the centre curve, whatever the beam model
  (see :mod:`cbh_exu.beams.layout`).
- Table 2.5 prints k_z, d_z, k_xy, d_xy with rotational units ([Nm/rad], [Nm/(rad/s)]); they act on
  displacements, so they are read as N/m and N·s/m, per foot corner.
- The head mass M_top is distributed uniformly on the top beam element, in addition to that
  element's own beam mass (Table 2.4 gives it the inertia M_top·l_elem²/12 of that element).
"""

from __future__ import annotations

import functools
import math
from dataclasses import asdict, dataclass, field, fields, replace
from typing import Any

SHAPES = ("ellipse", "circle", "ellipse_trim", "triangle", "polyline")
CONTACT_BACKENDS = ("python", "symbolic")
FORMULATIONS = ("tree", "bodies")
CONTACT_UPDATES = ("auto", "step", "event")


class ParameterError(ValueError):
    """Raised for invalid parameters; the message lists every problem, one per line."""


@dataclass(frozen=True)
class Material:
    """Beam material: Young's modulus E [Pa], density ρ [kg/m³] and yield strength σ_y [Pa]."""

    name: str
    youngs_modulus_E: float
    density_rho: float
    yield_strength_sigma_y: float  # 0.2 % offset tensile yield strength [Pa]


#: The report's materials (appendix D.5.1: E and ρ; aluminium is the default, section 2.1.4).
#: The report gives no yield strengths (its conclusion asks for a plastic-deformation check);
#: σ_y are the minimum specified values of common grades with the report's E and ρ:
#: aluminium 6061-T6 sheet 0.021-0.249 in thick, F_ty = 35 ksi = 241 MPa (ASTM B209 /
#: Aluminum Association mechanical property limits; typical 276 MPa); structural steel
#: ASTM A36, F_y = 36 ksi = 248 MPa (ASTM A36/A36M). A spring-steel or 7075 beam yields far
#: higher: set design.yield_strength.
MATERIALS: dict[str, Material] = {
    "aluminium": Material("aluminium", 69e9, 2.7e3, 241e6),
    "steel": Material("steel", 200e9, 7.8e3, 248e6),
}


@dataclass(frozen=True)
class Design:
    """The optimized design parameters (Table 4.1) and the beam's shape and material.

    ========================  =================  ===========  ===============================
    field                     report symbol      unit         note
    ========================  =================  ===========  ===============================
    shape                     params.shape       --           ellipse, circle, ellipse_trim, ...
    depth                     a/2                m            horizontal semi-axis (ellipse)
    height                    b                  m            full height of the beam shape
    thickness                 t                  m            beam thickness (bending)
    width                     w                  m            beam width (out of plane)
    omega                     ω_rot              rad/s        commanded rotor speed ω_des
    offset_angle              Alpha_offs         rad          beam angle at the foot, + = CCW
    material                  material           --           aluminium or steel, or custom
    youngs_modulus            E                  Pa           overrides the material's E
    density                   ρ                  kg/m³        overrides the material's ρ
    yield_strength            σ_y                Pa           overrides the material's σ_y
    radius                    R                  m            circle only
    total_length              N·l_elem           m            ellipse_trim / triangle
    end_x, end_z              x_trim, y_trim     m            ellipse_trim / triangle end point
    points                    --                 m            polyline: [[x, z], ...]
    head_n_chords             N (for the head)   --           the head is the last of this many
                                                              equal chords of the centre curve
    ========================  =================  ===========  ===============================
    """

    shape: str = "ellipse"
    depth: float = 0.1516
    height: float = 0.3032
    thickness: float = 1.1e-3
    width: float = 30e-3
    omega: float = 19.45
    offset_angle: float = 0.0
    material: str = "aluminium"
    youngs_modulus: float | None = None
    density: float | None = None
    yield_strength: float | None = None
    radius: float = 0.15
    total_length: float = 0.5
    end_x: float = 0.0
    end_z: float = 0.30
    points: tuple[tuple[float, float], ...] = ()
    head_n_chords: int = 16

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
    def second_moment_I(self) -> float:
        """Area moment of inertia of the cross-section w·t³/12 [m⁴]."""
        return self.width * self.thickness**3 / 12.0

    def curve_params(self) -> dict[str, Any]:
        """The keyword arguments of :func:`cbh_exu.geometry.make_curve` for this shape."""
        if self.shape == "ellipse":
            return {"depth": self.depth, "height": self.height}
        if self.shape == "circle":
            return {"radius": self.radius}
        if self.shape in ("ellipse_trim", "triangle"):
            return {"total_length": self.total_length, "end_x": self.end_x, "end_z": self.end_z}
        return {"points": self.points}


FOOT_INERTIA_MODELS = ("report_simulation", "thin_plate")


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

    length_L: float = 0.275  # L_foot [m], along x (running direction)
    width_W: float = 0.248  # W_foot [m], along y (out of plane)
    mass_M: float = 0.073  # M_foot [kg]
    pitch_inertia_model: str = "report_simulation"  # report_simulation | thin_plate

    @property
    def pitch_inertia(self) -> float:
        """I_foot about the lateral axis [kg·m²], see ``pitch_inertia_model``."""
        if self.pitch_inertia_model == "thin_plate":
            return self.mass_M * self.length_L**2 / 12.0
        return self.mass_M * (self.length_L**2 + self.width_W**2) / 12.0


@dataclass(frozen=True)
class Head:
    """Head (top mass) and the eccentric rotor with its speed controller (Table 2.4, 2.1.4).

    The rotor turns about the lateral axis through the middle of the top element, driven by
    T = k_ctrl·(ω_des − ω) where ω is its speed relative to the head (what a motor encoder
    measures). ``direction`` = +1 spins it counter-clockwise in the (x right, z up) view.
    """

    mass_top_M: float = 0.088  # M_top [kg]
    rotor_mass_m: float = 0.0334  # M_rot [kg], point mass at r_rot
    link_mass_m: float = 0.008  # M_link [kg], uniform rod from the axis to r_rot
    rotor_radius_r: float = 0.035  # r_rot [m]
    gain_k_ctrl: float = 0.1  # k_ctrl [N·m·s/rad]
    direction: int = -1  # sense of rotation: +1 CCW, -1 CW (see docs: CW hops forward, +x)
    initial_speed: float = 0.0  # rotor speed at t = 0 relative to the head [rad/s]
    initial_angle: float = 0.0  # rotor angle at t = 0, from the top element's axis [rad]


@dataclass(frozen=True)
class Contact:
    """Ground contact law (section 2.1.5, Table 2.5); values are per foot corner.

    ``points`` = 2 models the four corners as two contact points (front, back) carrying two corners
    each, which is exact in the plane; ``points`` = 4 models every corner separately.
    """

    mu_slide: float = 0.4  # μ_slide [-]
    mu_stick: float = 0.5  # μ_stick [-]
    k_z: float = 140.0  # k_z [N/m]
    d_z: float = 15.0  # d_z [N·s/m]
    k_xy: float = 20.0  # k_xy [N/m]
    d_xy: float = 8.0  # d_xy [N·s/m]
    stickyness: float = 1e-4  # stickynessVal [m]
    points: int = 2
    backend: str = "python"  # python: Python user function; symbolic: C++ evaluated


@dataclass(frozen=True)
class BeamModel:
    """How the curved beam is discretized (section 2.1.3)."""

    kind: str = "rigid_chain"
    # N, counted as the report counts its chain: the rigid head (fixed by the design, see
    # Design.head_n_chords) is the N-th element; the elastic beam has N - 1 elements
    n_elements: int = 16  # N
    joint_damping_d: float = 0.003  # d_elem [N·m·s/rad]
    # chain models' assembly: "bodies" (rigid bodies + revolute joints, redundant coordinates,
    # robot_bodies.py; ~1.5x faster: analytic joint Jacobians, constant mass matrix) or "tree"
    # (one minimal-coordinate ObjectKinematicTree, robot.py); the same equations of motion
    # (tests/test_robot_bodies.py). Ignored for ancf (always bodies).
    formulation: str = "bodies"


@dataclass(frozen=True)
class Sim:
    """Time integration (implicit generalized-α at a fixed step, see simulation.py)."""

    t_end: float = 10.0  # [s]
    dt: float = 1e-3  # fixed step [s]
    spectral_radius: float = 0.8  # ρ_∞ of generalized-α (numerical damping of high modes)
    newton_rel_tol: float = 1e-4  # relative Newton tolerance (speed moves < 0.15 % vs 1e-8)
    newton_abs_tol: float = 1e-7  # absolute residual tolerance, |r|/n_coords [N] (~4e-8 weights)
    newton_max_iter: int = 25
    gravity_g: float = 9.81  # [m/s²]
    speed_window: float = 8.0  # speed = distance over the last `speed_window` seconds [s]
    record_every: int = 1  # trajectory sample every n steps
    # where the contact state advances (see simulation.py): "step" = once after each accepted
    # step (a switch acts from the next step on); "event" = event-consistent steps (a step whose
    # end state switches the contact force is re-solved with the new state; every beam kind);
    # "auto" = event for every beam kind (HopperParams.contact_update_mode)
    contact_update: str = "auto"


@dataclass(frozen=True)
class HopperParams:
    """Everything a single simulation needs."""

    design: Design = field(default_factory=Design)
    foot: Foot = field(default_factory=Foot)
    head: Head = field(default_factory=Head)
    contact: Contact = field(default_factory=Contact)
    beam: BeamModel = field(default_factory=BeamModel)
    sim: Sim = field(default_factory=Sim)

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
        sub_classes = {"design": Design, "foot": Foot, "head": Head, "contact": Contact,
                       "beam": BeamModel, "sim": Sim}
        for key, value in (data or {}).items():
            if key not in groups:
                problems_.append(f"unknown group '{key}' (allowed: {', '.join(groups)})")
                continue
            sub = sub_classes[key]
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
        Table 4.1 geometry) the step update is 2.2 % slow at the default 1 ms on the rigid chain
        (5 % at 2 ms) while event stays within 0.6 % up to 2.5 ms at a similar cost; the ANCF
        beam's step update is off by more (bench/RESULTS.md).
        """
        mode = self.sim.contact_update
        if mode == "auto":
            return "event"
        return mode

    def replace(self, **groups: dict[str, Any]) -> HopperParams:
        """Copy with some fields of some groups changed: ``p.replace(design={"width": 0.04})``."""
        new = {name: replace(getattr(self, name), **chg) for name, chg in groups.items()}
        return replace(self, **new)


def _positive(problems_: list[str], key: str, value: Any, unit: str) -> None:
    if not isinstance(value, (int, float)) or not math.isfinite(value) or value <= 0:
        problems_.append(f"{key} must be a finite number > 0 {unit} (got {value!r})")


def _non_negative(problems_: list[str], key: str, value: Any, unit: str) -> None:
    if not isinstance(value, (int, float)) or not math.isfinite(value) or value < 0:
        problems_.append(f"{key} must be a finite number >= 0 {unit} (got {value!r})")


def _finite(problems_: list[str], key: str, value: Any, unit: str) -> None:
    if not isinstance(value, (int, float)) or not math.isfinite(value):
        problems_.append(f"{key} must be a finite number {unit} (got {value!r})")


def problems(p: HopperParams, *, physical: bool = True) -> list[str]:
    """All problems of a parameter set, one sentence each naming the key; [] when valid.

    With ``physical`` (the default) a parameter set that is valid key by key is also checked for
    a robot that cannot be (:func:`physical_problems`: a design that starts inside the ground, a
    ground that cannot carry the robot, no gravity, a speed window longer than the run).
    ``physical=False`` is for analyses of such systems on purpose (free flight without ground in
    tests, the clamped structure without gravity).
    """
    out: list[str] = []
    d = p.design
    if d.shape not in SHAPES:
        out.append(f"design.shape '{d.shape}' is unknown (allowed: {', '.join(SHAPES)})")
    if d.material not in MATERIALS and (d.youngs_modulus is None or d.density is None):
        out.append(f"design.material '{d.material}' is unknown (allowed: {', '.join(MATERIALS)};"
                   " or set design.youngs_modulus and design.density)")
    for key, unit in (("thickness", "[m]"), ("width", "[m]"), ("omega", "[rad/s]")):
        _positive(out, f"design.{key}", getattr(d, key), unit)
    if d.shape == "ellipse":
        _positive(out, "design.depth", d.depth, "[m]")
        _positive(out, "design.height", d.height, "[m]")
    elif d.shape == "circle":
        _positive(out, "design.radius", d.radius, "[m]")
    elif d.shape in ("ellipse_trim", "triangle"):
        _positive(out, "design.total_length", d.total_length, "[m]")
        _finite(out, "design.end_x", d.end_x, "[m]")
        _finite(out, "design.end_z", d.end_z, "[m]")
        chord = math.hypot(d.end_x, d.end_z) if all(
            isinstance(v, (int, float)) for v in (d.end_x, d.end_z)) else float("nan")
        if isinstance(d.total_length, (int, float)) and not d.total_length > chord:
            out.append(f"design.total_length must exceed the chord |(end_x, end_z)| = {chord:.4g} m"
                       f" (got {d.total_length!r})")
    elif d.shape == "polyline" and len(d.points) < 2:
        out.append("design.points needs at least 2 points [[x, z], ...] in m for shape polyline")
    _finite(out, "design.offset_angle", d.offset_angle, "[rad]")
    if d.youngs_modulus is not None:
        _positive(out, "design.youngs_modulus", d.youngs_modulus, "[Pa]")
    if d.density is not None:
        _positive(out, "design.density", d.density, "[kg/m^3]")
    if d.yield_strength is not None:
        _positive(out, "design.yield_strength", d.yield_strength, "[Pa]")

    if not isinstance(d.head_n_chords, int) or isinstance(d.head_n_chords, bool) \
            or d.head_n_chords < 2:
        out.append(f"design.head_n_chords must be an integer >= 2 (got {d.head_n_chords!r}):"
                   " the head is the last of that many equal chords of the centre curve")

    f = p.foot
    for key in ("length_L", "width_W", "mass_M"):
        _positive(out, f"foot.{key}", getattr(f, key), "")
    if f.pitch_inertia_model not in FOOT_INERTIA_MODELS:
        out.append(f"foot.pitch_inertia_model '{f.pitch_inertia_model}' is unknown"
                   f" (allowed: {', '.join(FOOT_INERTIA_MODELS)})")

    h = p.head
    _positive(out, "head.mass_top_M", h.mass_top_M, "[kg]")
    _non_negative(out, "head.rotor_mass_m", h.rotor_mass_m, "[kg]")
    _non_negative(out, "head.link_mass_m", h.link_mass_m, "[kg]")
    _positive(out, "head.rotor_radius_r", h.rotor_radius_r, "[m]")
    _non_negative(out, "head.gain_k_ctrl", h.gain_k_ctrl, "[N m s/rad]")
    if h.direction not in (1, -1):
        out.append(f"head.direction must be +1 (CCW) or -1 (CW) (got {h.direction!r})")
    _finite(out, "head.initial_speed", h.initial_speed, "[rad/s]")
    _finite(out, "head.initial_angle", h.initial_angle, "[rad]")

    c = p.contact
    for key in ("mu_slide", "mu_stick", "k_z", "d_z", "k_xy", "d_xy", "stickyness"):
        _non_negative(out, f"contact.{key}", getattr(c, key), "")
    if c.points not in (2, 4):
        out.append(f"contact.points must be 2 or 4 (got {c.points!r})")
    if c.backend not in CONTACT_BACKENDS:
        out.append(f"contact.backend '{c.backend}' is unknown"
                   f" (allowed: {', '.join(CONTACT_BACKENDS)})")

    b = p.beam
    from .beams.registry import beam_kinds  # the registry: one place for beam kinds

    if b.kind not in beam_kinds():
        out.append(f"beam.kind '{b.kind}' is unknown (allowed: {', '.join(beam_kinds())})")
    if not isinstance(b.n_elements, int) or b.n_elements < 2:
        out.append(f"beam.n_elements must be an integer >= 2 (got {b.n_elements!r}): N counts"
                   " the head, the beam has N - 1 elastic elements")
    elif d.shape in ("ellipse", "circle", "ellipse_trim", "triangle") and b.n_elements % 2:
        out.append(f"beam.n_elements must be even for shape {d.shape} (got {b.n_elements});"
                   " the report discretizes these shapes with a pair number of elements")
    _non_negative(out, "beam.joint_damping_d", b.joint_damping_d, "[N m s/rad]")
    if b.formulation not in FORMULATIONS:
        out.append(f"beam.formulation '{b.formulation}' is unknown"
                   f" (allowed: {', '.join(FORMULATIONS)})")

    s = p.sim
    constrained = b.kind == "ancf" or b.formulation == "bodies"
    if constrained and isinstance(s.spectral_radius, (int, float)) and s.spectral_radius >= 1:
        out.append(f"sim.spectral_radius must be < 1 with beam.formulation=bodies or beam=ancf"
                   f" (got {s.spectral_radius!r}): generalized-alpha needs numerical damping for"
                   " their joint constraints; use beam.formulation=tree for rho_inf = 1")
    _positive(out, "sim.t_end", s.t_end, "[s]")
    _positive(out, "sim.dt", s.dt, "[s]")
    if isinstance(s.dt, (int, float)) and isinstance(s.t_end, (int, float)) and s.dt > s.t_end:
        out.append(f"sim.dt ({s.dt} s) must not exceed sim.t_end ({s.t_end} s)")
    if not isinstance(s.spectral_radius, (int, float)) or not 0 <= s.spectral_radius <= 1:
        out.append(f"sim.spectral_radius must be in [0, 1] (got {s.spectral_radius!r})")
    _positive(out, "sim.newton_rel_tol", s.newton_rel_tol, "")
    _positive(out, "sim.newton_abs_tol", s.newton_abs_tol, "[N]")
    if not isinstance(s.newton_max_iter, int) or s.newton_max_iter < 1:
        out.append(f"sim.newton_max_iter must be an integer >= 1 (got {s.newton_max_iter!r})")
    _non_negative(out, "sim.gravity_g", s.gravity_g, "[m/s^2]")
    _positive(out, "sim.speed_window", s.speed_window, "[s]")
    if not isinstance(s.record_every, int) or s.record_every < 1:
        out.append(f"sim.record_every must be an integer >= 1 (got {s.record_every!r})")
    if s.contact_update not in CONTACT_UPDATES:
        out.append(f"sim.contact_update {s.contact_update!r} is unknown"
                   f" (allowed: {', '.join(CONTACT_UPDATES)})")
    if physical and not out:  # the physics of a set that is valid key by key
        out += physical_problems(p)
    return out


def validate(p: HopperParams, *, physical: bool = True) -> HopperParams:
    """Return ``p`` unchanged, or raise :class:`ParameterError` listing every problem."""
    found = problems(p, physical=physical)
    if found:
        raise ParameterError("; ".join(found))
    return p


# ------------------------------------------------------------------------------------------------
# a robot that cannot be

#: [m] numerical tolerance of "below the ground" for the undeformed geometry (the report's
#: OffsAngle.m sweep ends exactly where the first joint reaches z = 0: that end is allowed)
GROUND_TOL = 1e-9
#: foot corners that carry the robot's weight (the plane's two contact points carry two each)
FOOT_CORNERS = 4
#: [-] largest static sinkage of the foot m·g/(4·k_z) as a fraction of the head's initial height.
#: The model measures everything from the undeformed ground z = 0 (a fall is the head at
#: z <= 0, a hop a foot edge above it) and has no contact between beam and ground, so the foot must
#: rest near that surface. Table 2.5's k_z = 140 N/m sinks the Table 4.1 robot (0.245 kg) by
#: 4.3 mm, 1.4 % of its head height 0.30 m; the bound 5 % (15 mm: k_z >= 40 N/m) leaves room for
#: softer grounds, it does not promise a hop. Measured (Table 4.1 at ω = 20 rad/s, 2.5 ms event
#: steps, 10 s): a 1:1 hop at 4.3 mm, a shuffle (no lift of 5 mm) from 8.6 mm of sinkage on
#: (k_z <= 70 N/m), a fall from 120 mm on (k_z <= 5 N/m); with k_z = 0 the foot sinks without
#: end (-0.07 m after 3 s) while the run "succeeds".
MAX_SINKAGE_FRACTION = 0.05


def _undeformed(d: Design, n_elements: int) -> tuple[Any, float]:
    """Joint positions (N+1, 2) [m] of the undeformed robot's beam, foot to head end (offset
    applied), and the beam's length [m] (elastic chords plus the head chord).

    The chains' equal-chord joints of the elastic curve plus the head's end
    (:mod:`cbh_exu.beams.layout`: the head is the last of ``design.head_n_chords`` chords); the
    ANCF beam's nodes lie at equal arc length on the same curve (the same points on a circle,
    within a fraction of a millimetre on the report's ellipses). Cached: a run validates its
    parameters several times.
    """
    try:
        return _undeformed_cached(d, n_elements)
    except TypeError:  # unhashable field (a list instead of a tuple): not cached
        return _undeformed_cached.__wrapped__(d, n_elements)


@functools.lru_cache(maxsize=256)
def _undeformed_cached(d: Design, n_elements: int) -> tuple[Any, float]:
    import numpy as np

    from .beams.chain import discretize_design
    from .beams.layout import design_layout

    p = HopperParams(design=d, beam=BeamModel(n_elements=n_elements))
    layout = design_layout(p)
    disc = discretize_design(p, layout)
    nodes = np.vstack([disc.nodes, layout.head_end])
    return nodes, (n_elements - 1) * disc.element_length + layout.head_length


def _offset_range(nodes: Any, offset: float) -> tuple[float, float] | None:
    """The offset angles [rad] that keep every joint (not the foot's) at z >= 0, or None.

    A rotation about the foot keeps each joint's distance and adds to its polar angle θ_k, so
    joint k stays above the ground for offsets in the half-circle [-θ_k, π - θ_k] (mod 2π);
    half-circles meet in one arc, found on the real line once every start lies within π of the
    first one. Returned with its middle in (-π, π].
    """
    import numpy as np

    theta = np.arctan2(nodes[1:, 1], nodes[1:, 0]) - offset  # polar angles, unrotated joints
    a = -theta
    a = a[0] + (a - a[0] + np.pi) % (2 * np.pi) - np.pi  # starts within π of the first
    lo, hi = float(np.max(a)), float(np.min(a) + np.pi)
    if lo > hi:
        return None
    shift = 2 * np.pi * np.round(0.5 * (lo + hi) / (2 * np.pi))
    return lo - shift, hi - shift


def physical_problems(p: HopperParams) -> list[str]:
    """Parameters valid key by key that make a robot that cannot be (one sentence each).

    - a design that starts inside the ground: a joint of the undeformed beam below z = 0, or
      the head (either end of the top element, what the fall check watches) at z <= 0;
    - a ground that cannot carry the robot: static sinkage m·g/(4·k_z) above
      :data:`MAX_SINKAGE_FRACTION` of the head's initial height;
    - no gravity: a hopper needs it to land again (and the cost of transport divides by m·g);
    - a speed window that does not fit the run (the speed would be measured over another one).
    Called by :func:`problems` once every key is valid on its own.
    """
    out: list[str] = []
    d, s, c = p.design, p.sim, p.contact
    n = p.beam.n_elements
    if not s.gravity_g > 0:
        out.append(f"sim.gravity_g must be > 0 [m/s^2] (got {s.gravity_g!r}): without gravity a"
                   " hopper never lands again, and the cost of transport divides by m*g")
    default_window = Sim.__dataclass_fields__["speed_window"].default
    if s.speed_window >= s.t_end and s.speed_window != default_window:
        out.append(f"sim.speed_window ({s.speed_window:g} s) must be shorter than sim.t_end"
                   f" ({s.t_end:g} s): the speed is the distance over the run's last"
                   f" speed_window seconds (runs shorter than the default {default_window:g} s"
                   " window use their last 80 %)")
    elif s.speed_window < s.dt * s.record_every:
        out.append(f"sim.speed_window ({s.speed_window:g} s) is shorter than one recorded sample"
                   f" (sim.dt * sim.record_every = {s.dt * s.record_every:g} s)")
    try:
        nodes, beam_length = _undeformed(d, n)
    except ValueError as exc:
        out.append(f"design.shape {d.shape} with beam.n_elements={n}: {exc}")
        return out
    z = nodes[:, 1]
    keys = "design.points" if d.shape == "polyline" else f"design.shape {d.shape}"
    k_low = 1 + int(min(range(n), key=lambda k: z[k + 1]))
    head_z = float(min(z[-2], z[-1]))
    if head_z <= GROUND_TOL or z[k_low] < -GROUND_TOL:
        where = (f"the head (top element end) at z = {head_z:.3g} m" if head_z <= GROUND_TOL
                 else f"beam joint {k_low} of {n} at z = {z[k_low]:.3g} m")
        rng = _offset_range(nodes, d.offset_angle)
        fix = (f"offsets in [{rng[0]:.4g}, {rng[1]:.4g}] rad keep it above the ground with"
               f" beam.n_elements = {n}" if rng else "no offset lifts it out")
        out.append(f"design starts inside the ground: {where} at t = 0 ({keys},"
                   f" design.offset_angle = {d.offset_angle:.4g} rad; {fix})")
    if out:
        return out
    mass = (p.foot.mass_M + d.rho * d.width * d.thickness * beam_length + p.head.mass_top_M
            + p.head.rotor_mass_m + p.head.link_mass_m)
    weight = mass * s.gravity_g
    head_height = 0.5 * float(z[-2] + z[-1])
    bound = MAX_SINKAGE_FRACTION * head_height
    sink = weight / (FOOT_CORNERS * c.k_z) if c.k_z > 0 else math.inf
    if c.k_z == 0:
        out.append(f"contact.k_z = 0 N/m cannot carry the robot: nothing holds its"
                   f" {mass:.3g} kg up, the foot sinks without end; use contact.k_z >="
                   f" {weight / (FOOT_CORNERS * bound):.3g} N/m (static sinkage at most"
                   f" {MAX_SINKAGE_FRACTION:.0%} of the head's height {head_height * 1e3:.0f} mm)")
    elif sink > bound:
        out.append(f"contact.k_z = {c.k_z:g} N/m cannot carry the robot: its {mass:.3g} kg would"
                   f" rest {sink * 1e3:.3g} mm deep in the ground (m*g/(4*k_z)), more than"
                   f" {MAX_SINKAGE_FRACTION:.0%} of the head's height {head_height * 1e3:.0f} mm;"
                   f" use contact.k_z >= {weight / (FOOT_CORNERS * bound):.3g} N/m")
    return out
