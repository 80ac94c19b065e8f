"""Is this a robot that can be? The checks above the parameters' own facts.

:func:`problems` is the whole check of a parameter set, in three parts (one sentence each, naming
the key; [] when fine; :func:`validate` raises :class:`~cbh_exu.params.ParameterError` with all):

1. key by key (:func:`cbh_exu.params.problems`: every field against its facts);
2. the beam model: ``beam.kind`` is a registered kind (:mod:`cbh_exu.beams.registry`), and a kind
   with index-3 joint constraints needs numerical damping (ρ∞ < 1);
3. with ``physical`` (the default), a robot that cannot be (:func:`physical_problems`: a design
   that starts inside the ground, a ground that cannot carry the robot, no gravity, a speed
   window longer than the run). ``physical=False`` is for analyses of such systems on purpose
   (free flight without ground in tests, the clamped structure without gravity).

This module sits above :mod:`cbh_exu.beams` because parts 2 and 3 need the beam registry and the
undeformed robot (its equal-chord joints); the parameters below know nothing of beams.
A validation is cached per parameter set (frozen, hashable): a run checks its parameters once
however many layers ask.
"""

from __future__ import annotations

import functools
import math
from collections import OrderedDict
from typing import Any

import numpy as np

from .beams import registry as beam_registry
from .beams.chain import discretize_design
from .beams.layout import design_layout, robot_mass
from .params import BeamModel, Design, HopperParams, ParameterError, Sim
from .params import problems as key_problems

__all__ = ["FOOT_CORNERS", "GROUND_TOL", "MAX_SINKAGE_FRACTION", "beam_problems",
           "physical_problems", "problems", "validate"]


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
           beam_registry.constrained_kinds())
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
