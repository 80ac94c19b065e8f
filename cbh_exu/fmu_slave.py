"""Old name of :mod:`cbh_exu.fmu.slave` (the FMU's modules live in the package ``cbh_exu.fmu``).

``import cbh_exu.fmu_slave`` gives that very module (not a copy), so its names and monkeypatching
keep working; new code imports :mod:`cbh_exu.fmu.slave`.
"""

import sys
import warnings

from .fmu import slave as _module

sys.modules[__name__] = _module

warnings.warn(
    'cbh_exu.fmu_slave is an old import path, kept for old code: import from '
    'cbh_exu.fmu.slave (ARCHITECTURE.md)',
    DeprecationWarning, stacklevel=2)
