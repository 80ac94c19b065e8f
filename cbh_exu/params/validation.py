"""Validation of a parameter set key by key: :func:`problems` and :func:`validate`.

Validation follows fmpy's style: :func:`problems` returns a list of human-readable problems (empty
when the parameters are fine) and :func:`validate` raises :class:`ParameterError` with all of them.
Every field is checked against its facts (:mod:`cbh_exu.params.facts`): a number must be finite
and within its bounds (an integer where the field is one), a field with ``choices`` must be one of
them. What a fact cannot say is written here: which shape uses which key, the relations between
keys (an arc longer than its chord, dt below t_end, even N). The checks that need the beam
registry or the undeformed robot (beam kinds, a robot that cannot be) are
:mod:`cbh_exu.checks`, which calls these first.
"""

from __future__ import annotations

import math
import typing
from dataclasses import Field, fields
from typing import Any

from .facts import fact_of, range_problem
from .groups import GROUP_CLASSES, MATERIALS, HopperParams, ParameterError, window_start

#: design keys that only one or a few shapes read (the others ignore them: not checked)
SHAPE_KEYS: dict[str, tuple[str, ...]] = {
    "depth": ("ellipse",), "height": ("ellipse",), "radius": ("circle",),
    "total_length": ("ellipse_trim", "triangle"), "end_x": ("ellipse_trim", "triangle"),
    "end_z": ("ellipse_trim", "triangle"), "points": ("polyline",),
}
#: keys whose lower bound itself passes here: :func:`cbh_exu.checks.physical_problems` refuses it
#: with its physical reason (k_z = 0 cannot carry the robot, g = 0 never lands it)
LOWER_BOUND_CHECKED_LATER = frozenset({"contact.k_z", "sim.gravity_g"})
#: what a message adds to a range
WHY: dict[str, str] = {
    "design.head_n_chords": "the head is the last of that many equal chords of the centre curve",
    "beam.n_elements": "N counts the head, the beam has N - 1 elastic elements",
}
#: the words of a few choices in a message
CHOICE_WORDS: dict[str, str] = {"head.direction": "+1 (CCW) or -1 (CW)"}
#: keys whose choices another module checks (the beam registry: :mod:`cbh_exu.checks`; a
#: custom material: below)
CHOICES_CHECKED_ELSEWHERE = frozenset({"design.material"})
#: shapes whose equal-chord discretization needs an even N (the report's pair number)
EVEN_N_SHAPES = ("ellipse", "circle", "ellipse_trim", "triangle")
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


def _kind(cls: type, f: Field) -> str:
    """'int', 'float' or '' (not a number) from a field's annotation."""
    tp = typing.get_type_hints(cls)[f.name]
    args = set(typing.get_args(tp)) - {type(None)} or {tp}
    if args <= {int}:
        return "int"
    if args <= {float, int}:
        return "float"
    return ""


def field_problem(group: str, node: Any, f: Field) -> str:
    """The problem of one field against its facts, "" when fine (None for an optional field that
    is unset: nothing to check)."""
    key = f"{group}.{f.name}"
    value = getattr(node, f.name)
    fact = fact_of(f)
    if value is None and f.default is None:
        return ""
    if fact.choices:
        if key in CHOICES_CHECKED_ELSEWHERE or value in fact.choices and (
                type(value) is not bool):
            return ""
        if isinstance(fact.choices[0], str):
            return f"{key} '{value}' is unknown (allowed: {', '.join(fact.choices)})"
        return f"{key} must be {CHOICE_WORDS.get(key, fact.range_text())} (got {value!r})"
    kind = _kind(type(node), f)
    if not kind:
        return ""
    return range_problem(key, value, fact, integer=kind == "int",
                         lo_ok=key in LOWER_BOUND_CHECKED_LATER, why=WHY.get(key, ""))


