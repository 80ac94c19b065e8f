"""Centre-curve shapes of the curved beam hopper and their equal-chord discretization.

The curved beam is modelled as a chain of N rigid/flexible elements whose joints lie on a
planar centre curve.  This module describes that curve (ellipse, circle, circular arc
"ellipse_trim", two-leg "triangle", user polyline) and splits it into N chords of *equal*
length, which is what the beam model needs (one element length ``l_elem`` for all elements).
Pure numpy/scipy, no simulator dependency.

Conventions
-----------
* Planar hopper in the (x, z) plane: x forward, z height.  SI units: metres, radians.
* Angles are counter-clockwise (CCW) in the (x right, z up) view, measured from +x.
* Every centre curve starts at the foot attachment point (0, 0) and ends at the head.
* Report naming: "depth of the beam shape a/2" is the ellipse's HORIZONTAL semi-axis
  (``depth``); "height b" is the FULL height of the beam shape, i.e. twice the vertical
  semi-axis (``height``).  Initial design: depth 0.15 m, height 0.3 m (semicircle, R = 0.15 m).
* As in the report's MATLAB ``curve.m`` the half-ellipse starts at the bottom with a
  horizontal tangent pointing backward (-x), bulges to -x and ends at the top (0, height)
  with its tangent pointing +x::

      x(phi) = -depth * sin(phi),  z(phi) = height / 2 * (1 - cos(phi)),  phi in [0, pi]

  The curve turns clockwise (total turning -pi): walking from foot to head it bulges to the
  LEFT of the chord.  ``ellipse_trim`` and ``triangle`` bulge to the same side.
* Curves are parametrized by ``s in [0, 1]`` (monotone, not necessarily arc length).
* ``discretize``: ``element_angles`` are absolute chord angles w.r.t. +x, *unwrapped* along
  the beam (``element_angles == cumsum(turning_angles)``, so they may leave (-pi, pi]);
  ``turning_angles[0]`` is the angle of element 0 w.r.t. the foot's +x axis including the
  offset angle, the others are relative angles wrapped to (-pi, pi] (negative = clockwise).
  The offset angle rotates the whole discretized beam rigidly about the foot (positive = CCW).

Why one module of ~450 lines: the five shapes and the equal-chord march share one contract (a
curve parametrized by ``s in [0, 1]``, the first distance crossing along it) and one set of
conventions (above); about a fifth of the file is this docstring and the shapes' closed forms.
"""

from __future__ import annotations

import inspect
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
from scipy.integrate import quad
from scipy.optimize import brentq

__all__ = [
    "CenterCurve",
    "Discretization",
    "circle",
    "discretize",
    "element_length_ratio",
    "ellipse",
    "ellipse_trim",
    "make_curve",
    "polyline",
    "triangle",
]

_N_GRID = 4097  # dense parameter grid used to find the first distance crossing along a curve
_XTOL = 1e-15  # brentq absolute tolerance on the curve parameter s in [0, 1]
_RTOL = 4.0 * np.finfo(float).eps  # smallest relative tolerance brentq accepts


# ----------------------------------------------------------------------------------------------
# validation helpers
# ----------------------------------------------------------------------------------------------
def _finite(name: str, value: float) -> float:
    """Return ``value`` as float, raising ValueError naming ``name`` if it is not finite."""
    try:
        v = float(value)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name} must be a finite real number, got {value!r}") from exc
    if not np.isfinite(v):
        raise ValueError(f"{name} must be a finite real number, got {value!r}")
    return v


def _positive(name: str, value: float) -> float:
    """Return ``value`` as float, raising ValueError unless it is finite and > 0."""
    v = _finite(name, value)
    if v <= 0.0:
        raise ValueError(f"{name} must be > 0 (finite, in metres), got {value!r}")
    return v


def _sin_pi(s: np.ndarray) -> np.ndarray:
    """sin(pi*s) for s in [0, 1], exactly 0 at both ends and mirror-symmetric about s = 0.5."""
    return np.where(s > 0.5, np.sin(np.pi * (1.0 - s)), np.sin(np.pi * s))


def _wrap(angle: np.ndarray) -> np.ndarray:
    """Wrap angles to (-pi, pi]."""
    return np.pi - np.mod(np.pi - angle, 2.0 * np.pi)


