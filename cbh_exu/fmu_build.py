"""Old name of :mod:`cbh_exu.fmu.build` (the FMU's modules live in the package ``cbh_exu.fmu``).

``import cbh_exu.fmu_build`` gives that very module (not a copy), so its names and monkeypatching
keep working; new code imports :mod:`cbh_exu.fmu.build`.
"""

from ._compat import alias
from .fmu import build as _module

alias(__name__, _module)
