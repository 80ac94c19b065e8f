"""The points of a task: ε from the command line, and the design of each point (ε → design).

:func:`coupled_point` is the ε → design map of a :class:`~cbh_exu.studies.task_spec.TaskSpec`
(scale mode: ``value = base * eps**exponent``, ξ couplings through the re-discretized curve;
value mode: the parameter takes the value ε); :func:`follow_range` moves a value task's range to
the current design (task=optimize); :func:`check_applicable` refuses a coupling on a shape
parameter the design does not use. Pure Python on :mod:`cbh_exu.params` and
:mod:`cbh_exu.geometry`; no Hydra, no files, no simulation.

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
from typing import Any

import numpy as np

from ..geometry import discretize, make_curve
from ..params import HopperParams
from .task_spec import TaskError, TaskSpec

__all__ = [
    "FAR_FACTOR",
    "FAR_WIDTHS",
    "check_applicable",
    "coupled_point",
    "element_length",
    "eps_values",
    "points_note",
    "follow_range",
    "get_value",
    "range_warning",
]

# parameters a curve shape actually uses (a coupling on another shape's parameter is a mistake)
_SHAPE_KEYS = {
    "depth": ("ellipse",), "height": ("ellipse",), "radius": ("circle",),
    "total_length": ("ellipse_trim", "triangle"), "end_x": ("ellipse_trim", "triangle"),
    "end_z": ("ellipse_trim", "triangle"),
}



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


def points_note(eps: Any, values: Sequence[float]) -> str | None:
    """The line that says how a list of two was read (a range, not two points: the rule of
    :func:`eps_values` that surprises), or None for other inputs."""
    if isinstance(eps, str):
        eps = [p for p in eps.replace("[", "").replace("]", "").split(",") if p.strip()]
    if not isinstance(eps, Sequence) or isinstance(eps, str) or len(eps) != 2 or len(values) == 2:
        return None
    shown = ", ".join(f"{v:g}" for v in values)
    return (f"eps={float(eps[0]):g},{float(eps[1]):g} is a range: {len(values)} points ({shown});"
            f" two values are a range's ends, three or more are the points themselves"
            f" (just these two: add n=2)")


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
    if v is None and path == "design.poisson_ratio":
        return p.design.nu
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