# ----------------------------------------------------------------------------------------------
# curves
# ----------------------------------------------------------------------------------------------
class CenterCurve:
    """A planar centre curve from the foot (s = 0, at (0, 0)) to the head (s = 1).

    Wraps a vectorized map ``s -> (x, z)``; ``breaks`` are parameter values of kinks (polyline
    vertices) which are always part of the dense search grid so no corner is cut.
    """

    def __init__(
        self,
        func: Callable[[np.ndarray], np.ndarray],
        length: float,
        breaks: Sequence[float] | np.ndarray = (),
        name: str = "curve",
        arc_length: Callable[[float], float] | None = None,
    ) -> None:
        self._func = func
        self.length = float(length)  #: arc length [m]
        self.name = name
        self._breaks = np.asarray(breaks, dtype=float)
        # arc length from the start to parameter s [m]; default: s is proportional to arc length
        self._arc = arc_length if arc_length is not None else (lambda s: self.length * float(s))
        grid = np.union1d(np.linspace(0.0, 1.0, _N_GRID), np.asarray(breaks, dtype=float))
        self._grid = grid[(grid >= 0.0) & (grid <= 1.0)]
        self._grid_points = self._eval(self._grid)

    def _eval(self, s: np.ndarray | float) -> np.ndarray:
        """Evaluate without validation (hot path of the root finders)."""
        return self._func(np.asarray(s, dtype=float))

    def point(self, s: np.ndarray | float) -> np.ndarray:
        """Points (x, z) [m] at parameter(s) ``s in [0, 1]``; returns shape ``s.shape + (2,)``."""
        s = np.asarray(s, dtype=float)
        if not np.all(np.isfinite(s)) or np.any(s < -1e-12) or np.any(s > 1.0 + 1e-12):
            raise ValueError("curve parameter s must lie in [0, 1]")
        return self._eval(np.clip(s, 0.0, 1.0))

    @property
    def start(self) -> np.ndarray:
        """Start point (foot attachment), always (0, 0)."""
        return self._eval(0.0)

    @property
    def end(self) -> np.ndarray:
        """End point (head attachment) [m]."""
        return self._eval(1.0)

    def arc_length_to(self, s: float) -> float:
        """Arc length [m] from the foot (s = 0) to the parameter ``s`` in [0, 1]."""
        return float(self._arc(min(max(float(s), 0.0), 1.0)))

    def head_part(self, s_end: float) -> CenterCurve:
        """The part of this curve from the foot to the parameter ``s_end`` in (0, 1]
        (reparametrized to [0, 1]; arc length and kinks carried over)."""
        s_end = float(s_end)
        if not 0.0 < s_end <= 1.0:
            raise ValueError(f"s_end must lie in (0, 1], got {s_end!r}")
        func, arc = self._func, self._arc
        breaks = self._breaks[(self._breaks > 0.0) & (self._breaks < s_end)] / s_end
        return CenterCurve(lambda s: func(np.asarray(s, dtype=float) * s_end), arc(s_end),
                           breaks=breaks, name=f"{self.name}[0:{s_end:.6g}]",
                           arc_length=lambda s: arc(float(s) * s_end))

    def sample(self, n: int = 200) -> np.ndarray:
        """``n`` points at uniformly spaced parameter values, shape (n, 2), e.g. for plotting."""
        if int(n) < 2:
            raise ValueError(f"n must be >= 2, got {n!r}")
        return self._eval(np.linspace(0.0, 1.0, int(n)))

    def __repr__(self) -> str:
        return f"CenterCurve({self.name}, length={self.length:.6g} m)"


def ellipse(depth: float, height: float) -> CenterCurve:
    """Half-ellipse of horizontal semi-axis ``depth`` and full height ``height`` [m].

    x = -depth sin(pi s), z = height/2 (1 - cos(pi s)): starts at (0, 0) heading -x, bulges to
    -x, ends at (0, height) heading +x (report's ``curve.m``).
    """
    a = _positive("depth", depth)
    h = _positive("height", height)
    b = 0.5 * h

    def func(s: np.ndarray) -> np.ndarray:
        return np.stack([-a * _sin_pi(s), b * (1.0 - np.cos(np.pi * s))], axis=-1)

    def speed(phi: float) -> float:
        return float(np.hypot(a * np.cos(phi), b * np.sin(phi)))

    def arc(s: float) -> float:
        return quad(speed, 0.0, np.pi * s, epsabs=0.0, epsrel=1e-13, limit=200)[0]

    return CenterCurve(func, arc(1.0), name=f"ellipse(depth={a:g}, height={h:g})",
                       arc_length=arc)


