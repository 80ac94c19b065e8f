"""Old name of :mod:`cbh_exu.fmu.build` (the FMU's modules live in the package ``cbh_exu.fmu``).

``import cbh_exu.fmu_build`` gives that very module (not a copy), so its names and monkeypatching
keep working; new code imports :mod:`cbh_exu.fmu.build`.
"""

import sys
import warnings

from .fmu import build as _module

sys.modules[__name__] = _module

warnings.warn(
    'cbh_exu.fmu_build is an old import path, kept for old code: import from '
    'cbh_exu.fmu.build (ARCHITECTURE.md)',
    DeprecationWarning, stacklevel=2)
