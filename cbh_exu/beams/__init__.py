"""Beam models: how the curved beam between foot and head is discretized.

- :mod:`.layout` -- the design's head (the last of ``design.head_n_chords`` chords) and the
  elastic part before it, the same for every beam model;
- :mod:`.chain` -- rigid-body chains with torsional spring-dampers (the report's model);
- :mod:`.hencky` -- the convergent Hencky chain;
- :mod:`.ancf` -- ANCF cable elements (the continuum beam; its robot is
  :mod:`cbh_exu.robots.ancf`);
- :mod:`.registry` -- the beam kinds: one :class:`~.registry.BeamKind` record each (``BEAMS``).
"""

from .chain import ChainBeam, rigid_chain

__all__ = ["ChainBeam", "rigid_chain"]
