"""cbh_exu: curved-beam hopper simulation and optimization on Exudyn.

The physics (``geometry``, ``beams``, ``contact``, ``robots``, ``simulation``, ``analysis``) takes
typed parameters from :mod:`cbh_exu.params`; one design is evaluated by :func:`cbh_exu.evaluate.
evaluate`; Hydra configs are converted at the edge (``app.config``). The layers: ARCHITECTURE.md.
"""

from .params import HopperParams, ParameterError
from .simulation.run import Result, simulate

__all__ = ["HopperParams", "ParameterError", "Result", "simulate"]
#: the version of the package (pyproject.toml reads it; ``python -m cbh_exu --version`` prints it)
__version__ = "0.3.0"
