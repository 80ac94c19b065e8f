"""Compatibility shim: the symbolic (C++) contact lives in :mod:`cbh_exu.robots.contact_symbolic`
now (``FOOT_LINK`` in :mod:`cbh_exu.robots.chain_tree`)."""

import warnings

from .robots.chain_tree import FOOT_LINK
from .robots.contact_symbolic import SymbolicContact

__all__ = ["FOOT_LINK", "SymbolicContact"]

warnings.warn(
    'cbh_exu.contact_symbolic is an old import path, kept for old code: import from '
    'cbh_exu.robots.contact_symbolic (ARCHITECTURE.md)',
    DeprecationWarning, stacklevel=2)
