"""Beam models against Euler–Bernoulli closed forms, with increasing N (textbook exercises).

Observed (E = 69 GPa, w = 30 mm, t = 1.1 mm; linearized unless stated; N = beam.n_elements,
n = N − 1 elastic elements):

=====================================  ==================  ==================  ===============
check                                  rigid_chain         hencky_chain        ancf
=====================================  ==================  ==================  ===============
straight cantilever F·L³/(3EI)         (3n+1)/(2n²) exact  1/(2n²) exactly     < 1e-8 (N ≥ 2)
15π/16 arc, load along z               O(n⁻¹), 3.9e-3@16   O(n⁻²), 2.3e-4@16   2.4e-3@16, 6e-5@32
15π/16 arc, load along x               0.082@16 (O(n⁻¹))   1.6e-3@16 (O(n⁻²))  6e-4@16, 2e-5@32
elastica P·L²/EI = 3, tip (x, z)       O(n⁻¹)              O(n⁻²), 1.2e-3@16   1.8e-3@8, 8e-5@16
β₁L, β₂L of the straight cantilever    O(n⁻¹)              O(n⁻²)              < 2e-4@8
=====================================  ==================  ==================  ===============

(Perpendicular to the load the report's soft clamp spring makes its chain first order.)

The elastic beam is the design's curve up to the head base (the last of 16 equal chords is the
rigid head, cbh_exu/beams/layout.py), cut into n = N − 1 elements: a straight "curve" of length L
has an elastic part of L_e = 15·L/16, a semicircle an arc of 15π/16. Loads act at the beam's end
(the head base); closed forms are for that elastic part, orders are observed against n.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_bvp

from cbh_exu.analysis import structure
from cbh_exu.params import HopperParams

L = 0.3
R = 0.15
L_E = 15 * L / 16  # elastic part of the straight beam [m]
ALPHA = 15 * np.pi / 16  # angle of the semicircle's elastic arc [rad]


def straight(kind: str, n: int) -> HopperParams:
    return HopperParams().replace(design={"shape": "polyline", "points": ((0.0, 0.0), (L, 0.0))},
                                  beam={"kind": kind, "n_elements": n})


def semicircle(kind: str, n: int) -> HopperParams:
    return HopperParams().replace(design={"shape": "circle", "radius": R},
                                  beam={"kind": kind, "n_elements": n})


def ei(p: HopperParams) -> float:
    return p.design.E * p.design.second_moment_I


def rate(e1: float, e2: float, n1: int = 8, n2: int = 16) -> float:
    """Observed order from errors at N = n1 and n2 (n − 1 elastic elements each)."""
    return float(np.log(abs(e1) / abs(e2)) / np.log((n2 - 1) / (n1 - 1)))


# ---------------------------------------------------------------------------- straight cantilever
def cantilever_error(kind: str, n: int) -> float:
    p = straight(kind, n)
    d = structure.linear_response(p, (0.0, 1.0))
    return d[1] / (L_E**3 / (3 * ei(p))) - 1.0


def test_straight_cantilever_rigid_chain_first_order() -> None:
    e = [cantilever_error("rigid_chain", n) for n in (8, 16, 32)]
    assert all(x > 0 for x in e)  # the report's chain is too soft
    assert 0.9 < rate(e[0], e[1]) < 1.1 and 0.9 < rate(e[1], e[2], 16, 32) < 1.1
    # n springs k = EI/l at the lower ends of n chords: Σ (L_e − i·l)²·l/EI = (3n+1)/(2n²) too soft
    for big_n, err in zip((8, 16, 32), e, strict=True):
        n = big_n - 1
        assert err == pytest.approx((3 * n + 1) / (2 * n**2), rel=1e-6)


@pytest.mark.parametrize("n", (2, 4, 8, 16, 32))
def test_straight_cantilever_hencky_trapezoidal(n: int) -> None:
    bars = n - 1
    assert cantilever_error("hencky_chain", n) == pytest.approx(1 / (2 * bars**2), rel=1e-6)


@pytest.mark.parametrize("n", (2, 8))
def test_straight_cantilever_ancf_exact(n: int) -> None:
    assert abs(cantilever_error("ancf", n)) < 1e-7  # cubic Hermite elements: exact


# ---------------------------------------------------------------------------- semicircle
def arc_compliance(u: tuple[float, float], alpha: float = ALPHA) -> float:
    """δ·EI/R³ of the tip of a circular arc clamped at φ = 0 (points R·(−sin φ, 1 − cos φ),
    φ in [0, α]) under a unit tip load along ``u``, in its own direction (Castigliano:
    δ = ∫ M²/EI ds with M(φ) = (r_tip − r(φ)) × u). For α = π: π/2 along z, 3π/2 along x."""
    from scipy.integrate import quad

    def m(phi: float) -> float:
        dx = -np.sin(alpha) + np.sin(phi)
        dz = -np.cos(alpha) + np.cos(phi)
        return dx * u[1] - dz * u[0]

    return quad(lambda phi: m(phi) ** 2, 0.0, alpha, epsabs=0, epsrel=1e-13)[0]


def test_arc_compliance_is_the_semicircle_closed_form() -> None:
    assert arc_compliance((0.0, 1.0), np.pi) == pytest.approx(np.pi / 2, rel=1e-12)
    assert arc_compliance((1.0, 0.0), np.pi) == pytest.approx(3 * np.pi / 2, rel=1e-12)


def semicircle_errors(kind: str, n: int) -> tuple[float, float]:
    """Relative errors of δ_z (load along z) and δ_x (load along x) at the beam end."""
    p = semicircle(kind, n)
    unit = R**3 / ei(p)
    along = structure.linear_response(p, (0.0, 1.0))[1] / (arc_compliance((0, 1)) * unit) - 1.0
    perp = structure.linear_response(p, (1.0, 0.0))[0] / (arc_compliance((1, 0)) * unit) - 1.0
    return along, perp


def test_semicircle_chains() -> None:
    r = {n: semicircle_errors("rigid_chain", n) for n in (8, 16, 32)}
    h = {n: semicircle_errors("hencky_chain", n) for n in (8, 16, 32)}
    for k in (0, 1):  # the 15π/16 arc is not symmetric: the clamp spring carries moment both ways
        assert 0.85 < rate(r[8][k], r[16][k]) < 1.1 and 0.9 < rate(r[16][k], r[32][k], 16, 32) < 1.1
        assert 1.9 < rate(h[8][k], h[16][k]) < 2.1 and 1.9 < rate(h[16][k], h[32][k], 16, 32) < 2.1
    assert abs(h[16][0]) < 2e-3 and abs(h[16][1]) < 2e-3  # N = 16, the report's N
    assert r[16][1] > 0.05  # the report's chain is 8 % too soft along x


def test_semicircle_ancf() -> None:
    e = {n: semicircle_errors("ancf", n) for n in (4, 8, 16, 32)}
    for k in (0, 1):
        errs = [abs(e[n][k]) for n in (4, 8, 16, 32)]
        assert all(a > b for a, b in zip(errs, errs[1:], strict=False))  # falls with N
        assert rate(errs[1], errs[2]) > 2.5 and rate(errs[2], errs[3], 16, 32) > 3.0  # > chains
    assert abs(e[16][0]) < 3e-3 and abs(e[16][1]) < 1e-3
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
    res = structure.static_response(p, (0.0, 3.0 * ei(p) / L_E**2), load_steps=10)
    assert res.ok
    tip = (res.point0 + res.displacement) / L_E
    return float(np.hypot(*(tip - ref)))


def test_elastica_convergence() -> None:
    ref = elastica_tip(3.0)
    r = [elastica_error("rigid_chain", n, ref) for n in (8, 16, 32)]
    h = [elastica_error("hencky_chain", n, ref) for n in (8, 16, 32)]
    a = [elastica_error("ancf", n, ref) for n in (4, 8, 16)]
    assert 0.8 < rate(r[0], r[1]) < 1.2 and 0.8 < rate(r[1], r[2], 16, 32) < 1.2
    assert 1.8 < rate(h[0], h[1]) < 2.2 and 1.8 < rate(h[1], h[2], 16, 32) < 2.2
    assert rate(a[0], a[1], 4, 8) > 2.0 and rate(a[1], a[2]) > 3.0
    assert h[1] < 2e-3 and a[2] < 1e-4


# ---------------------------------------------------------------------------- frequencies
BETA_L = (1.8751041, 4.6940911)


def frequency_errors(kind: str, n: int) -> np.ndarray:
    p = straight(kind, n)
    d = p.design
    rho_a = d.rho * d.width * d.thickness
    exact = np.array(BETA_L) ** 2 * np.sqrt(ei(p) / (rho_a * L_E**4))
    return structure.modes(p, 2, head=False).omegas / exact - 1.0


def test_cantilever_frequencies() -> None:
    r = {n: frequency_errors("rigid_chain", n) for n in (8, 16, 32)}
    h = {n: frequency_errors("hencky_chain", n) for n in (8, 16, 32)}
    for k in (0, 1):
        assert 0.8 < rate(r[16][k], r[32][k], 16, 32) < 1.2  # first order
        assert 1.8 < rate(h[16][k], h[32][k], 16, 32) < 2.2  # second order
    assert np.all(r[16] < 0)  # the report's chain is too soft: frequencies too low
    assert np.all(np.abs(h[16]) < 8e-3)  # 15 bars
    a8 = frequency_errors("ancf", 8)
    assert np.all(np.abs(a8) < 2e-4)  # 7 elements
