"""Compatibility shim: the symbolic (C++) contact lives in :mod:`cbh_exu.robots.contact_symbolic`
now (``FOOT_LINK`` in :mod:`cbh_exu.robots.chain_tree`)."""


from ._compat import moved
from .robots.chain_tree import FOOT_LINK
from .robots.contact_symbolic import SymbolicContact

__all__ = ["FOOT_LINK", "SymbolicContact"]

moved(__name__,
      'cbh_exu.robots.contact_symbolic')
