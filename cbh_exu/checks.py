"""Is this a robot that can be? The checks above the parameters' own facts.

:func:`problems` is the whole check of a parameter set, in four parts (one sentence each, naming
the key; [] when fine; :func:`validate` raises :class:`~cbh_exu.params.ParameterError` with all):

1. key by key (:func:`cbh_exu.params.problems`: every field against its facts);
2. the beam model: ``beam.kind`` is a registered kind (:mod:`cbh_exu.beams.registry`), and a kind
   with index-3 joint constraints needs numerical damping (ρ∞ < 1);
3. the size and resolution of a run: at most :data:`MAX_STEPS` time steps, :data:`MAX_ELEMENTS`
   beam elements (and head chords) and :data:`MAX_NEWTON_ITER` Newton iterations a step
   (:func:`size_problems`), so that a typo (``sim.dt=1e-12``, ``beam.n_elements=20000``) is
   refused in a line instead of hanging for days -- ``CBH_ALLOW_LARGE=1`` in the environment
   lifts these limits (:func:`allow_large`), and the study-size limit :data:`MAX_RUNS`
   (:func:`runs_problem`) with them; and a step that resolves what drives the run
   (:func:`resolution_problems`: the rotor's turn, the foot's bounce on the ground, a Newton
   tolerance below 1), not overridable: beyond them a run's numbers are the step's, not the
   robot's (``design.omega=2000`` at 1 ms is 3 steps a turn);
4. with ``physical`` (the default), a robot that cannot be (:func:`physical_problems`: a design
   that starts inside the ground (its beam, its head, its rotor's circle), a ground that cannot
   carry the robot, static friction below sliding friction, a stance band above the ground as
   high as a hop, no gravity, a speed window longer than the run, a Newton tolerance as large as
   the robot's weight). ``physical=False`` is for analyses of such systems on purpose (free
   flight without ground in tests, the clamped structure without gravity).

What is accepted on purpose (a value that is extreme but defines a robot and a run; the test
``tests/sim/test_input_surface.py`` lists each with its reason): a value whose run fails honestly (a
failed run with its reason, exit status 1: ``contact.d_z=1e12``, ``design.youngs_modulus=1e20``,
``head.gain_k_ctrl=1e9`` are beyond what Newton solves at the step), a robot that falls or does
not hop (``design.thickness=1e-9``, ``head.rotor_mass_m=0``, ``design.omega=1e-9``), angles
beyond 2π (periodic), a beam of negligible mass (``design.density=1e-9``: the head dominates).

This module sits above :mod:`cbh_exu.beams` because parts 2 and 3 need the beam registry and the
undeformed robot (its equal-chord joints); the parameters below know nothing of beams.
A validation is cached per parameter set (frozen, hashable): a run checks its parameters once
however many layers ask.
"""

from __future__ import annotations

import functools
import math
import os
from collections import OrderedDict
from typing import Any

import numpy as np

from .beams import registry as beam_registry
from .beams.chain import discretize_design
from .beams.layout import design_layout, robot_mass
from .params import BeamModel, Design, HopperParams, ParameterError, Sim
from .params import problems as key_problems

__all__ = ["ALLOW_LARGE_ENV", "FOOT_CORNERS", "GROUND_TOL", "MAX_ELEMENTS", "MAX_NEWTON_ITER",
           "MAX_RUNS", "MAX_SINKAGE_FRACTION", "MAX_STEPS", "MIN_STEPS_PER_PERIOD", "allow_large",
           "beam_problems", "physical_problems", "problems", "resolution_problems",
           "runs_problem", "size_problems", "validate"]

