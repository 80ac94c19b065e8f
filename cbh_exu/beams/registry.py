"""The beam kinds: one record per ``beam.kind``, the one place a beam model is registered.

A :class:`BeamKind` says everything the package needs to know about a beam model: its label in
plots and tables; for a **chain** (rigid bodies joined by torsional springs) the builder
``HopperParams -> ChainBeam`` (its own module under :mod:`cbh_exu.beams`; both chain
formulations, tree and bodies, assemble it); for a beam that is not a chain, the robot class
that assembles it (``"module:Class"``, the module named within the package, e.g.
``"robots.ancf:AncfRobot"``: the FMU loads the package under another name; a
:class:`~cbh_exu.robots.protocol.HopperModel` with the
:class:`~cbh_exu.robots.protocol.ClampedModel` hooks, like ANCF's); whether its robot carries
index-3 joint constraints whatever ``beam.formulation`` says (generalized-α needs ρ∞ < 1
then); and the element counts ``task=fidelity`` compares by default.

Adding :data:`BEAMS` ``[name] = BeamKind(...)`` (at import, or at run time with
:func:`register`: a study's workers get it from their parent) makes ``beam.kind=name`` valid
everywhere: validation, both chain formulations, the structure analyses, sweeps and searches,
the fidelity comparison, ``--help`` and the FMU's description.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING

from .chain import ChainBeam, rigid_chain
from .hencky import hencky_chain

if TYPE_CHECKING:
    from ..params import HopperParams

__all__ = ["BEAMS", "BUILT_IN", "BeamKind", "beam_kinds", "beam_kinds_text", "beam_label",
           "chain_beam", "chain_kinds", "constrained_kinds", "fidelity_counts",
           "has_joint_constraints", "register", "robot_path"]

#: element counts task=fidelity compares by default (chains: first order O(1/N) or O(1/N²))
CHAIN_COUNTS = (8, 16, 32)


@dataclass(frozen=True)
class BeamKind:
    """One ``beam.kind`` (module docstring)."""

    label: str = ""  # what plots and tables call it ("": its name)
    chain: Callable[[HopperParams], ChainBeam] | None = None  # a chain model's builder
    robot: str = ""  # not a chain: "module:Class" of its robot, the module within the package
    constrained: bool = False  # index-3 joint constraints whatever beam.formulation says
    fidelity_counts: tuple[int, ...] = CHAIN_COUNTS  # task=fidelity's default element counts

    def __post_init__(self) -> None:
        if (self.chain is None) == (not self.robot):
            raise ValueError(f"beam kind {self.label!r}: give either a chain builder or a robot"
                             " class ('module:Class'), one of the two")


BEAMS: dict[str, BeamKind] = {
    "rigid_chain": BeamKind("rigid chain (the report's)", chain=rigid_chain),
    "hencky_chain": BeamKind("Hencky chain", chain=hencky_chain),  # convergent (trapezoidal)
    # ANCF cable elements clamped to foot and head: its own robot; the clamps are joints
    "ancf": BeamKind("ANCF cable", robot="robots.ancf:AncfRobot", constrained=True,
                     fidelity_counts=(4, 8, 16)),
}
#: the package's own kinds (a study's workers get any other from their parent)
BUILT_IN: dict[str, BeamKind] = dict(BEAMS)


def register(name: str, kind: BeamKind) -> None:
    """Make ``beam.kind=name`` a beam model (module docstring)."""
    BEAMS[name] = kind


def beam_kinds() -> tuple[str, ...]:
    """Every ``beam.kind`` the package accepts (the chains first), read when asked, so that a
    kind registered at run time is accepted too."""
    return (*chain_kinds(), *(k for k, b in BEAMS.items() if b.chain is None))


def chain_kinds() -> tuple[str, ...]:
    """The kinds that are chains (assembled by both chain formulations)."""
    return tuple(k for k, b in BEAMS.items() if b.chain is not None)


def constrained_kinds() -> tuple[str, ...]:
    """The kinds whose robot carries index-3 constraints whatever ``beam.formulation`` says."""
    return tuple(k for k, b in BEAMS.items() if b.constrained)


def has_joint_constraints(kind: str, formulation: str) -> bool:
    """Whether the robot of ``(beam.kind, beam.formulation)`` has index-3 constraints (a chain
    has them in the ``bodies`` formulation)."""
    b = BEAMS.get(kind)
    return b is not None and (b.constrained or (b.chain is not None and formulation == "bodies"))


def chain_beam(p: HopperParams) -> ChainBeam:
    """The chain of ``beam.kind`` (rigid_chain: the report's; hencky_chain: the convergent one)."""
    b = BEAMS.get(p.beam.kind)
    if b is None or b.chain is None:
        raise ValueError(f"beam.kind '{p.beam.kind}' is not a chain (allowed:"
                         f" {', '.join(chain_kinds())})")
    return b.chain(p)


def robot_path(kind: str) -> str:
    """``"module:Class"`` of the robot of a kind that is not a chain ('' for a chain)."""
    return BEAMS[kind].robot


def beam_label(kind: str) -> str:
    """The name plots and tables give ``kind`` (its record's label, else the kind itself)."""
    b = BEAMS.get(kind)
    return b.label if b is not None and b.label else kind


def fidelity_counts(kind: str) -> tuple[int, ...]:
    """The element counts ``task=fidelity`` compares for ``kind`` by default."""
    b = BEAMS.get(kind)
    return b.fidelity_counts if b is not None else ()


def beam_kinds_text(sep: str = ", ", last: str = " or ") -> str:
    """The beam kinds as a phrase for help and descriptions: "rigid_chain, hencky_chain or ancf"."""
    kinds = beam_kinds()
    return kinds[0] if len(kinds) == 1 else sep.join(kinds[:-1]) + last + kinds[-1]
