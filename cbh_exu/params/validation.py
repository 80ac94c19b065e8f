"""Validation of a parameter set: :func:`problems` (key by key, then :func:`physical_problems`).

Validation follows fmpy's style: :func:`problems` returns a list of human-readable problems (empty
when the parameters are fine) and :func:`validate` raises :class:`ParameterError` with all of them.
The ranges of the numbers and their units are the fields' facts (:mod:`cbh_exu.params.facts`);
what a range cannot say (which shape uses which key, even N, the choices' own words, a robot that
cannot be) is written here.
"""

from __future__ import annotations

import functools
import math
from typing import Any

from .facts import fact_of, range_problem
from .groups import (
    CONTACT_BACKENDS,
    CONTACT_UPDATES,
    FOOT_INERTIA_MODELS,
    FORMULATIONS,
    MATERIALS,
    ROBOT_KINDS,
    SHAPES,
    BeamModel,
    Contact,
    Design,
    Head,
    HopperParams,
    ParameterError,
    Sim,
)


def _check(out: list[str], group: str, node: Any, name: str, *, integer: bool = False,
           lo_ok: bool = False, why: str = "") -> None:
    """Append the problem of ``group.name`` against its fact's range (None for an optional
    field that is unset: nothing to check)."""
    value = getattr(node, name)
    f = type(node).__dataclass_fields__[name]
    if value is None and f.default is None:
        return
    msg = range_problem(f"{group}.{name}", value, fact_of(f), integer=integer, lo_ok=lo_ok,
                        why=why)
    if msg:
        out.append(msg)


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
    for key in ("thickness", "width", "omega"):
        _check(out, "design", d, key)
    if d.shape == "ellipse":
        _check(out, "design", d, "depth")
        _check(out, "design", d, "height")
    elif d.shape == "circle":
        _check(out, "design", d, "radius")
    elif d.shape in ("ellipse_trim", "triangle"):
        for key in ("total_length", "end_x", "end_z"):
            _check(out, "design", d, key)
        chord = math.hypot(d.end_x, d.end_z) if all(
            isinstance(v, (int, float)) for v in (d.end_x, d.end_z)) else float("nan")
        if isinstance(d.total_length, (int, float)) and not d.total_length > chord:
            out.append(f"design.total_length must exceed the chord |(end_x, end_z)| = {chord:.4g} m"
                       f" (got {d.total_length!r})")
    elif d.shape == "polyline" and len(d.points) < 2:
        out.append("design.points needs at least 2 points [[x, z], ...] in m for shape polyline")
    for key in ("offset_angle", "youngs_modulus", "density", "yield_strength", "poisson_ratio",
                "clamp_yaw"):
        _check(out, "design", d, key)
    _check(out, "design", d, "head_n_chords", integer=True,
           why="the head is the last of that many equal chords of the centre curve")

    f = p.foot
    for key in ("length_L", "width_W", "mass_M"):
        _check(out, "foot", f, key)
    if f.pitch_inertia_model not in FOOT_INERTIA_MODELS:
        out.append(f"foot.pitch_inertia_model '{f.pitch_inertia_model}' is unknown"
                   f" (allowed: {', '.join(FOOT_INERTIA_MODELS)})")

    h = p.head
    for key in ("mass_top_M", "rotor_mass_m", "link_mass_m", "rotor_radius_r", "gain_k_ctrl"):
        _check(out, "head", h, key)
    if h.direction not in fact_of(Head.__dataclass_fields__["direction"]).choices:
        out.append(f"head.direction must be +1 (CCW) or -1 (CW) (got {h.direction!r})")
    _check(out, "head", h, "initial_speed")
    _check(out, "head", h, "initial_angle")
    _check(out, "head", h, "rotor_offset_y")

    c = p.contact
    for key in ("mu_slide", "mu_stick", "k_z", "d_z", "k_xy", "d_xy", "stickyness"):
        # k_z = 0 passes here: physical_problems refuses it with the k_z that would carry
        _check(out, "contact", c, key, lo_ok=key == "k_z")
    points = fact_of(Contact.__dataclass_fields__["points"])
    if c.points not in points.choices:
        out.append(f"contact.points must be {points.range_text()} (got {c.points!r})")
    if c.backend not in CONTACT_BACKENDS:
        out.append(f"contact.backend '{c.backend}' is unknown"
                   f" (allowed: {', '.join(CONTACT_BACKENDS)})")

    b = p.beam
    from ..beams.registry import (  # the registry: one place for beam kinds
        CONSTRAINED_KINDS,
        beam_kinds,
        has_joint_constraints,
    )

    if b.kind not in beam_kinds():
        out.append(f"beam.kind '{b.kind}' is unknown (allowed: {', '.join(beam_kinds())})")
    n_bad = len(out)
    _check(out, "beam", b, "n_elements", integer=True,
           why="N counts the head, the beam has N - 1 elastic elements")
    if len(out) == n_bad and d.shape in ("ellipse", "circle", "ellipse_trim", "triangle") \
            and b.n_elements % 2:
        out.append(f"beam.n_elements must be even for shape {d.shape} (got {b.n_elements});"
                   " the report discretizes these shapes with a pair number of elements")
    _check(out, "beam", b, "joint_damping_d")
    if b.formulation not in FORMULATIONS:
        out.append(f"beam.formulation '{b.formulation}' is unknown"
                   f" (allowed: {', '.join(FORMULATIONS)})")

    r = p.robot
    out += robot_problems(p)

    s = p.sim
    spatial = r.kind == "spatial"
    constrained = has_joint_constraints(b.kind, b.formulation)
    rho = s.spectral_radius if isinstance(s.spectral_radius, (int, float)) else None
    if spatial and rho is not None and rho > SPATIAL_MAX_SPECTRAL_RADIUS:
        out.append(f"sim.spectral_radius must be <= {SPATIAL_MAX_SPECTRAL_RADIUS:g} with"
                   f" robot.kind=spatial (got {rho!r}): Lie-group generalized-alpha with its"
                   " spherical and revolute joints needs numerical damping (it diverged from"
                   " 0.95 on)")
    elif constrained and rho is not None and rho >= 1:
        kinds = " or ".join(f"beam={k}" for k in sorted(CONSTRAINED_KINDS))
        out.append(f"sim.spectral_radius must be < 1 with beam.formulation=bodies or {kinds}"
                   f" (got {s.spectral_radius!r}): generalized-alpha needs numerical damping for"
                   " their joint constraints; use beam.formulation=tree for rho_inf = 1")
    _check(out, "sim", s, "t_end")
    _check(out, "sim", s, "dt")
    if isinstance(s.dt, (int, float)) and isinstance(s.t_end, (int, float)) and s.dt > s.t_end:
        out.append(f"sim.dt ({s.dt} s) must not exceed sim.t_end ({s.t_end} s)")
    for key in ("spectral_radius", "newton_rel_tol", "newton_abs_tol"):
        _check(out, "sim", s, key)
    _check(out, "sim", s, "newton_max_iter", integer=True)
    # g = 0 passes here: physical_problems refuses it with the reason
    _check(out, "sim", s, "gravity_g", lo_ok=True)
    _check(out, "sim", s, "speed_window")
    _check(out, "sim", s, "record_every", integer=True)
    if s.contact_update not in CONTACT_UPDATES:
        out.append(f"sim.contact_update {s.contact_update!r} is unknown"
                   f" (allowed: {', '.join(CONTACT_UPDATES)})")
    if physical and not out:  # the physics of a set that is valid key by key
        out += physical_problems(p)
    return out


