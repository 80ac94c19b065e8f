"""Robots: one hopper (foot, beam, head, rotor, ground contact) assembled into one Exudyn system.

- :mod:`.protocol` -- :class:`HopperModel`, what every robot offers;
- :mod:`.foot` -- the foot's contact points and the contact load (shared by all);
- :mod:`.parts` -- rotor properties and outputs, the energy of a chain;
- :mod:`.chain_base`, :mod:`.chain_tree`, :mod:`.chain_bodies` -- the chain formulations;
- :mod:`.ancf` -- the ANCF beam robot;
- :mod:`.contact_symbolic` -- the contact law as C++-evaluated symbolic connectors;
- :mod:`.spatial`, :mod:`.spatial_contact` -- the spatial robot (``robot.kind = spatial``): the
  chain as 3-D rigid bodies, the four-corner contact in the ground plane;
- :mod:`.registry` -- ``{(beam.kind, beam.formulation): class}``, the spatial robots and
  :func:`build_robot`.
"""

from .protocol import HopperModel
from .registry import ROBOTS, build_robot

__all__ = ["ROBOTS", "HopperModel", "build_robot"]
