"""The old import paths of version 0.1: one warning for all of them (see ARCHITECTURE.md)."""

from __future__ import annotations

import sys
import warnings
from types import ModuleType


def moved(old: str, new: str) -> None:
    """Warn, from the old module ``old`` being imported, that its code lives in ``new`` now."""
    warnings.warn(f"{old} is an old import path, kept for old code: import from {new}"
                  " (ARCHITECTURE.md)", DeprecationWarning, stacklevel=3)


def alias(old: str, module: ModuleType) -> None:
    """Make ``import old`` give ``module`` itself (names and monkeypatching reach it), warning."""
    sys.modules[old] = module
    moved(old, module.__name__)
