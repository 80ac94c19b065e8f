"""Compatibility shim: :class:`AncfRobot` lives in :mod:`cbh_exu.robots.ancf` now."""

from .robots.ancf import AncfRobot

__all__ = ["AncfRobot"]