def circle(radius: float) -> CenterCurve:
    """Semicircle of ``radius`` [m]: ``ellipse(radius, 2 * radius)``."""
    r = _positive("radius", radius)
    return ellipse(r, 2.0 * r)


def _end_point(end_x: float, end_z: float) -> tuple[np.ndarray, float]:
    """Validate an end point; return it and the chord length |end| (> 0)."""
    end = np.array([_finite("end_x", end_x), _finite("end_z", end_z)])
    chord = float(np.hypot(*end))
    if chord <= 0.0:
        raise ValueError("end_x, end_z must not both be 0 (end point must differ from (0, 0))")
    return end, chord


def _check_total_length(total_length: float, chord: float) -> float:
    length = _positive("total_length", total_length)
    if length <= chord:
        raise ValueError(
            f"total_length must exceed the chord |(end_x, end_z)| = {chord:.6g} m, got {length!r}"
        )
    return length


def ellipse_trim(total_length: float, end_x: float, end_z: float) -> CenterCurve:
    """Circular arc from (0, 0) to (end_x, end_z) of arc length ``total_length`` [m].

    Report's ``ellipse_trim`` (constant turning between equal chords).  Turns clockwise, i.e.
    bulges to the left of the chord like ``ellipse``; the subtended angle theta in (0, 2 pi)
    solves chord / total_length = sin(theta/2) / (theta/2).  Written with sinc so that it is
    well conditioned down to the straight-line limit total_length -> chord.
    """
    end, chord = _end_point(end_x, end_z)
    length = _check_total_length(total_length, chord)
    ratio = chord / length
    theta = brentq(lambda t: np.sinc(t / (2.0 * np.pi)) - ratio, 0.0, 2.0 * np.pi,
                   xtol=1e-15, rtol=_RTOL)
    psi0 = float(np.arctan2(end[1], end[0])) + 0.5 * theta  # start heading (left of chord)

    def func(s: np.ndarray) -> np.ndarray:
        # chord from start to p(s) has direction psi0 - theta s / 2, length L s sinc(theta s/2)
        direction = psi0 - 0.5 * theta * s
        r = length * s * np.sinc(theta * s / (2.0 * np.pi))
        return np.stack([r * np.cos(direction), r * np.sin(direction)], axis=-1)

    return CenterCurve(func, length, name=f"ellipse_trim(L={length:g}, end=({end[0]:g}, "
                                          f"{end[1]:g}))")


def _polyline_curve(pts: np.ndarray, name: str) -> CenterCurve:
    """Arc-length interpolated polyline through ``pts`` (already validated, pts[0] = (0, 0))."""
    seg = np.hypot(*np.diff(pts, axis=0).T)
    keep = np.concatenate([[True], seg > 0.0])  # drop repeated points
    pts, seg = pts[keep], seg[seg > 0.0]
    cum = np.concatenate([[0.0], np.cumsum(seg)])
    total = float(cum[-1])
    if pts.shape[0] < 2 or total <= 0.0:
        raise ValueError("points must span a polyline of non-zero length")
    knots = cum / total
    knots[-1] = 1.0

    def func(s: np.ndarray) -> np.ndarray:
        return np.stack([np.interp(s, knots, pts[:, 0]), np.interp(s, knots, pts[:, 1])], axis=-1)

    return CenterCurve(func, total, breaks=knots, name=name)


def triangle(total_length: float, end_x: float, end_z: float) -> CenterCurve:
    """Two straight legs of length ``total_length / 2`` from (0, 0) via an apex to the end.

    Report's ``triangle``; the apex lies left of the chord (bulge side of ``ellipse``), so the
    beam turns clockwise at the apex.
    """
    end, chord = _end_point(end_x, end_z)
    length = _check_total_length(total_length, chord)
    normal = np.array([-end[1], end[0]]) / chord  # chord direction rotated +90 deg (left)
    apex = 0.5 * end + np.sqrt((0.5 * length) ** 2 - (0.5 * chord) ** 2) * normal
    return _polyline_curve(np.array([[0.0, 0.0], apex, end]),
                           name=f"triangle(L={length:g}, end=({end[0]:g}, {end[1]:g}))")


