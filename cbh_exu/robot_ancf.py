"""Compatibility shim: :class:`AncfRobot` lives in :mod:`cbh_exu.robots.ancf` now."""

import warnings

from .robots.ancf import AncfRobot

__all__ = ["AncfRobot"]

warnings.warn(
    'cbh_exu.robot_ancf is an old import path, kept for old code: import from '
    'cbh_exu.robots.ancf (ARCHITECTURE.md)',
    DeprecationWarning, stacklevel=2)
