"""Task specs (report chapter 3): one iteration parameter ε moves several design parameters.

A task is data (one YAML file under ``conf/task/``, read by :mod:`cbh_exu.app.task_files`);
this module is its schema and its validation (:class:`TaskSpec`, :func:`task_from_dict`); the
ε → design map and the points from the command line are :mod:`cbh_exu.studies.task_points`.
Pure Python on top of :mod:`cbh_exu.params`; no Hydra, no files, no simulation.

Schema of a sweep task (every key but ``name`` has a default)::

    name: stiffness            # identifier (used in tables and folder names)
    kind: sweep                # sweep | optimize (optimize: cbh_exu.studies.optimize)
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
field, of any group (:func:`numeric_parameters`: ``design.width``, ``design.omega``,
``beam.joint_damping_d``, ``head.mass_top_M``, ``head.rotor_offset_y``, ``start.spin_up_time``,
``robot.initial_roll``, ...).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, fields
from typing import Any

from ..params import GROUP_CLASSES

__all__ = [
    "FOLLOW",
    "KINDS",
    "MODES",
    "TaskError",
    "TaskSpec",
    "numeric_parameters",
    "task_from_dict",
]

MODES = ("scale", "value")
KINDS = ("sweep", "optimize")
FOLLOW = ("scale", "add", "none")
#: a field's type (its annotation) that holds a number: an int, a float or an optional float
#: (None: the material's value)
_NUMERIC_TYPES = {"int": int, "float": float, "float | None": float}


class TaskError(ValueError):
    """A task definition or a sweep request is invalid; the message is one line."""


def numeric_parameters(*, floats_only: bool = False) -> list[str]:
    """Every ``group.field`` path with a numeric value that a task may couple or a search may
    vary: the numeric fields of every parameter group (:data:`cbh_exu.params.GROUP_CLASSES`:
    design, foot, head, contact, beam, sim, start, robot), the optional floats (E, ρ, σ_y, ν:
    None = the material's) included; ``floats_only`` leaves the integers out."""
    out = []
    for gname, cls in GROUP_CLASSES.items():
        for f in fields(cls):
            kind = _NUMERIC_TYPES.get(str(f.type))
            if kind is float or (kind is int and not floats_only):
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
