"""Compatibility shim: the robots live in :mod:`cbh_exu.robots` now.

The foot contact in :mod:`cbh_exu.robots.foot`, the rotor and energy in
:mod:`cbh_exu.robots.parts`, the chain base in :mod:`cbh_exu.robots.chain_base`, the kinematic-tree
robot in :mod:`cbh_exu.robots.chain_tree` and :func:`build_robot` in
:mod:`cbh_exu.robots.registry`. Re-exported here so old imports keep working.
"""


from ._compat import moved
from .robots.chain_base import FootContactRobot
from .robots.chain_tree import N_BASE, Robot, _rot_z
from .robots.foot import (
    ContactPoint,
    FootContact,
    contact_constants,
    foot_contact_points,
    foot_points_kinematics,
)
from .robots.parts import chain_energy, rotor_outputs, rotor_properties
from .robots.registry import build_robot

__all__ = ["N_BASE", "ContactPoint", "FootContact", "FootContactRobot", "Robot", "_rot_z",
           "build_robot", "chain_energy", "contact_constants", "foot_contact_points",
           "foot_points_kinematics", "rotor_outputs", "rotor_properties"]

moved(__name__,
      'cbh_exu.robots (build_robot: robots.registry; Robot: '
      'robots.chain_tree; the foot contact: robots.foot)')
