"""Compatibility shim: :class:`BodyChainRobot` lives in :mod:`cbh_exu.robots.chain_bodies` now."""


from ._compat import moved
from .robots.chain_bodies import BodyChainRobot

__all__ = ["BodyChainRobot"]

moved(__name__,
      'cbh_exu.robots.chain_bodies')
