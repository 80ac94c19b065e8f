"""Which robot class assembles which ``(beam.kind, beam.formulation)``, and :func:`build_robot`.

Every chain beam of :data:`cbh_exu.beams.registry.CHAIN_BEAMS` is offered in both chain
formulations: a minimal-coordinate kinematic tree (:class:`~cbh_exu.robots.chain_tree.Robot`,
``tree``) and rigid bodies with joints in redundant coordinates
(:class:`~cbh_exu.robots.chain_bodies.BodyChainRobot`, ``bodies``). The ANCF beam is always
bodies (:class:`~cbh_exu.robots.ancf.AncfRobot`, whatever ``beam.formulation`` says). Every class
has ``from_params(p)`` and offers :class:`~cbh_exu.robots.protocol.HopperModel`.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from ..beams.registry import BEAM_KINDS, CHAIN_BEAMS
from .ancf import AncfRobot
from .chain_bodies import BodyChainRobot
from .chain_tree import Robot

if TYPE_CHECKING:
    from ..params import HopperParams
    from .protocol import HopperModel

CHAIN_FORMULATIONS = {"tree": Robot, "bodies": BodyChainRobot}

ROBOTS: dict[tuple[str, str], type] = {
    **{(kind, f): cls for kind in CHAIN_BEAMS for f, cls in CHAIN_FORMULATIONS.items()},
    **{("ancf", f): AncfRobot for f in CHAIN_FORMULATIONS},  # ANCF: bodies, always
}

FORMULATIONS = tuple(CHAIN_FORMULATIONS)
assert {kind for kind, _ in ROBOTS} == set(BEAM_KINDS), "a beam.kind without a robot"


def build_robot(p: HopperParams) -> HopperModel:
    """The robot for ``beam.kind`` and ``beam.formulation`` (see :data:`ROBOTS`)."""
    kind = p.beam.kind
    formulation = getattr(p.beam, "formulation", "tree")
    if kind not in BEAM_KINDS:
        raise ValueError(f"beam.kind '{kind}' is unknown (allowed: {', '.join(BEAM_KINDS)})")
    cls = ROBOTS.get((kind, formulation))
    if cls is None:
        raise ValueError(f"beam.formulation '{formulation}' is unknown"
                         f" (allowed: {', '.join(FORMULATIONS)})")
    return cls.from_params(p)
