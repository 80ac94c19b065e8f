"""Beam models against Euler–Bernoulli closed forms, with increasing N (textbook exercises).

Observed (E = 69 GPa, w = 30 mm, t = 1.1 mm; linearized unless stated):

=====================================  ==================  ==================  ===============
check                                  rigid_chain         hencky_chain        ancf
=====================================  ==================  ==================  ===============
straight cantilever F·L³/(3EI)         ≈ 1.5/N  (O(N⁻¹))   1/(2N²) exactly     < 1e-8 (N ≥ 2)
semicircle, load along the chord       O(N⁻²), 1.6e-3@16   same as rigid       1.6e-3@16, 5e-5@32
semicircle, load ⊥ chord               0.082@16 (O(N⁻¹))   1.6e-3@16 (O(N⁻²))  6e-4@16, 2e-5@32
elastica P·L²/EI = 3, tip (x, z)       O(N⁻¹)              O(N⁻²), 1.1e-3@16   1.3e-3@8, 7e-5@16
β₁L, β₂L of the straight cantilever    O(N⁻¹)              O(N⁻²)              < 1e-4@8
=====================================  ==================  ==================  ===============

(Along the chord the clamp spring carries no moment, so the report's chain is as good as Hencky's
there; perpendicular to it the report's soft clamp spring makes it first order.)
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_bvp

from cbh_exu import structure
from cbh_exu.params import HopperParams

L = 0.3
R = 0.15


def straight(kind: str, n: int) -> HopperParams:
    return HopperParams().replace(design={"shape": "polyline", "points": ((0.0, 0.0), (L, 0.0))},
                                  beam={"kind": kind, "n_elements": n})


def semicircle(kind: str, n: int) -> HopperParams:
    return HopperParams().replace(design={"shape": "circle", "radius": R},
                                  beam={"kind": kind, "n_elements": n})


def ei(p: HopperParams) -> float:
    return p.design.E * p.design.second_moment_I


def rate(e1: float, e2: float) -> float:
    """Observed order from errors at N and 2N."""
    return float(np.log2(abs(e1) / abs(e2)))


# ---------------------------------------------------------------------------- straight cantilever
def cantilever_error(kind: str, n: int) -> float:
    p = straight(kind, n)
    d = structure.linear_response(p, (0.0, 1.0))
    return d[1] / (L**3 / (3 * ei(p))) - 1.0


def test_straight_cantilever_rigid_chain_first_order() -> None:
    e = [cantilever_error("rigid_chain", n) for n in (8, 16, 32)]
    assert all(x > 0 for x in e)  # the report's chain is too soft
    assert 0.9 < rate(e[0], e[1]) < 1.1 and 0.9 < rate(e[1], e[2]) < 1.1
    assert e[1] == pytest.approx(1.5 / 16, rel=0.1)


@pytest.mark.parametrize("n", (2, 4, 8, 16, 32))
def test_straight_cantilever_hencky_trapezoidal(n: int) -> None:
    assert cantilever_error("hencky_chain", n) == pytest.approx(1 / (2 * n**2), rel=1e-6)


@pytest.mark.parametrize("n", (2, 8))
def test_straight_cantilever_ancf_exact(n: int) -> None:
    assert abs(cantilever_error("ancf", n)) < 1e-7  # cubic Hermite elements: exact


# ---------------------------------------------------------------------------- semicircle
def semicircle_errors(kind: str, n: int) -> tuple[float, float]:
    """Relative errors of δ along the chord (load along it) and ⊥ (load ⊥)."""
    p = semicircle(kind, n)
    unit = R**3 / ei(p)
    along = structure.linear_response(p, (0.0, 1.0))[1] / (np.pi / 2 * unit) - 1.0
    perp = structure.linear_response(p, (1.0, 0.0))[0] / (3 * np.pi / 2 * unit) - 1.0
    return along, perp


def test_semicircle_chains() -> None:
    r = {n: semicircle_errors("rigid_chain", n) for n in (8, 16, 32)}
    h = {n: semicircle_errors("hencky_chain", n) for n in (8, 16, 32)}
    # along the chord: both second order
    for e in (r, h):
        assert 1.9 < rate(e[8][0], e[16][0]) < 2.1 and 1.9 < rate(e[16][0], e[32][0]) < 2.1
    # perpendicular: report's chain first order, Hencky second order
    assert 0.9 < rate(r[8][1], r[16][1]) < 1.1 and 0.9 < rate(r[16][1], r[32][1]) < 1.1
    assert 1.9 < rate(h[8][1], h[16][1]) < 2.1 and 1.9 < rate(h[16][1], h[32][1]) < 2.1
    assert abs(h[16][0]) < 2e-3 and abs(h[16][1]) < 2e-3  # N = 16, the report's N
    assert r[16][1] > 0.05  # the report's chain is 8 % too soft perpendicular to the chord


def test_semicircle_ancf() -> None:
    e = {n: semicircle_errors("ancf", n) for n in (4, 8, 16, 32)}
    for k in (0, 1):
        errs = [abs(e[n][k]) for n in (4, 8, 16, 32)]
        assert all(a > b for a, b in zip(errs, errs[1:], strict=False))  # falls with N
        assert rate(errs[1], errs[2]) > 2.5 and rate(errs[2], errs[3]) > 3.0  # faster than chains
    assert abs(e[16][0]) < 2.5e-3 and abs(e[16][1]) < 1e-3
    assert abs(e[32][0]) < 1e-4 and abs(e[32][1]) < 1e-4


# ---------------------------------------------------------------------------- elastica
def elastica_tip(alpha: float) -> np.ndarray:
    """Tip (x, z)/L of a cantilever with a follower-free tip load ⊥ its axis, P·L²/EI = alpha:
    θ'' = −alpha·cos θ, θ(0) = 0, θ'(1) = 0; x' = cos θ, z' = sin θ (solve_bvp)."""

    def f(s, y):
        return np.vstack([y[1], -alpha * np.cos(y[0]), np.cos(y[0]), np.sin(y[0])])

    def bc(ya, yb):
        return np.array([ya[0], yb[1], ya[2], ya[3]])

    s = np.linspace(0, 1, 101)
    y0 = np.vstack([0.5 * s, 0.5 * np.ones_like(s), s, 0.1 * s])
    sol = solve_bvp(f, bc, s, y0, tol=1e-10, max_nodes=100000)
    assert sol.success
    return sol.y[2:, -1]


