"""Optimization tasks (report chapter 3): one iteration parameter ε moves several design parameters.

A task is data (one YAML file under ``conf/task/``); this module is its schema, its validation and
the ε → design map. Pure Python on top of :mod:`cbh_exu.params` and :mod:`cbh_exu.geometry`; no
Hydra, no files, no simulation.

Schema of a sweep task (every key but ``name`` has a default)::

    name: stiffness            # identifier (used in tables and folder names)
    kind: sweep                # sweep | optimize (optimize is handled by cbh_exu.sweep)
    mode: scale                # scale: value = base * eps**exponent ; value: eps IS the value
    couplings:                 # scale mode: {parameter path: exponent of eps}
      design.width: 1
      design.omega: 0.5
    xi_couplings: {}           # scale mode: {parameter path: exponent of xi}, where
                               #   xi = l_elem(eps) / l_elem(eps=1) of the re-discretized curve
    parameter: design.omega    # value mode only: the parameter that takes the value eps
    follow: scale              # value mode, optimize only: how the range follows the current
                               #   design (scale: * current/nominal, add: + current-nominal, none)
    nominal: 19.45             # value mode: the value the default range was chosen around
    eps_range: [0.8, 1.2]      # default range of eps (scale) or of the value (value mode)
    n_points: 11               # default number of points in the range
    description: "..."

Parameter paths are ``group.field`` of :class:`cbh_exu.params.HopperParams` with a numeric
field (``design.width``, ``design.omega``, ``beam.joint_damping_d``, ``head.mass_top_M``, ...).

Sweep points from the command line (:func:`eps_values`)
-------------------------------------------------------
- ``eps`` not given: the task's ``eps_range`` with ``n`` (or the task's ``n_points``) points;
- ``eps=1.1`` (one number): that single point;
- ``eps=[lo,hi]`` (two numbers, the CLI turns ``eps=lo,hi`` into this): a range ``lo < hi`` with
  ``n`` (or ``n_points``) evenly spaced points, both ends included;
- ``eps=[a,b,c,...]`` (three or more numbers): exactly these points (``n`` must be absent or equal
  to their count). To run exactly two points give ``eps=[a,b]`` with ``n=2``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, fields
from typing import Any

import numpy as np

from .geometry import discretize, make_curve
from .params import BeamModel, Contact, Design, Foot, Head, HopperParams, Sim

__all__ = [
    "TaskError",
    "TaskSpec",
    "coupled_point",
    "eps_values",
    "numeric_parameters",
    "task_from_dict",
]

MODES = ("scale", "value")
KINDS = ("sweep", "optimize")
FOLLOW = ("scale", "add", "none")
_GROUPS = {"design": Design, "foot": Foot, "head": Head, "contact": Contact, "beam": BeamModel,
           "sim": Sim}
# parameters a curve shape actually uses (a coupling on another shape's parameter is a mistake)
_SHAPE_KEYS = {
    "depth": ("ellipse",), "height": ("ellipse",), "radius": ("circle",),
    "total_length": ("ellipse_trim", "triangle"), "end_x": ("ellipse_trim", "triangle"),
    "end_z": ("ellipse_trim", "triangle"),
}


class TaskError(ValueError):
    """A task definition or a sweep request is invalid; the message is one line."""


def numeric_parameters() -> list[str]:
    """Every ``group.field`` path with a float/int value that a task may couple."""
    out = []
    defaults = HopperParams()
    for gname in _GROUPS:
        group = getattr(defaults, gname)
        for f in fields(group):
            v = getattr(group, f.name)
            if isinstance(v, (int, float)) and not isinstance(v, bool):
                out.append(f"{gname}.{f.name}")
            elif f.name in ("youngs_modulus", "density", "yield_strength"):  # Optional
                out.append(f"{gname}.{f.name}")
    return out


def _check_path(task: str, path: Any, allowed: list[str]) -> str:
    if not isinstance(path, str) or path not in allowed:
        near = [a for a in allowed if isinstance(path, str) and path.split(".")[-1] in a]
        hint = f" (did you mean {', '.join(near)}?)" if near else ""
        raise TaskError(f"task '{task}': unknown parameter '{path}'{hint}; parameters are"
                        f" group.field, e.g. design.width, design.omega, design.thickness")
    return path


def _number(task: str, what: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise TaskError(f"task '{task}': {what} must be a finite number (got {value!r})")
    return float(value)


@dataclass(frozen=True)
class TaskSpec:
    """A validated task definition (see the module docstring for the keys)."""

    name: str
    kind: str = "sweep"
    mode: str = "scale"
    couplings: dict[str, float] = field(default_factory=dict)
    xi_couplings: dict[str, float] = field(default_factory=dict)
    parameter: str | None = None
    follow: str = "none"
    nominal: float | None = None
    eps_range: tuple[float, float] = (0.8, 1.2)
    n_points: int = 11
    description: str = ""

    @property
    def coupled(self) -> list[str]:
        """Every parameter path this task changes, in a stable order."""
        if self.mode == "value":
            return [self.parameter] if self.parameter else []
        return list(self.couplings) + [k for k in self.xi_couplings if k not in self.couplings]

    @property
    def eps_label(self) -> str:
        """Axis label of the iteration parameter."""
        if self.mode == "value":
            return f"{self.parameter}"
        return "ε (scale factor, 1 = base design)"

    def with_range(self, eps_range: Sequence[float] | None = None,
                   n_points: int | None = None) -> TaskSpec:
        """Copy with another default range / number of points (validated)."""
        d = self.to_dict()
        if eps_range is not None:
            d["eps_range"] = list(eps_range)
        if n_points is not None:
            d["n_points"] = n_points
        return task_from_dict(d)

    def to_dict(self) -> dict[str, Any]:
        return {"name": self.name, "kind": self.kind, "mode": self.mode,
                "couplings": dict(self.couplings), "xi_couplings": dict(self.xi_couplings),
                "parameter": self.parameter, "follow": self.follow, "nominal": self.nominal,
                "eps_range": list(self.eps_range), "n_points": self.n_points,
                "description": self.description}


_KNOWN_KEYS = {f.name for f in fields(TaskSpec)}


def task_from_dict(data: Mapping[str, Any], *, extra_ok: Sequence[str] = ()) -> TaskSpec:
    """Validate a task definition (a plain dict, e.g. from YAML); raise :class:`TaskError`.

    ``extra_ok`` lists further keys that the caller handles (e.g. ``stages`` of optimize).
    """
    if not isinstance(data, Mapping):
        raise TaskError(f"a task must be a mapping of keys, got {type(data).__name__}")
    name = data.get("name")
    if not isinstance(name, str) or not name:
        raise TaskError("a task needs a non-empty 'name:'")
    unknown = sorted(set(data) - _KNOWN_KEYS - set(extra_ok))
    if unknown:
        raise TaskError(f"task '{name}': unknown key(s) {', '.join(unknown)}"
                        f" (allowed: {', '.join(sorted(_KNOWN_KEYS | set(extra_ok)))})")
    kind = data.get("kind", "sweep")
    if kind not in KINDS:
        raise TaskError(f"task '{name}': kind must be one of {', '.join(KINDS)} (got {kind!r})")
    if kind == "optimize":
        return TaskSpec(name=name, kind=kind, description=str(data.get("description") or ""))
    mode = data.get("mode", "scale")
    if mode not in MODES:
        raise TaskError(f"task '{name}': mode must be one of {', '.join(MODES)} (got {mode!r})")
    allowed = numeric_parameters()

    def exps(key: str) -> dict[str, float]:
        raw = data.get(key) or {}
        if not isinstance(raw, Mapping):
            raise TaskError(f"task '{name}': {key} must map parameter paths to exponents,"
                            f" e.g. {{design.width: 1}} (got {raw!r})")
        return {_check_path(name, k, allowed): _number(name, f"{key}.{k}", v)
                for k, v in raw.items()}

    couplings, xi_couplings = exps("couplings"), exps("xi_couplings")
    parameter = data.get("parameter")
    follow = data.get("follow", "none") or "none"
    nominal = data.get("nominal")
    if mode == "scale":
        if not couplings and not xi_couplings:
            raise TaskError(f"task '{name}': a scale task needs couplings (e.g. couplings:"
                            " {design.width: 1})")
        both = sorted(set(couplings) & set(xi_couplings))
        if both:
            raise TaskError(f"task '{name}': {', '.join(both)} is in both couplings and"
                            " xi_couplings")
        if parameter is not None:
            raise TaskError(f"task '{name}': 'parameter' is for mode: value only")
    else:
        if couplings or xi_couplings:
            raise TaskError(f"task '{name}': mode: value takes 'parameter', not couplings")
        if parameter is None:
            raise TaskError(f"task '{name}': mode: value needs 'parameter:' (e.g. design.omega)")
        _check_path(name, parameter, allowed)
    if follow not in FOLLOW:
        raise TaskError(f"task '{name}': follow must be one of {', '.join(FOLLOW)}"
                        f" (got {follow!r})")
    if nominal is not None:
        nominal = _number(name, "nominal", nominal)
    if follow == "scale" and not nominal:
        raise TaskError(f"task '{name}': follow: scale needs a non-zero 'nominal:'")
    if follow == "add" and nominal is None:
        raise TaskError(f"task '{name}': follow: add needs 'nominal:'")

    rng = data.get("eps_range", (0.8, 1.2))
    if isinstance(rng, (str, bytes)) or not isinstance(rng, Sequence) or len(rng) != 2:
        raise TaskError(f"task '{name}': eps_range must be [lo, hi] (got {rng!r})")
    lo, hi = (_number(name, "eps_range", v) for v in rng)
    if not lo < hi:
        raise TaskError(f"task '{name}': eps_range must be increasing, lo < hi (got {list(rng)})")
    if mode == "scale" and lo <= 0:
        raise TaskError(f"task '{name}': eps_range of a scale task must be > 0 (got {list(rng)})")
    n_points = data.get("n_points", 11)
    if isinstance(n_points, bool) or not isinstance(n_points, int) or n_points < 1:
        raise TaskError(f"task '{name}': n_points must be an integer >= 1 (got {n_points!r})")
    return TaskSpec(name=name, kind=kind, mode=mode, couplings=couplings,
                    xi_couplings=xi_couplings, parameter=parameter, follow=follow,
                    nominal=nominal, eps_range=(lo, hi), n_points=n_points,
                    description=str(data.get("description") or "").strip())


def _as_float(value: Any, what: str) -> float:
    if isinstance(value, bool):
        raise TaskError(f"{what} must be a number (got {value!r})")
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise TaskError(f"{what} must be a number or a list of numbers (got {value!r})") from None
    if not math.isfinite(v):
        raise TaskError(f"{what} must be finite (got {value!r})")
    return v


def eps_values(task: TaskSpec, eps: Any = None, n: Any = None) -> np.ndarray:
    """The sweep's points from the command line's ``eps`` and ``n`` (module docstring rules)."""
    if n is not None:
        if isinstance(n, bool) or not isinstance(n, int) or n < 1:
            raise TaskError(f"n must be an integer >= 1 (got {n!r})")
    if isinstance(eps, str):
        # the CLI hands over a list; a raw "0.8,1.2" string is accepted too
        parts = [s for s in eps.replace("[", "").replace("]", "").split(",") if s.strip()]
        eps = [_as_float(s.strip(), "eps") for s in parts] if len(parts) > 1 else (
            _as_float(parts[0].strip(), "eps") if parts else None)
    if eps is None:
        lo, hi = task.eps_range
        count = n if n is not None else task.n_points
        if count < 2:
            raise TaskError(f"n must be >= 2 for the range eps={lo:g},{hi:g} (got n={count})")
        values = np.linspace(lo, hi, count)
    elif isinstance(eps, (int, float)) and not isinstance(eps, bool):
        if n is not None and n != 1:
            raise TaskError(f"eps={eps} is a single point; give a range eps=lo,hi to use n={n}")
        values = np.array([_as_float(eps, "eps")])
    elif isinstance(eps, Sequence):
        vals = [_as_float(v, "eps") for v in eps]
        if not vals:
            raise TaskError("eps=[] is empty; give eps=lo,hi or a list of 3+ values")
        if len(vals) == 1:
            values = np.array(vals)
        elif len(vals) == 2 and (n is None or n != 2):
            lo, hi = vals
            if not lo < hi:
                raise TaskError(f"eps range must be increasing, eps=lo,hi with lo < hi"
                                f" (got eps={lo:g},{hi:g})")
            count = n if n is not None else task.n_points
            if count < 2:
                raise TaskError(f"n must be >= 2 for the range eps={lo:g},{hi:g} (got n={count})")
            values = np.linspace(lo, hi, count)
        else:
            if n is not None and n != len(vals):
                raise TaskError(f"eps lists {len(vals)} explicit values but n={n};"
                                " drop n or give a range eps=lo,hi")
            if len(set(vals)) != len(vals):
                raise TaskError(f"eps values must be distinct (got {vals})")
            values = np.array(vals)
    else:
        raise TaskError(f"eps must be a number or a list of numbers (got {eps!r})")
    values = np.array([float(f"{v:.12g}") for v in values])  # 0.9, not 0.8999999999999999
    if task.mode == "scale" and np.any(values <= 0):
        raise TaskError(f"eps of the scale task '{task.name}' must be > 0"
                        f" (got {', '.join(f'{v:g}' for v in values)})")
    return values


#: a value task's point is "far outside" its range beyond this factor (positive ranges) or this
#: many range widths from its middle (ranges reaching 0 or below)
FAR_FACTOR = 3.0
FAR_WIDTHS = 10.0


def range_warning(task: TaskSpec, eps: Sequence[float]) -> str | None:
    """One line when a value task's points lie far outside its range, else None.

    A value task takes eps as the parameter's value itself (``task=frequency eps=18,21`` sweeps
    ω from 18 to 21 rad/s); ``eps=0.8,1.2`` reads like a scale factor around the design but
    sweeps ω = 0.8 to 1.2 rad/s. Far outside: below lo/3 or above 3·hi for a positive range
    [lo, hi], else farther than 10 range widths from its middle.
    """
    if task.mode != "value" or len(eps) == 0:
        return None
    lo, hi = task.eps_range
    vals = [float(v) for v in eps]
    if lo > 0:
        far = [v for v in vals if v < lo / FAR_FACTOR or v > hi * FAR_FACTOR]
    else:
        far = [v for v in vals if abs(v - 0.5 * (lo + hi)) > FAR_WIDTHS * (hi - lo)]
    if not far:
        return None
    what = f" ({task.description})" if task.description else ""
    return (f"task {task.name} takes eps as the value of {task.parameter} itself{what}, default"
            f" range {lo:g} to {hi:g}; eps = {min(vals):g} to {max(vals):g} lies far outside it"
            " (eps is not a scale factor around the design in this task)")


def get_value(p: HopperParams, path: str) -> float:
    group, key = path.split(".", 1)
    v = getattr(getattr(p, group), key)
    if v is None and path == "design.youngs_modulus":
        return p.design.E
    if v is None and path == "design.density":
        return p.design.rho
    if v is None and path == "design.yield_strength":
        return p.design.sigma_y
    return float(v)


def _set_values(p: HopperParams, values: Mapping[str, float]) -> HopperParams:
    groups: dict[str, dict[str, Any]] = {}
    for path, v in values.items():
        group, key = path.split(".", 1)
        current = getattr(getattr(p, group), key)
        groups.setdefault(group, {})[key] = int(round(v)) if (
            isinstance(current, int) and not isinstance(current, bool)) else float(v)
    return p.replace(**groups)


def element_length(p: HopperParams) -> float:
    """l_elem [m] of the design's re-discretized centre curve with the report's N =
    ``design.head_n_chords`` (16) equal chords: a property of the design, not of the beam model's
    ``beam.n_elements`` (so that ξ, and the coupled thickness, is the same for every model)."""
    d = p.design
    curve = make_curve(d.shape, **d.curve_params())
    return discretize(curve, d.head_n_chords).element_length


def check_applicable(task: TaskSpec, base: HopperParams) -> None:
    """Raise :class:`TaskError` if the task couples a shape parameter the design does not use."""
    for path in task.coupled:
        group, key = path.split(".", 1)
        if group == "design" and key in _SHAPE_KEYS and base.design.shape not in _SHAPE_KEYS[key]:
            raise TaskError(f"task '{task.name}' changes {path}, which design.shape"
                            f" '{base.design.shape}' does not use (it is for"
                            f" {', '.join(_SHAPE_KEYS[key])})")


def follow_range(task: TaskSpec, base: HopperParams) -> tuple[float, float]:
    """A value task's default range moved to the current design (``follow``; optimize only)."""
    lo, hi = task.eps_range
    if task.mode != "value" or task.follow == "none" or task.parameter is None:
        return lo, hi
    cur = get_value(base, task.parameter)
    if task.follow == "scale":
        f = cur / float(task.nominal)
        return (lo * f, hi * f) if f > 0 else (hi * f, lo * f)
    shift = cur - float(task.nominal)
    return lo + shift, hi + shift