#: the environment variable that lifts the size limits (:data:`MAX_STEPS`, :data:`MAX_ELEMENTS`,
#: :data:`MAX_NEWTON_ITER`, :data:`MAX_RUNS`) for a user who really means a run or study that
#: large
ALLOW_LARGE_ENV = "CBH_ALLOW_LARGE"
#: [-] time steps sim.t_end / sim.dt of one run, at most: 1000 times the report's 10 s at 1 ms
#: (dt = 1e-6 s for 10 s). The limit is about an hour of one core for the default chain; 2e12
#: steps (``sim.dt=1e-12 sim.t_end=2``) would be years (costs per step: bench/RESULTS.md,
#: section "Nothing lost, round two").
MAX_STEPS = 10_000_000
#: [-] beam.n_elements (and design.head_n_chords) at most: 16 times the finest model any study or
#: test uses (64). At 1024 a 10 s run takes a minute or a few (the build seconds); beyond, the
#: build's time grows with the square of N (bench/RESULTS.md, section "Nothing lost, round
#: two"): 20000 elements would build for the better part of an hour, silently.
MAX_ELEMENTS = 1024
#: [-] sim.newton_max_iter at most: 40 times the default 25 (a step that has not converged by
#: then will not; 1e9 iterations of a failing step would hang the run)
MAX_NEWTON_ITER = 1000
#: [-] simulations of one study (points x starts), at most: hours on a few cores (the default
#: sensitivity study makes 896 runs); a typo like n=1000000000 (7.45 GiB for its eps values
#: alone) is refused before any planning.
MAX_RUNS = 10_000


def allow_large() -> bool:
    """True when ``CBH_ALLOW_LARGE`` is set (to anything but "" or "0"): no size limits."""
    return os.environ.get(ALLOW_LARGE_ENV, "") not in ("", "0")


def _lift() -> str:
    return f"set {ALLOW_LARGE_ENV}=1 in the environment to run it anyway"


def size_problems(p: HopperParams) -> list[str]:
    """A run too large to be meant (one sentence each, naming the key and the limit): more than
    :data:`MAX_STEPS` time steps or :data:`MAX_ELEMENTS` beam elements; [] with
    :func:`allow_large`. Called by :func:`problems` once every key is valid on its own."""
    if allow_large():
        return []
    out: list[str] = []
    s, n = p.sim, p.beam.n_elements
    steps = s.t_end / s.dt
    if steps > MAX_STEPS:
        out.append(f"sim.t_end / sim.dt = {s.t_end:g} s / {s.dt:g} s = {steps:.3g} time steps,"
                   f" more than the limit {MAX_STEPS:.0e} of one run (a larger sim.dt or a"
                   f" shorter sim.t_end; {_lift()})")
    if n > MAX_ELEMENTS:
        out.append(f"beam.n_elements = {n} is more than the limit {MAX_ELEMENTS} (16 times the"
                   f" finest model studied, 64; {_lift()})")
    if p.design.head_n_chords > MAX_ELEMENTS:  # the curve is cut into that many equal chords
        out.append(f"design.head_n_chords = {p.design.head_n_chords} is more than the limit"
                   f" {MAX_ELEMENTS} (the report's 16; {_lift()})")
    if s.newton_max_iter > MAX_NEWTON_ITER:
        out.append(f"sim.newton_max_iter = {s.newton_max_iter} is more than the limit"
                   f" {MAX_NEWTON_ITER} (the default 25; {_lift()})")
    return out


#: [-] time steps per period of the fastest motion a run is driven by, at least: the rotor's turn
#: (2π/(ω·dt): 323 at the defaults) and the foot's bounce on the ground (2π·sqrt(M_foot/(4·k_z))
#: / dt: 72 at the defaults, 18 at the 4 ms step of bench/bench_speed.py). Fewer steps cannot
#: follow the motion: the implicit integrator stays stable and returns numbers of its own
#: (contact.k_z = 1e12 "walked" backwards at 0.99 m/s, a foot of 1e-9 kg twice as fast).
MIN_STEPS_PER_PERIOD = 10


