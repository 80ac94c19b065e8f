"""cbh_exu: curved-beam hopper simulation and optimization on Exudyn.

The physics modules (``geometry``, ``beams``, ``contact``, ``robots``, ``simulation``, ``metrics``)
take typed parameters from :mod:`cbh_exu.params`; configs are converted at the edge (``config``).
"""

from .params import HopperParams, ParameterError
from .simulation.run import Result, simulate

__all__ = ["HopperParams", "ParameterError", "Result", "simulate"]
__version__ = "0.1.0"