def problems(p: HopperParams) -> list[str]:
    """Every problem of ``p`` key by key, one sentence each naming the key; [] when valid.

    The full check of a robot (beam kinds, a design inside the ground, a ground that cannot
    carry it, ...) is :func:`cbh_exu.checks.problems`, which starts with these.
    """
    out: list[str] = []
    d = p.design
    for group, cls in GROUP_CLASSES.items():
        node = getattr(p, group)
        for f in fields(cls):
            if group == "design" and f.name in SHAPE_KEYS and d.shape not in SHAPE_KEYS[f.name]:
                continue
            msg = field_problem(group, node, f)
            if msg:
                out.append(msg)
    if d.material not in MATERIALS and (d.youngs_modulus is None or d.density is None):
        out.append(f"design.material '{d.material}' is unknown (allowed: {', '.join(MATERIALS)};"
                   " or set design.youngs_modulus and design.density)")
    if d.shape in ("ellipse_trim", "triangle"):
        chord = math.hypot(d.end_x, d.end_z) if all(
            isinstance(v, (int, float)) for v in (d.end_x, d.end_z)) else float("nan")
        if isinstance(d.total_length, (int, float)) and not d.total_length > chord:
            out.append(f"design.total_length must exceed the chord |(end_x, end_z)| ="
                       f" {chord:.4g} m (got {d.total_length!r})")
    elif d.shape == "polyline" and len(d.points) < 2:
        out.append("design.points needs at least 2 points [[x, z], ...] in m for shape polyline")
    n = p.beam.n_elements
    if isinstance(n, int) and not isinstance(n, bool) and n >= 2 and n % 2 \
            and d.shape in EVEN_N_SHAPES:
        out.append(f"beam.n_elements must be even for shape {d.shape} (got {n});"
                   " the report discretizes these shapes with a pair number of elements")
    s = p.sim
    if isinstance(s.dt, (int, float)) and isinstance(s.t_end, (int, float)) and s.dt > s.t_end:
        out.append(f"sim.dt ({s.dt} s) must not exceed sim.t_end ({s.t_end} s)")
    if p.robot.kind == "planar":  # the planar robot has no lateral coordinate
        for group, key in LATERAL_KEYS:
            value = getattr(getattr(p, group), key)
            if isinstance(value, (int, float)) and not isinstance(value, bool) and value != 0:
                unit = fact_of(type(getattr(p, group)).__dataclass_fields__[key]).unit
                out.append(f"{group}.{key} = {value!r} {unit} needs robot.kind=spatial: the"
                           " planar robot has no lateral coordinate")
    elif isinstance(s.spectral_radius, (int, float)) \
            and s.spectral_radius > SPATIAL_MAX_SPECTRAL_RADIUS:
        out.append(f"sim.spectral_radius must be <= {SPATIAL_MAX_SPECTRAL_RADIUS:g} with"
                   f" robot.kind=spatial (got {s.spectral_radius!r}): Lie-group"
                   " generalized-alpha with its spherical and revolute joints needs numerical"
                   " damping (it diverged from 0.95 on)")
    h, st = p.head, p.start
    if st.kind == "static" and isinstance(h.initial_speed, (int, float)) \
            and h.initial_speed != 0:
        out.append(f"head.initial_speed must be 0 with start.kind=static (got"
                   f" {h.initial_speed!r} rad/s): the static start places the robot at rest;"
                   " start.spin_up_time brings the rotor up to speed")
    return out


def start_warnings(p: HopperParams) -> list[str]:
    """Start settings that are valid but make the run's steady metrics measure the start: a
    rotor spin-up that has not ended when the measurement window opens (speed, gait and stress
    would include the ramp). A warning, not a refusal: short trial runs and FMU runs (which have
    no window) may spin up for longer on purpose. [] when there is nothing to say."""
    s, st = p.sim, p.start
    t0 = window_start(s.t_end, s.speed_window)
    if st.spin_up_time > t0:
        return [f"start.spin_up_time ({st.spin_up_time:g} s) ends after the measurement window"
                f" opens at t = {t0:.3g} s (sim.t_end {s.t_end:g} s, sim.speed_window"
                f" {s.speed_window:g} s): speed, gait and stress would measure the spin-up; use"
                f" start.spin_up_time <= {t0:.3g} s or a longer sim.t_end"]
    return []


def validate(p: HopperParams) -> HopperParams:
    """Return ``p`` unchanged, or raise :class:`ParameterError` listing every problem key by key
    (:func:`problems`; the full check of a robot: :func:`cbh_exu.checks.validate`)."""
    found = problems(p)
    if found:
        raise ParameterError("; ".join(found))
    return p