def resolution_problems(p: HopperParams) -> list[str]:
    """A time step that cannot resolve what drives the run (one sentence each, naming the keys
    and the step that would): fewer than :data:`MIN_STEPS_PER_PERIOD` steps per rotor turn
    (``design.omega`` or ``head.initial_speed``) or per bounce of the foot on its contact springs
    (``contact.k_z`` with ``foot.mass_M``); a relative Newton tolerance of 1 or more (it accepts
    any iterate). Called by :func:`problems` once every key is valid on its own."""
    out: list[str] = []
    s, d, h, c = p.sim, p.design, p.head, p.contact
    dt = s.dt
    key, w = max((("design.omega", abs(d.omega)), ("head.initial_speed", abs(h.initial_speed))),
                 key=lambda kv: kv[1])
    if w > 0 and 2 * math.pi / (w * dt) < MIN_STEPS_PER_PERIOD:
        out.append(f"{key} = {w:g} rad/s turns the rotor {w * dt:.3g} rad per step of sim.dt ="
                   f" {dt:g} s ({2 * math.pi / (w * dt):.3g} steps a turn, fewer than"
                   f" {MIN_STEPS_PER_PERIOD}): the step cannot follow the drive; use sim.dt <="
                   f" {2 * math.pi / (w * MIN_STEPS_PER_PERIOD):.3g} s")
    if c.k_z > 0 and p.foot.mass_M > 0:
        period = 2 * math.pi * math.sqrt(p.foot.mass_M / (FOOT_CORNERS * c.k_z))
        if period / dt < MIN_STEPS_PER_PERIOD:
            k_max = p.foot.mass_M * FOOT_CORNERS * (2 * math.pi / (MIN_STEPS_PER_PERIOD * dt))**2
            out.append(f"contact.k_z = {c.k_z:g} N/m with foot.mass_M = {p.foot.mass_M:g} kg: the"
                       f" foot's bounce on the ground (period 2*pi*sqrt(M_foot/(4*k_z)) ="
                       f" {period:.3g} s) spans {period / dt:.3g} steps of sim.dt = {dt:g} s,"
                       f" fewer than {MIN_STEPS_PER_PERIOD}: the step cannot follow it; use"
                       f" sim.dt <= {period / MIN_STEPS_PER_PERIOD:.3g} s or contact.k_z <="
                       f" {k_max:.3g} N/m")
    if s.newton_rel_tol >= 1:
        out.append(f"sim.newton_rel_tol must be < 1 (got {s.newton_rel_tol:g}): a relative"
                   " tolerance of 1 or more accepts any Newton iterate (the default 1e-4)")
    return out


def runs_problem(n_runs: int, what: str) -> str:
    """"" or one sentence when a study of ``n_runs`` simulations exceeds :data:`MAX_RUNS`
    (``what`` names the keys that make the count, e.g. ``"n = 1000000 points"``)."""
    if n_runs <= MAX_RUNS or allow_large():
        return ""
    return (f"{what} make {n_runs:.3g} simulations, more than the limit {MAX_RUNS} of one study"
            f" ({_lift()})")


def beam_problems(p: HopperParams) -> list[str]:
    """``beam.kind`` against the registry; ρ∞ < 1 for the kinds and formulations with joint
    constraints (generalized-α needs numerical damping for them); what the spatial robot needs
    (a chain beam, a Poisson's ratio for its torsion)."""
    out: list[str] = []
    b, s = p.beam, p.sim
    kinds = beam_registry.beam_kinds()
    if b.kind not in kinds:
        out.append(f"beam.kind '{b.kind}' is unknown (allowed: {', '.join(kinds)})")
        return out
    if p.robot.kind == "spatial":
        chains = beam_registry.chain_kinds()
        if b.kind not in chains:
            out.append(f"robot.kind=spatial needs a chain beam (beam.kind {' or '.join(chains)};"
                       f" got {b.kind!r})")
        if not math.isfinite(p.design.nu):
            out.append("robot.kind=spatial with a custom design.material needs"
                       " design.poisson_ratio (its torsion springs G*J/l, G = E/(2 (1 + nu)))")
        return out
    if beam_registry.has_joint_constraints(b.kind, b.formulation) and isinstance(
            s.spectral_radius, (int, float)) and s.spectral_radius >= 1:
        named = " or ".join(f"beam={k}" for k in sorted(beam_registry.constrained_kinds()))
        out.append(f"sim.spectral_radius must be < 1 with beam.formulation=bodies or {named}"
                   f" (got {s.spectral_radius!r}): generalized-alpha needs numerical damping for"
                   " their joint constraints; use beam.formulation=tree for rho_inf = 1")
    return out


def problems(p: HopperParams, *, physical: bool = True) -> list[str]:
    """Every problem of ``p`` (module docstring: keys, beam model, and with ``physical`` the
    robot itself); [] when it is a robot that can be simulated."""
    # keyed by the parameters' repr: 16 and 16.0 are equal (and hash alike) but only one is an
    # integer; a beam kind registered at run time changes the answers
    key = (repr(p), physical, beam_registry.beam_kinds(),
           beam_registry.constrained_kinds(), allow_large())
    found = _CACHE.get(key)
    if found is None:
        found = _CACHE[key] = tuple(_problems(p, physical))
        while len(_CACHE) > _CACHE_SIZE:
            _CACHE.popitem(last=False)
    return list(found)


