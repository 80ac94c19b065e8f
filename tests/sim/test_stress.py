"""Bending stress (cbh_exu.analysis.stress) against closed forms and across beam models.

A beam bent uniformly from a circular arc of radius R0 into one of radius R1 carries
σ = E·(t/2)·|1/R1 − 1/R0| at its outer fibre everywhere (Euler–Bernoulli). The arcs are written
here from trigonometry, not from the package's geometry.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from cbh_exu.beams.chain import rigid_chain
from cbh_exu.beams.stress import ancf_stress, chain_joint_deviations, chain_stress
from cbh_exu.checks import validate
from cbh_exu.evaluate import evaluate
from cbh_exu.params import HopperParams, ParameterError

E, T, W = 69e9, 1.1e-3, 0.03


def arc_coords(radius: float, length: float, n: int, angle0: float = 0.0,
               origin: tuple[float, float] = (0.0, 0.0)) -> np.ndarray:
    """ANCF nodal coordinates (x, z, x', z') of n elements on an arc (radius inf: straight)."""
    s = np.linspace(0.0, length, n + 1)
    phi = angle0 + (s / radius if math.isfinite(radius) else 0.0 * s)
    if math.isfinite(radius):
        x = radius * (np.sin(phi) - math.sin(angle0))
        z = -radius * (np.cos(phi) - math.cos(angle0))
    else:
        x, z = s * math.cos(angle0), s * math.sin(angle0)
    return np.stack([x + origin[0], z + origin[1], np.cos(phi), np.sin(phi)], axis=1)


@pytest.mark.parametrize("r0,r1", [(math.inf, 0.4), (0.15, 0.25), (0.15, 0.1)])
def test_ancf_stress_of_a_uniformly_bent_arc(r0, r1):
    """Nodes on the arcs (cubic Hermite between them): σ → E·t/2·Δκ at second order in the
    element length; a rigid motion of the reference is stress free."""
    length = 0.45
    expected = E * T / 2 * abs(1 / r1 - (1 / r0 if math.isfinite(r0) else 0.0))
    errors = []
    for n in (12, 24):
        ref = arc_coords(r0, length, n)
        # the bent beam: same arc length, moved and turned as a whole
        bent = arc_coords(r1, length, n, angle0=0.7, origin=(0.3, -0.1))
        st = ancf_stress(bent[None], ref, length / n, E, T)
        assert st.sigma.shape == (1, n * 5)
        errors.append(float(np.max(np.abs(st.sigma[0] / expected - 1.0))))
        moved = arc_coords(r0, length, n, angle0=1.1, origin=(2.0, 0.5))
        assert np.max(ancf_stress(moved[None], ref, length / n, E, T).sigma) < 1e-6 * expected
    assert errors[1] < 1e-2, errors
    assert errors[1] < errors[0] / 3.5 or errors[0] < 1e-9, errors  # 2nd order (exact: straight)


def test_chain_stress_of_a_uniformly_bent_arc():
    """The report's chain on a circle of R0 (equal chords l) bent into R1: each interior joint
    turns by 2·asin(l/2R1) − 2·asin(l/2R0) ≈ l·Δκ, its spring E·I/l gives σ = E·t/2·Δκ."""
    r0, r1 = 0.1516, 0.11
    p = HopperParams().replace(design={"shape": "circle", "radius": r0})
    beam = rigid_chain(p)
    l = float(beam.lengths[0])
    np.testing.assert_allclose(beam.lengths, l, rtol=1e-9)  # the head chord is one of the 16
    turn = 2 * math.asin(l / (2 * r1)) - 2 * math.asin(l / (2 * r0))
    dev = np.full(beam.n_segments, turn)
    dev[0] = turn / 2  # the first chord against the foot's tangent: half a chord's turn
    angles = np.cumsum(beam.rest_angles + dev)[None, :]
    d = chain_joint_deviations(np.zeros(1), angles, beam.rest_angles)
    sigma = chain_stress(beam.stiffness, d, p.design.width, p.design.thickness)[0]
    # the chord's own measure of curvature change, Δβ/l: exact for the chain
    np.testing.assert_allclose(sigma[1:], E * T / 2 * abs(turn) / l, rtol=1e-12)
    np.testing.assert_allclose(sigma[0], E * T / 4 * abs(turn) / l, rtol=1e-12)
    # the continuum's Δκ: within the chords' O((l/R)^2) (l/R1 = 0.27 here)
    expected = E * T / 2 * abs(1 / r1 - 1 / r0)
    np.testing.assert_allclose(sigma[1:], expected, rtol=1e-2)


def test_hencky_chain_and_ancf_agree_on_the_peak_stress():
    """Two independent beam models and stress formulas (joint springs vs Hermite curvature):
    the peak over the first second of a hop agrees within 3 %."""
    peaks = {}
    for kind, n in (("hencky_chain", 16), ("ancf", 8)):
        p = HopperParams().replace(sim={"t_end": 1.0}, beam={"kind": kind, "n_elements": n})
        m = evaluate(p).metrics
        assert m["ok"], m["reason"]
        peaks[kind] = m["max_bending_stress"]
        assert 0 <= m["max_stress_position"] <= 1 and 0 <= m["t_max_stress"] <= 1.0
    assert peaks["ancf"] == pytest.approx(peaks["hencky_chain"], rel=0.03)
    assert 10e6 < peaks["ancf"] < 241e6  # Table 4.1 bends well but stays elastic


def test_a_yielding_beam_is_not_a_success():
    p = HopperParams().replace(sim={"t_end": 0.5})
    good = evaluate(p).metrics
    assert good["ok"] and not good["fallen"] and good["success"] and not good["yielded"]
    assert good["stress_ratio"] == pytest.approx(good["max_bending_stress"] / 241e6, rel=1e-12)
    weak = evaluate(p.replace(design={"yield_strength": 0.5 * good["max_bending_stress"]})).metrics
    assert weak["ok"] and not weak["fallen"]
    assert weak["yielded"] and not weak["success"] and weak["stress_ratio"] == pytest.approx(2.0)


def test_yield_strength_defaults_and_validation():
    assert HopperParams().design.sigma_y == 241e6  # aluminium 6061-T6, minimum specified
    assert HopperParams().replace(design={"material": "steel"}).design.sigma_y == 248e6
    assert HopperParams().replace(design={"yield_strength": 5e8}).design.sigma_y == 5e8
    with pytest.raises(ParameterError, match="design.yield_strength"):
        validate(HopperParams().replace(design={"yield_strength": -1.0}))