def test_elastica_reference() -> None:
    # tabulated (Bisshopp & Drucker 1945): P·L²/EI = 3 -> deflection 0.60 L, shortening 0.25 L
    tip = elastica_tip(3.0)
    assert tip[1] == pytest.approx(0.603, abs=2e-3) and 1 - tip[0] == pytest.approx(0.254, abs=2e-3)


def elastica_error(kind: str, n: int, ref: np.ndarray) -> float:
    p = straight(kind, n)
    res = structure.static_response(p, (0.0, 3.0 * ei(p) / L**2), load_steps=10)
    assert res.ok
    tip = (res.point0 + res.displacement) / L
    return float(np.hypot(*(tip - ref)))


def test_elastica_convergence() -> None:
    ref = elastica_tip(3.0)
    r = [elastica_error("rigid_chain", n, ref) for n in (8, 16, 32)]
    h = [elastica_error("hencky_chain", n, ref) for n in (8, 16, 32)]
    a = [elastica_error("ancf", n, ref) for n in (4, 8, 16)]
    assert 0.8 < rate(r[0], r[1]) < 1.2 and 0.8 < rate(r[1], r[2]) < 1.2
    assert 1.8 < rate(h[0], h[1]) < 2.2 and 1.8 < rate(h[1], h[2]) < 2.2
    assert rate(a[0], a[1]) > 2.0 and rate(a[1], a[2]) > 3.0
    assert h[1] < 2e-3 and a[2] < 1e-4


# ---------------------------------------------------------------------------- frequencies
BETA_L = (1.8751041, 4.6940911)


def frequency_errors(kind: str, n: int) -> np.ndarray:
    p = straight(kind, n)
    d = p.design
    rho_a = d.rho * d.width * d.thickness
    exact = np.array(BETA_L) ** 2 * np.sqrt(ei(p) / (rho_a * L**4))
    return structure.modes(p, 2, head=False).omegas / exact - 1.0


def test_cantilever_frequencies() -> None:
    r = {n: frequency_errors("rigid_chain", n) for n in (8, 16, 32)}
    h = {n: frequency_errors("hencky_chain", n) for n in (8, 16, 32)}
    for k in (0, 1):
        assert 0.8 < rate(r[16][k], r[32][k]) < 1.2  # first order
        assert 1.8 < rate(h[16][k], h[32][k]) < 2.2  # second order
    assert np.all(r[16] < 0)  # the report's chain is too soft: frequencies too low
    assert np.all(np.abs(h[16]) < 7e-3)
    a8 = frequency_errors("ancf", 8)
    assert np.all(np.abs(a8) < 1e-4)
