"""A box of design parameters: the search space of ``task=search`` and ``task=sensitivity``.

A task file lists the parameters it varies under ``params``, each ``group.field`` (a float field
of :mod:`cbh_exu.params`, e.g. ``design.thickness``) with its range in SI units, given one of three
ways::

    params:
      design.thickness: {low: 0.55e-3, high: 2.2e-3, log: true}   # absolute bounds [m]
      design.omega: {rel: 0.1}                                     # design's value * (1 ± 0.1)
      design.offset_angle: {abs: 0.05}                             # design's value ± 0.05 [rad]

``log: true`` makes the parameter uniform in its logarithm (natural for sizes and speeds that
scale; the bounds must then be > 0). ``rel``/``abs`` boxes are centred on the base design (the
composed ``design`` group) and are log-free unless ``log: true`` is given. A position in the box is
a unit vector u ∈ [0, 1]^D (uniform in the transformed, i.e. log where ``log``, coordinates):
:meth:`SearchSpace.from_unit` and :meth:`SearchSpace.to_unit` convert.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..params import HopperParams
from .task_points import get_value
from .task_spec import numeric_parameters

#: parameters that only the ellipse shape uses
_ELLIPSE_ONLY = ("design.depth", "design.height")


class SpaceError(ValueError):
    """A search-space definition is invalid (one line)."""


@dataclass(frozen=True)
class Dimension:
    """One parameter of the box: ``path`` (``group.field``), bounds in SI units, log scale."""

    path: str
    low: float
    high: float
    log: bool = False

    def from_unit(self, u: float) -> float:
        """The value at the unit coordinate u ∈ [0, 1] (log-uniform when ``log``)."""
        if self.log:
            return float(math.exp(math.log(self.low) + u * (math.log(self.high)
                                                              - math.log(self.low))))
        return float(self.low + u * (self.high - self.low))

    def to_unit(self, value: float) -> float:
        """The unit coordinate of ``value`` (inverse of :meth:`from_unit`)."""
        if self.log:
            return (math.log(value) - math.log(self.low)) / (math.log(self.high)
                                                             - math.log(self.low))
        return (value - self.low) / (self.high - self.low)

    def clip(self, value: float) -> float:
        return float(min(max(value, self.low), self.high))


@dataclass(frozen=True)
class SearchSpace:
    """The box: its dimensions in the order of the task file."""

    dims: tuple[Dimension, ...]

    @property
    def names(self) -> list[str]:
        return [d.path for d in self.dims]

    def __len__(self) -> int:
        return len(self.dims)

    def apply(self, base: HopperParams, values: Mapping[str, float]) -> HopperParams:
        """``base`` with the box's parameters set to ``values`` (``{path: value}``)."""
        groups: dict[str, dict[str, float]] = {}
        for d in self.dims:
            group, key = d.path.split(".", 1)
            groups.setdefault(group, {})[key] = float(values[d.path])
        return base.replace(**groups)

    def values_of(self, p: HopperParams) -> dict[str, float]:
        """The box's parameters of ``p``."""
        return {d.path: get_value(p, d.path) for d in self.dims}

    def from_unit(self, u: Sequence[float]) -> dict[str, float]:
        return {d.path: d.from_unit(float(x)) for d, x in zip(self.dims, u, strict=True)}

    def to_unit(self, values: Mapping[str, float]) -> np.ndarray:
        return np.array([d.to_unit(float(values[d.path])) for d in self.dims])

    def at_bounds(self, values: Mapping[str, float], tol: float = 0.01) -> dict[str, str]:
        """``{path: 'low'|'high'}`` for values within ``tol`` (share of the transformed range)
        of a bound: an optimum there is probably outside the box."""
        out = {}
        for d in self.dims:
            u = d.to_unit(float(values[d.path]))
            if u <= tol:
                out[d.path] = "low"
            elif u >= 1.0 - tol:
                out[d.path] = "high"
        return out

    def describe(self) -> list[dict[str, Any]]:
        """Plain rows (for summaries and for checking that a resumed study has the same box)."""
        return [{"path": d.path, "low": d.low, "high": d.high, "log": d.log} for d in self.dims]


def _float_parameters() -> set[str]:
    """The float parameters of every group (:func:`cbh_exu.studies.task_spec.numeric_parameters`:
    the spatial robot's ``head.rotor_offset_y``, ``design.clamp_yaw`` and the optional
    ``design.poisson_ratio`` as well)."""
    return set(numeric_parameters(floats_only=True))


def _num(where: str, key: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise SpaceError(f"{where}: {key} must be a finite number (got {value!r})")
    return float(value)


def parse_space(spec: Any, base: HopperParams, where: str = "task.params") -> SearchSpace:
    """The box of a task's ``params`` mapping around/for the design ``base`` (see module doc)."""
    if not isinstance(spec, Mapping) or not spec:
        raise SpaceError(f"{where} must map parameters to ranges, e.g. {{design.thickness:"
                         f" {{low: 0.8e-3, high: 1.6e-3, log: true}}}} (got {spec!r})")
    allowed = _float_parameters()
    dims = []
    for path, rng in spec.items():
        if path not in allowed:
            near = sorted(a for a in allowed if str(path).split(".")[-1] in a)
            hint = f" (did you mean {', '.join(near)}?)" if near else ""
            raise SpaceError(f"{where}: '{path}' is not a float parameter group.field{hint}")
        if path in _ELLIPSE_ONLY and base.design.shape != "ellipse":
            raise SpaceError(f"{where}: {path} is used by shape ellipse only (design.shape is"
                             f" {base.design.shape})")
        if not isinstance(rng, Mapping):
            raise SpaceError(f"{where}.{path} must be {{low, high[, log]}}, {{rel}} or {{abs}}"
                             f" (got {rng!r})")
        extra = sorted(set(rng) - {"low", "high", "log", "rel", "abs"})
        if extra:
            raise SpaceError(f"{where}.{path}: unknown key(s) {', '.join(extra)} (allowed: low,"
                             " high, log, rel, abs)")
        log = rng.get("log", False)
        if not isinstance(log, bool):
            raise SpaceError(f"{where}.{path}.log must be true or false (got {log!r})")
        kinds = [k for k in ("low", "rel", "abs") if k in rng]
        if len(kinds) != 1 or (("low" in rng) != ("high" in rng)):
            raise SpaceError(f"{where}.{path}: give either low and high, or rel, or abs")
        centre = get_value(base, path)
        if "low" in rng:
            low, high = _num(where, f"{path}.low", rng["low"]), _num(where, f"{path}.high",
                                                                   rng["high"])
        elif "rel" in rng:
            r = _num(where, f"{path}.rel", rng["rel"])
            if not 0 < r < 1 or centre == 0:
                raise SpaceError(f"{where}.{path}.rel must be in (0, 1) around a non-zero value"
                                 f" (got rel={r!r}, value {centre!r}; use abs for zero values)")
            low, high = sorted((centre * (1 - r), centre * (1 + r)))
        else:
            a = _num(where, f"{path}.abs", rng["abs"])
            if not a > 0:
                raise SpaceError(f"{where}.{path}.abs must be > 0 (got {a!r})")
            low, high = centre - a, centre + a
        if not low < high:
            raise SpaceError(f"{where}.{path}: low must be < high (got {low!r}, {high!r})")
        if log and low <= 0:
            raise SpaceError(f"{where}.{path}: log scale needs bounds > 0 (got low={low!r})")
        dims.append(Dimension(str(path), float(low), float(high), log))
    return SearchSpace(tuple(dims))