_CACHE: OrderedDict[tuple[Any, ...], tuple[str, ...]] = OrderedDict()
_CACHE_SIZE = 512


def _problems(p: HopperParams, physical: bool) -> list[str]:
    out = key_problems(p)
    if not out:
        out += beam_problems(p)
    if not out:
        out += size_problems(p)
    if not out:
        out += resolution_problems(p)
    if physical and not out:  # the physics of a set that is valid key by key
        out += physical_problems(p)
    return out


def validate(p: HopperParams, *, physical: bool = True) -> HopperParams:
    """Return ``p`` unchanged, or raise :class:`ParameterError` listing every problem."""
    found = problems(p, physical=physical)
    if found:
        raise ParameterError("; ".join(found))
    return p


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
    applied), and the elastic beam's length [m] (its chords).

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
    p = HopperParams(design=d, beam=BeamModel(n_elements=n_elements))
    layout = design_layout(p)
    disc = discretize_design(p, layout)
    nodes = np.vstack([disc.nodes, layout.head_end])
    return nodes, (n_elements - 1) * disc.element_length


def _offset_range(nodes: Any, offset: float) -> tuple[float, float] | None:
    """The offset angles [rad] that keep every joint (not the foot's) at z >= 0, or None.

    A rotation about the foot keeps each joint's distance and adds to its polar angle θ_k, so
    joint k stays above the ground for offsets in the half-circle [-θ_k, π - θ_k] (mod 2π);
    half-circles meet in one arc, found on the real line once every start lies within π of the
    first one. Returned with its middle in (-π, π].
    """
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
    - a speed window that does not fit the run (the speed would be measured over another one);
    - static friction below sliding friction (``contact.mu_stick`` < ``contact.mu_slide``: dry
      friction holds at least what it slides with);
    - the rotor's circle reaching into the ground (``head.rotor_radius_r`` at least the head's
      height: the rotor mass, which has no contact, would swing through it);
    - a stance band (``contact.stickyness``) above :data:`MAX_SINKAGE_FRACTION` of the head's
      height: the foot's edges would stay on their tangential springs while in the air;
    - a Newton tolerance ``sim.newton_abs_tol`` [N] as large as the robot's weight on Earth
      (m · 9.81 m/s², whatever ``sim.gravity_g``: the scale of its forces): it would accept any
      iterate.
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
    if c.mu_stick < c.mu_slide:
        out.append(f"contact.mu_stick ({c.mu_stick:g}) must be >= contact.mu_slide"
                   f" ({c.mu_slide:g}): dry friction holds at least what it slides with"
                   " (Table 2.5: 0.5 and 0.4)")
    try:
        nodes, elastic_length = _undeformed(d, n)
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
    mass = robot_mass(p, design_layout(p), elastic_length)
    weight = mass * s.gravity_g
    head_height = 0.5 * float(z[-2] + z[-1])
    bound = MAX_SINKAGE_FRACTION * head_height
    if p.head.rotor_radius_r >= head_height:
        out.append(f"head.rotor_radius_r = {p.head.rotor_radius_r:g} m reaches into the ground:"
                   f" the rotor turns about the head's middle at z = {head_height:.3g} m at t = 0,"
                   " and its mass (without contact) would swing through the ground; use"
                   f" head.rotor_radius_r < {head_height:.3g} m")
    if c.stickyness > bound:
        out.append(f"contact.stickyness = {c.stickyness:g} m is more than"
                   f" {MAX_SINKAGE_FRACTION:.0%} of the head's height ({bound * 1e3:.3g} mm): the"
                   " stance band would hold the foot's edges on their tangential springs while"
                   " they are in the air (Table 2.5's stickynessVal: 1e-4 m)")
    earth = mass * Sim.__dataclass_fields__["gravity_g"].default  # the forces of a robot
    if s.newton_abs_tol >= earth:
        out.append(f"sim.newton_abs_tol = {s.newton_abs_tol:g} N is not below the robot's weight"
                   f" m*g = {earth:.3g} N (at g = 9.81 m/s^2): a residual that large accepts any"
                   " Newton iterate (the default 1e-7 N)")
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
