"""The chain beam builders by ``beam.kind``: the one place a new chain beam model is registered.

A chain beam model is a function ``HopperParams -> ChainBeam`` (its own module under
:mod:`cbh_exu.beams`); adding it to :data:`CHAIN_BEAMS` makes it a ``beam.kind`` every chain
formulation (tree, bodies) and :mod:`cbh_exu.robots.registry` accept.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING

from .chain import ChainBeam, rigid_chain
from .hencky import hencky_chain

if TYPE_CHECKING:
    from ..params import HopperParams

CHAIN_BEAMS: dict[str, Callable[[HopperParams], ChainBeam]] = {
    "rigid_chain": rigid_chain,  # the report's chain
    "hencky_chain": hencky_chain,  # the convergent (trapezoidal) chain
}

#: beam kinds that are not chains: their own robot (``ancf``: :mod:`cbh_exu.robots.ancf`)
OTHER_BEAMS: tuple[str, ...] = ("ancf",)
#: beam kinds whose robot carries algebraic (index-3) constraints whatever ``beam.formulation``
#: says (a chain has them in the ``bodies`` formulation): generalized-α needs ρ∞ < 1 there
CONSTRAINED_KINDS: frozenset[str] = frozenset({"ancf"})


def has_joint_constraints(kind: str, formulation: str) -> bool:
    """Whether the robot of ``(beam.kind, beam.formulation)`` has index-3 constraints."""
    return kind in CONSTRAINED_KINDS or (kind in CHAIN_BEAMS and formulation == "bodies")


#: what plots and tables call a beam kind (a kind not listed is called by its name)
BEAM_LABELS: dict[str, str] = {
    "rigid_chain": "rigid chain (the report's)",
    "hencky_chain": "Hencky chain",
    "ancf": "ANCF cable",
}


def beam_kinds() -> tuple[str, ...]:
    """Every ``beam.kind`` the package accepts (the chains first), read when asked, so that a
    chain registered in :data:`CHAIN_BEAMS` at run time is accepted too."""
    return (*CHAIN_BEAMS, *OTHER_BEAMS)


BEAM_KINDS = beam_kinds()  # as registered at import


def chain_beam(p: HopperParams) -> ChainBeam:
    """The chain of ``beam.kind`` (rigid_chain: the report's; hencky_chain: the convergent one)."""
    builder = CHAIN_BEAMS.get(p.beam.kind)
    if builder is None:
        raise ValueError(f"beam.kind '{p.beam.kind}' is not a chain (allowed:"
                         f" {', '.join(CHAIN_BEAMS)})")
    return builder(p)


def beam_label(kind: str) -> str:
    """The name plots and tables give ``kind`` (:data:`BEAM_LABELS`, else the kind itself)."""
    return BEAM_LABELS.get(kind, kind)


def beam_kinds_text(sep: str = ", ", last: str = " or ") -> str:
    """The beam kinds as a phrase for help and descriptions: "rigid_chain, hencky_chain or ancf"."""
    kinds = beam_kinds()
    return kinds[0] if len(kinds) == 1 else sep.join(kinds[:-1]) + last + kinds[-1]
