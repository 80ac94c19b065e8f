"""Which robot class assembles which ``(beam.kind, beam.formulation)``, and :func:`build_robot`.

Every chain beam of :data:`cbh_exu.beams.registry.CHAIN_BEAMS` is offered in both chain
formulations: a minimal-coordinate kinematic tree (:class:`~cbh_exu.robots.chain_tree.Robot`,
``tree``) and rigid bodies with joints in redundant coordinates
(:class:`~cbh_exu.robots.chain_bodies.BodyChainRobot`, ``bodies``). The ANCF beam is always
bodies (:class:`~cbh_exu.robots.ancf.AncfRobot`, whatever ``beam.formulation`` says). Every class
has ``from_params(p)`` and offers :class:`~cbh_exu.robots.protocol.HopperModel`. The table is
read from the beam registry when asked (:func:`robot_classes`), so registering a chain beam there
is all a new chain model needs.

``robot.kind`` picks the planar robots of that table or the spatial one
(:data:`SPATIAL_ROBOTS`: every chain beam as 3-D rigid bodies,
:class:`~cbh_exu.robots.spatial.SpatialChainRobot`, whatever ``beam.formulation`` says).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from ..beams.registry import CHAIN_BEAMS, beam_kinds
from ..params import FORMULATIONS
from .ancf import AncfRobot
from .chain_bodies import BodyChainRobot
from .chain_tree import Robot
from .spatial import SpatialChainRobot

if TYPE_CHECKING:
    from ..params import HopperParams
    from .protocol import ClampedModel, HopperModel

#: the robot class of each ``beam.formulation`` (the names are the parameter's choices)
CHAIN_FORMULATIONS: dict[str, type] = dict(zip(FORMULATIONS, (Robot, BodyChainRobot), strict=True))
assert CHAIN_FORMULATIONS["tree"] is Robot and CHAIN_FORMULATIONS["bodies"] is BodyChainRobot
#: robots of the beam kinds that are not chains, one per formulation name
OTHER_ROBOTS: dict[str, type] = {"ancf": AncfRobot}


def robot_classes() -> dict[tuple[str, str], type]:
    """``{(beam.kind, beam.formulation): robot class}`` of every registered beam kind."""
    table = {(kind, f): cls for kind in CHAIN_BEAMS for f, cls in CHAIN_FORMULATIONS.items()}
    table.update({(kind, f): cls for kind, cls in OTHER_ROBOTS.items() for f in FORMULATIONS})
    return table


ROBOTS = robot_classes()  # as registered at import
assert {kind for kind, _ in ROBOTS} == set(beam_kinds()), "a beam.kind without a robot"


#: the chains' formulation the structure analyses use (minimal coordinates, same physics)
STRUCTURE_FORMULATION = "tree"


def structure_class(kind: str) -> type[ClampedModel]:
    """The robot class :mod:`cbh_exu.structure` clamps for ``beam.kind`` (the chains: the
    kinematic tree; every class offers :class:`~cbh_exu.robots.protocol.ClampedModel`)."""
    if kind not in beam_kinds():
        raise ValueError(f"beam.kind '{kind}' is unknown (allowed: {', '.join(beam_kinds())})")
    return robot_classes()[(kind, STRUCTURE_FORMULATION)]


def spatial_robots() -> dict[str, type]:
    """``{beam.kind: spatial robot class}``: every registered chain beam."""
    return dict.fromkeys(CHAIN_BEAMS, SpatialChainRobot)


def build_robot(p: HopperParams) -> HopperModel:
    """The robot for ``robot.kind``, ``beam.kind`` and ``beam.formulation`` (planar: see
    :func:`robot_classes`; spatial: :func:`spatial_robots`)."""
    kind = p.beam.kind
    formulation = getattr(p.beam, "formulation", "tree")
    if kind not in beam_kinds():
        raise ValueError(f"beam.kind '{kind}' is unknown (allowed: {', '.join(beam_kinds())})")
    if p.robot.kind == "spatial":
        cls = spatial_robots().get(kind)
        if cls is None:
            raise ValueError(f"robot.kind=spatial needs a chain beam (beam.kind"
                             f" {' or '.join(CHAIN_BEAMS)}; got '{kind}')")
        return cls.from_params(p)
    cls = robot_classes().get((kind, formulation))
    if cls is None:
        raise ValueError(f"beam.formulation '{formulation}' is unknown"
                         f" (allowed: {', '.join(FORMULATIONS)})")
    return cls.from_params(p)
