"""Compatibility shim: :class:`AncfRobot` lives in :mod:`cbh_exu.robots.ancf` now."""


from ._compat import moved
from .robots.ancf import AncfRobot

__all__ = ["AncfRobot"]

moved(__name__,
      'cbh_exu.robots.ancf')