#: [-] largest ``sim.spectral_radius`` the spatial robot takes: Exudyn's Lie-group
#: generalized-alpha with index-3 joints diverged for ρ∞ >= 0.95 (an undamped free flight of the
#: robot with its rotor off the mid-plane blew up within 0.5 s at 0.95, 0.17 s at 0.99; a single
#: spherical pendulum at 0.99) and ran at 0.9 (energy error 2e-7 J in 1 s at dt = 5e-4)
SPATIAL_MAX_SPECTRAL_RADIUS = 0.9

#: the parameters that perturb the spatial robot's mirror symmetry (lateral perturbations): the
#: planar robot, which has no lateral coordinate, refuses nonzero values
LATERAL_KEYS: tuple[tuple[str, str], ...] = (
    ("head", "rotor_offset_y"), ("design", "clamp_yaw"), ("robot", "initial_roll"),
    ("robot", "initial_yaw"))


def robot_problems(p: HopperParams) -> list[str]:
    """The ``robot`` group's problems: its kind and start, the lateral perturbations the planar
    robot cannot take, and what the spatial robot needs (a chain beam, a Poisson's ratio)."""
    out: list[str] = []
    r = p.robot
    if r.kind not in ROBOT_KINDS:
        out.append(f"robot.kind '{r.kind}' is unknown (allowed: {', '.join(ROBOT_KINDS)})")
        return out
    _check(out, "robot", r, "initial_roll")
    _check(out, "robot", r, "initial_yaw")
    if r.kind == "planar":
        for group, key in LATERAL_KEYS:
            value = getattr(getattr(p, group), key)
            if isinstance(value, (int, float)) and value != 0:
                unit = fact_of(type(getattr(p, group)).__dataclass_fields__[key]).unit
                out.append(f"{group}.{key} = {value!r} {unit} needs robot.kind=spatial: the"
                           " planar robot has no lateral coordinate")
        return out
    from ..beams.registry import CHAIN_BEAMS

    if p.beam.kind not in CHAIN_BEAMS:
        out.append(f"robot.kind=spatial needs a chain beam (beam.kind {' or '.join(CHAIN_BEAMS)};"
                   f" got {p.beam.kind!r})")
    if not math.isfinite(p.design.nu):
        out.append("robot.kind=spatial with a custom design.material needs design.poisson_ratio"
                   " (its torsion springs G*J/l, G = E/(2 (1 + nu)))")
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
#: softer grounds, it does not promise a hop (what softer grounds do to the gait: bench/RESULTS.md,
#: section "Ground stiffness and sinkage").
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

    from ..beams.chain import discretize_design
    from ..beams.layout import design_layout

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
