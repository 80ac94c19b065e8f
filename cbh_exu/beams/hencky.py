"""Convergent rigid chain (Hencky bar-chain) for the curved beam.

The report's chain (:func:`cbh_exu.beams.chain.rigid_chain`) puts one spring k = E·I/l at the lower
end of every element, including the clamp at the foot, and makes the top element rigid with the
head. Read as a quadrature of the bending compliance ∫ M²/(2·E·I) ds, that is a one-sided
(rectangle) rule: every spring stands for the full element above it, so the clamp spring is too
soft by a factor 2 and the top element's curvature is lost. Its tip deflection, and hence its
stiffness and frequencies, converge to Euler–Bernoulli only at first order, error ≈ c/N.

Hencky bar-chain, derived as the trapezoidal rule
-------------------------------------------------
Cut the elastic beam of length S at the n+1 equal-chord nodes s_0 = 0 (clamp at the foot) …
s_n = S (clamp at the head) into n rigid bars of chord length l. A joint spring k_i at node i
lumps the bending compliance of the arc it represents, k_i = E·I/(length of that arc):

- interior nodes i = 1 … n−1 represent [s_i − l/2, s_i + l/2]: k = E·I/l;
- the clamp at the foot (node 0) represents only the half element [0, l/2]: k_0 = 2·E·I/l;
- the clamp at the head (node n) likewise: k_N = 2·E·I/l, a spring between the last bar and the
  rigid head.

For a cantilever under a tip load the joint rotations are M(s_i)/k_i and the tip deflection is
exactly the trapezoidal rule of ∫ M(s)·(S − s)/(E·I) ds, so the error is O(1/N²) (for the straight
cantilever δ_N = δ·(1 + 1/(2·N²))); large deflections and frequencies (lumped bar masses, also a
second-order rule) converge at second order as well.

Differences from the report's chain
-----------------------------------
- k_0 = 2·E·I/l instead of E·I/l at the foot;
- the beam is elastic up to the head base, where it is clamped to the rigid head fixed by the
  design (:mod:`cbh_exu.beams.layout`, the same head as every beam model): the elastic curve is
  cut into n = ``beam.n_elements`` − 1 bars, the head chord is the last segment, joined by a
  spring 2·E·I/l. The chain has n + 1 = N segments and N joint springs.
- Joint damping is Kelvin–Voigt-like so that it converges too: the report's d_elem is read as the
  damping of the report's chain at its chord length l_16 (:func:`bending_damping`), i.e. a bending
  damping d_b = d_elem·l_16 [N·m²·s]; joint i gets d_i = d_b·k_i/(E·I) (∝ its stiffness).
"""

from __future__ import annotations

import numpy as np

from .chain import ChainBeam, bending_damping, chain_with_head, discretize_design
from .layout import design_layout

__all__ = ["bending_damping", "hencky_chain"]


def hencky_chain(p) -> ChainBeam:
    """Hencky bar-chain of ``beam.n_elements`` − 1 bars plus the rigid head (see module doc)."""
    layout = design_layout(p)
    disc = discretize_design(p, layout)
    d = p.design
    k = d.E * d.second_moment_I / disc.element_length
    stiffness = np.full(disc.n_elements + 1, k)
    stiffness[0] = 2.0 * k
    stiffness[-1] = 2.0 * k
    return chain_with_head(p, disc, layout, stiffness)
