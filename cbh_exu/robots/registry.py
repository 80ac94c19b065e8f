"""Which robot class assembles which ``(beam.kind, beam.formulation)``, and :func:`build_robot`.

Every chain kind of :data:`cbh_exu.beams.registry.BEAMS` is offered in both chain formulations: a
minimal-coordinate kinematic tree (:class:`~cbh_exu.robots.chain_tree.Robot`, ``tree``) and rigid
bodies with joints in redundant coordinates (:class:`~cbh_exu.robots.chain_bodies.BodyChainRobot`,
``bodies``). A kind that is not a chain names its own robot class in its record (ANCF:
:class:`~cbh_exu.robots.ancf.AncfRobot`, whatever ``beam.formulation`` says). Every class has
``from_params(p)`` and offers :class:`~cbh_exu.robots.protocol.HopperModel`. The table is read
from the beam registry when asked, so registering a kind there is all a new model needs.

``robot.kind`` picks the planar robots of that table or the spatial one (every chain kind as 3-D
rigid bodies, :class:`~cbh_exu.robots.spatial.SpatialChainRobot`, whatever ``beam.formulation``
says).
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING

from ..beams.registry import BEAMS, beam_kinds, chain_kinds
from ..params import FORMULATIONS
from .chain_bodies import BodyChainRobot
from .chain_tree import Robot
from .spatial import SpatialChainRobot

if TYPE_CHECKING:
    from ..params import HopperParams
    from .protocol import ClampedModel, HopperModel

#: the robot class of each ``beam.formulation`` (the names are the parameter's choices)
CHAIN_FORMULATIONS: dict[str, type] = dict(zip(FORMULATIONS, (Robot, BodyChainRobot), strict=True))
assert CHAIN_FORMULATIONS["tree"] is Robot and CHAIN_FORMULATIONS["bodies"] is BodyChainRobot
#: the chains' formulation the structure analyses use (minimal coordinates, same physics)
STRUCTURE_FORMULATION = "tree"


def _unknown(kind: str) -> ValueError:
    return ValueError(f"beam.kind '{kind}' is unknown (allowed: {', '.join(beam_kinds())})")


def robot_class(kind: str, formulation: str) -> type:
    """The class that assembles ``(beam.kind, beam.formulation)``."""
    b = BEAMS.get(kind)
    if b is None:
        raise _unknown(kind)
    if formulation not in FORMULATIONS:
        raise ValueError(f"beam.formulation '{formulation}' is unknown"
                         f" (allowed: {', '.join(FORMULATIONS)})")
    if b.chain is not None:
        return CHAIN_FORMULATIONS[formulation]
    module, _, name = b.robot.partition(":")
    package = __name__.rsplit(".", 2)[0]  # the package's own name (the FMU imports it as another)
    return getattr(importlib.import_module(f"{package}.{module}"), name)


def robot_classes() -> dict[tuple[str, str], type]:
    """``{(beam.kind, beam.formulation): robot class}`` of every registered beam kind."""
    return {(kind, f): robot_class(kind, f) for kind in beam_kinds() for f in FORMULATIONS}


ROBOTS = robot_classes()  # as registered at import


def structure_class(kind: str) -> type[ClampedModel]:
    """The robot class :mod:`cbh_exu.analysis.structure` clamps for ``beam.kind`` (the chains:
    the kinematic tree; every class offers :class:`~cbh_exu.robots.protocol.ClampedModel`)."""
    if kind not in BEAMS:
        raise _unknown(kind)
    return robot_class(kind, STRUCTURE_FORMULATION)


def spatial_robots() -> dict[str, type]:
    """``{beam.kind: spatial robot class}``: every registered chain kind."""
    return dict.fromkeys(chain_kinds(), SpatialChainRobot)


def build_robot(p: HopperParams, *, static: bool = False) -> HopperModel:
    """The robot for ``robot.kind``, ``beam.kind`` and ``beam.formulation`` (planar: see
    :func:`robot_class`; spatial: every chain kind as 3-D rigid bodies). ``static``: the system
    a static start solves for it (:func:`cbh_exu.simulation.start.static_equilibrium`; its
    ``static_placement`` maps the solution onto the robot): the planar robots themselves, the
    spatial robot's :meth:`~cbh_exu.robots.spatial.SpatialChainRobot.static_twin`."""
    if p.robot.kind == "spatial":
        if p.beam.kind not in BEAMS:
            raise _unknown(p.beam.kind)
        if BEAMS[p.beam.kind].chain is None:
            raise ValueError(f"robot.kind=spatial needs a chain beam (beam.kind"
                             f" {' or '.join(chain_kinds())}; got '{p.beam.kind}')")
        return SpatialChainRobot.from_params(p, static=static)
    return robot_class(p.beam.kind, getattr(p.beam, "formulation", "tree")).from_params(p)