def polyline(points: np.ndarray) -> CenterCurve:
    """User curve through an (M, 2) array of (x, z) points [m], M >= 2, linear by arc length.

    The points are translated so that the first one is the foot (0, 0).
    """
    pts = np.asarray(points, dtype=float)
    if pts.ndim != 2 or pts.shape[1] != 2 or pts.shape[0] < 2:
        raise ValueError(f"points must be an (M, 2) array with M >= 2, got shape {pts.shape}")
    if not np.all(np.isfinite(pts)):
        raise ValueError("points must be finite")
    return _polyline_curve(pts - pts[0], name=f"polyline({pts.shape[0]} points)")


_SHAPES: dict[str, Callable[..., CenterCurve]] = {
    "ellipse": ellipse,
    "circle": circle,
    "ellipse_trim": ellipse_trim,
    "triangle": triangle,
    "polyline": polyline,
}
#: the centre-curve shapes (``design.shape``'s choices are these)
SHAPES: tuple[str, ...] = tuple(_SHAPES)


def make_curve(shape: str, **params: object) -> CenterCurve:
    """Build a curve by name (for configs): ellipse, circle, ellipse_trim, triangle, polyline."""
    key = str(shape).strip().lower()
    if key not in _SHAPES:
        raise ValueError(f"shape must be one of {sorted(_SHAPES)}, got {shape!r}")
    factory = _SHAPES[key]
    try:
        inspect.signature(factory).bind(**params)
    except TypeError as exc:
        expected = list(inspect.signature(factory).parameters)
        raise ValueError(
            f"shape {key!r} takes parameters {expected}, got {sorted(params)}"
        ) from exc
    return factory(**params)


# ----------------------------------------------------------------------------------------------
# equal-chord discretization
# ----------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Discretization:
    """N equal chords along a centre curve (joints of the beam model), offset applied."""

    nodes: np.ndarray  #: (N+1, 2) joint points foot -> head [m]; nodes[0] = (0, 0)
    element_length: float  #: l_elem [m], equal for all elements
    element_angles: np.ndarray  #: (N,) unwrapped absolute chord angles w.r.t. +x [rad]
    turning_angles: np.ndarray  #: (N,) [0]: abs. angle of element 0; others relative [rad]
    offset_angle: float  #: rigid CCW rotation about the foot applied to everything [rad]
    node_params: np.ndarray | None = None  #: (N+1,) curve parameters s of the nodes

    @property
    def n_elements(self) -> int:
        """Number of elements N."""
        return int(self.turning_angles.shape[0])


def _step(curve: CenterCurve, s0: float, p0: np.ndarray, length: float) -> float | None:
    """Parameter of the first point after ``s0`` at distance ``length`` from ``p0`` (or None)."""
    grid = curve._grid
    i0 = int(np.searchsorted(grid, s0, side="right"))
    if i0 >= grid.size:
        return None
    dist = np.hypot(*(curve._grid_points[i0:] - p0).T)
    hit = dist >= length
    if not hit.any():
        return None
    j = int(np.argmax(hit))
    if dist[j] == length:
        return float(grid[i0 + j])
    lo = s0 if j == 0 else float(grid[i0 + j - 1])

    def gap(s: float) -> float:
        return float(np.hypot(*(curve._eval(s) - p0))) - length

    return float(brentq(gap, lo, float(grid[i0 + j]), xtol=_XTOL, rtol=_RTOL, maxiter=200))


def _march(curve: CenterCurve, n: int, length: float,
           params: list[float] | None = None) -> tuple[list[np.ndarray], float]:
    """Step n-1 chords of ``length``; return the nodes and the closure residual (the nodes'
    curve parameters are appended to ``params`` when given).

    Residual ``|end - p_k| - (n - k) length`` at the last reached node k: zero when the n-th
    chord closes exactly on the end, > 0 for too short, < 0 for too long chords (a failed step
    at k < n-1 means |end - p_k| < length, hence a negative residual).
    """
    end = curve.end
    s, p = 0.0, curve.start
    nodes = [p]
    if params is not None:
        params.append(0.0)
    for _ in range(n - 1):
        s_next = _step(curve, s, p, length)
        if s_next is None:
            break
        s, p = s_next, curve._eval(s_next)
        nodes.append(p)
        if params is not None:
            params.append(s)
    k = len(nodes) - 1
    return nodes, float(np.hypot(*(end - p))) - (n - k) * length


