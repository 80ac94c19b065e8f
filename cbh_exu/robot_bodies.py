"""Compatibility shim: :class:`BodyChainRobot` lives in :mod:`cbh_exu.robots.chain_bodies` now."""

from .robots.chain_bodies import BodyChainRobot

__all__ = ["BodyChainRobot"]
