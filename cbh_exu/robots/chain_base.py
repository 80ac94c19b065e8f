"""The base of the chain robots (rigid or Hencky chain): contact, chain beam, mass and energy.

:class:`FootContactRobot` is shared by the kinematic tree (:class:`cbh_exu.robots.chain_tree.Robot`,
``beam.formulation = tree``) and the bodies-and-joints chain
(:class:`cbh_exu.robots.chain_bodies.BodyChainRobot`, ``beam.formulation = bodies``).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import exudyn as exu
import numpy as np

from ..beams.chain import ChainBeam, rigid_chain
from ..beams.layout import design_layout, robot_mass
from ..beams.registry import chain_beam
from ..beams.stress import BeamStress, chain_joint_deviations, chain_stress
from .foot import FootContact, foot_contact_points
from .parts import chain_energy

if TYPE_CHECKING:
    from ..params import HopperParams


class FootContactRobot(FootContact):
    """A chain hopper (rigid or Hencky chain): the contact of :class:`FootContact` and the chain.

    Base of the chain formulations :class:`Robot` (kinematic tree) and
    :class:`cbh_exu.robots.chain_bodies.BodyChainRobot` (bodies and joints).
    """

    def __init__(self, p: HopperParams, beam: ChainBeam | None = None):
        self.p = p
        self.beam = beam if beam is not None else rigid_chain(p)
        self.points = foot_contact_points(p)
        self.SC = exu.SystemContainer()
        self.mbs = self.SC.AddSystem()

    @classmethod
    def from_params(cls, p: HopperParams) -> FootContactRobot:
        """The robot of ``p`` with the chain of ``beam.kind`` (:func:`chain_beam`)."""
        return cls(p, chain_beam(p))

    def total_mass(self) -> float:
        """Mass of the whole robot [kg] (:func:`cbh_exu.beams.layout.robot_mass`: the elastic
        beam's length is that of its chords)."""
        return robot_mass(self.p, design_layout(self.p), float(np.sum(self.beam.lengths[:-1])))

    def energy(self, q: np.ndarray, qt: np.ndarray) -> dict[str, np.ndarray]:
        """Kinetic, gravitational and elastic energy [J] of samples q, qt (T, n)."""
        return chain_energy(self.p, self.beam, self.kinematics(q, qt))

    def bending_stress(self, q: np.ndarray, kin: dict[str, np.ndarray] | None = None
                       ) -> BeamStress:
        """σ [Pa] at the elastic joints, from the joint springs' moments
        (:func:`cbh_exu.analysis.stress.chain_stress`); positions: fraction of the elastic arc."""
        d, chain = self.p.design, self.beam
        q = np.atleast_2d(q)
        kin = kin if kin is not None else self.kinematics(q, np.zeros_like(q))
        dev = chain_joint_deviations(kin["foot"][:, 2], kin["angles"], chain.rest_angles)
        sigma = chain_stress(chain.stiffness, dev, d.width, d.thickness)
        elastic = chain.lengths[:-1]
        pos = np.concatenate([[0.0], np.cumsum(elastic)]) / float(np.sum(elastic))
        return BeamStress(sigma, pos)

    def adjust_settings(self, ss: exu.SimulationSettings) -> None:  # noqa: B027 -- optional hook
        """Settings this formulation needs on top of :func:`cbh_exu.simulation.run.solver_settings`
        (none by default)."""