def discretize(
    curve: CenterCurve,
    n_elements: int,
    offset_angle: float = 0.0,
    *,
    require_even: bool = False,
) -> Discretization:
    """Split ``curve`` into ``n_elements`` chords of equal length that end exactly on its end.

    Solves for l with brentq: each node is the first point further along the curve at distance
    l from the previous one, and the N-th chord must land on the end point.  The bracket
    [|end|/N, length/N] always contains the root (triangle inequality / chord <= arc).  The
    result is then rotated rigidly by ``offset_angle`` (CCW) about the foot.  Callers pass
    ``require_even=True`` for ellipse/circle (the report requires an even N there).
    """
    if not isinstance(curve, CenterCurve):
        raise TypeError(f"curve must be a CenterCurve, got {type(curve).__name__}")
    if isinstance(n_elements, bool) or int(n_elements) != n_elements or n_elements < 1:
        raise ValueError(f"n_elements must be an integer >= 1, got {n_elements!r}")
    n = int(n_elements)
    if require_even and n % 2:
        raise ValueError(f"n_elements must be even (2, 4, 6, ...) for this shape, got {n}")
    offset = _finite("offset_angle", offset_angle)

    chord = float(np.hypot(*curve.end))
    hi = curve.length / n * (1.0 + 1e-9)
    lo = chord / n if chord > 0.0 else hi * 1e-6
    params: list[float] = []
    if n == 1:
        l_elem = chord
        nodes = [curve.start]
        params = [0.0]
    else:
        f_lo, f_hi = _march(curve, n, lo)[1], _march(curve, n, hi)[1]
        if f_lo <= 0.0:  # straight line: l = |end| / N (f_lo < 0 only by rounding)
            l_elem = lo
        elif f_hi == 0.0:
            l_elem = hi
        elif f_hi < 0.0:
            l_elem = float(brentq(lambda x: _march(curve, n, x)[1], lo, hi,
                                  xtol=1e-16 * hi, rtol=_RTOL, maxiter=500))
        else:  # pragma: no cover - only for pathological curves
            raise ValueError(f"could not bracket the equal-chord length for {curve!r}")
        nodes, _ = _march(curve, n, l_elem, params)
        last = float(np.hypot(*(curve.end - nodes[-1])))
        if len(nodes) != n or abs(last - l_elem) > 1e-10 * l_elem:
            # brentq stopped on a jump of the residual (first crossing jumps past an excursion)
            raise ValueError(
                f"no equal-chord discretization with n_elements={n} for {curve!r} "
                "(curve folds back too strongly; try another n_elements)"
            )
    pts = np.vstack([*nodes, curve.end])
    pts[0] = 0.0

    d = np.diff(pts, axis=0)
    raw = np.arctan2(d[:, 1], d[:, 0])
    turning = np.empty(n)
    turning[0] = raw[0] + offset
    turning[1:] = _wrap(np.diff(raw))
    angles = np.cumsum(turning)

    if offset != 0.0:
        c, s = np.cos(offset), np.sin(offset)
        pts = pts @ np.array([[c, -s], [s, c]]).T
    s_nodes = np.array([*params, 1.0])
    for arr in (pts, angles, turning, s_nodes):
        arr.setflags(write=False)
    return Discretization(nodes=pts, element_length=float(l_elem), element_angles=angles,
                          turning_angles=turning, offset_angle=offset, node_params=s_nodes)


def element_length_ratio(
    curve0: CenterCurve, curve1: CenterCurve, n: int, *, require_even: bool = False
) -> float:
    """xi = l_elem(curve1) / l_elem(curve0) for N = ``n`` elements (shape optimization scaling)."""
    l0 = discretize(curve0, n, require_even=require_even).element_length
    l1 = discretize(curve1, n, require_even=require_even).element_length
    return l1 / l0