def coupled_point(task: TaskSpec, base: HopperParams, eps: float,
                  *, l_elem0: float | None = None) -> tuple[HopperParams, dict[str, float]]:
    """The design of one sweep point and the values of its coupled parameters.

    Scale mode: ``value = base * eps**exponent`` for ``couplings``; then ``xi`` is the element
    length of the re-discretized curve over the base design's (``l_elem0``, computed when not
    given) and ``value = base * xi**exponent`` for ``xi_couplings``. Value mode: the parameter is
    set to ``eps``. The returned dict has ``xi`` (scale tasks with xi couplings) and every coupled
    parameter's value.
    """
    eps = float(eps)
    if task.mode == "value":
        p = _set_values(base, {task.parameter: eps})
        return p, {task.parameter: get_value(p, task.parameter)}
    values = {path: get_value(base, path) * eps**e for path, e in task.couplings.items()}
    p = _set_values(base, values)
    info: dict[str, float] = {}
    if task.xi_couplings:
        try:
            l0 = l_elem0 if l_elem0 is not None else element_length(base)
            xi = element_length(p) / l0
        except ValueError as exc:  # the curve cannot be cut at this eps: a failed point later
            raise TaskError(f"task '{task.name}' at eps={eps:g}: {exc}") from None
        xi_values = {path: get_value(base, path) * xi**e for path, e in task.xi_couplings.items()}
        p = _set_values(p, xi_values)
        info["xi"] = xi
    for path in task.coupled:
        info[path] = get_value(p, path)
    return p, info
