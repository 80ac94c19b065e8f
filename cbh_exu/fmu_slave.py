"""Old name of :mod:`cbh_exu.fmu.slave` (the FMU's modules live in the package ``cbh_exu.fmu``).

``import cbh_exu.fmu_slave`` gives that very module (not a copy), so its names and monkeypatching
keep working; new code imports :mod:`cbh_exu.fmu.slave`.
"""

from ._compat import alias
from .fmu import slave as _module

alias(__name__, _module)
