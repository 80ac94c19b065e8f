"""Beam models: how the curved beam between foot and head is discretized.

- :mod:`.chain` -- rigid-body chains with torsional spring-dampers (the report's model and a
  convergent Hencky variant); they become links of one minimal-coordinate kinematic tree.
"""

from .chain import ChainBeam, rigid_chain

__all__ = ["ChainBeam", "rigid_chain"]
