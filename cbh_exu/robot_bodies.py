"""Compatibility shim: :class:`BodyChainRobot` lives in :mod:`cbh_exu.robots.chain_bodies` now."""

import warnings

from .robots.chain_bodies import BodyChainRobot

__all__ = ["BodyChainRobot"]

warnings.warn(
    'cbh_exu.robot_bodies is an old import path, kept for old code: import from '
    'cbh_exu.robots.chain_bodies (ARCHITECTURE.md)',
    DeprecationWarning, stacklevel=2)
