"""cbh_exu.robots: the registry builds every (beam.kind, formulation) and each robot offers
HopperModel."""

from __future__ import annotations

import numpy as np
import pytest

from cbh_exu.beams.registry import BEAMS, BeamKind, beam_kinds, chain_beam, chain_kinds
from cbh_exu.params import HopperParams
from cbh_exu.robots import ROBOTS, HopperModel, build_robot
from cbh_exu.robots.ancf import AncfRobot
from cbh_exu.robots.chain_bodies import BodyChainRobot
from cbh_exu.robots.chain_tree import Robot

P = HopperParams()


@pytest.mark.parametrize(("kind", "formulation"), sorted(ROBOTS))
def test_every_registered_robot_offers_the_protocol(kind, formulation):
    p = P.replace(beam={"kind": kind, "formulation": formulation})
    robot = build_robot(p)
    assert type(robot) is ROBOTS[(kind, formulation)]
    assert isinstance(robot, HopperModel)
    q = np.zeros((1, robot.n))
    kin = robot.kinematics(q, q)
    assert kin["foot"].shape == (1, 3) and kin["head"].shape == (1, 2)
    # at rest in the reference state: no kinetic energy; the mass is the parts' sum (> foot)
    assert robot.energy(q, q)["kinetic"][0] == 0.0
    assert robot.total_mass() > p.foot.mass_M + p.head.mass_top_M


def test_registry_classes_and_kinds():
    assert ROBOTS[("rigid_chain", "tree")] is Robot
    assert ROBOTS[("hencky_chain", "bodies")] is BodyChainRobot
    assert ROBOTS[("ancf", "bodies")] is AncfRobot and ROBOTS[("ancf", "tree")] is AncfRobot
    assert {k for k, _ in ROBOTS} == set(beam_kinds()) == {*chain_kinds(), "ancf"}
    hencky = build_robot(P.replace(beam={"kind": "hencky_chain", "formulation": "tree"}))
    assert hencky.beam.stiffness[0] == pytest.approx(2.0 * hencky.beam.stiffness[1])  # k_0 = 2EI/l


def test_unknown_kind_and_formulation_are_refused_by_name():
    with pytest.raises(ValueError, match="beam.kind 'spring' is unknown .*rigid_chain"):
        build_robot(P.replace(beam={"kind": "spring"}))
    with pytest.raises(ValueError, match="beam.formulation 'lumped' is unknown .*tree, bodies"):
        build_robot(P.replace(beam={"formulation": "lumped"}))
    with pytest.raises(ValueError, match="not a chain"):
        chain_beam(P.replace(beam={"kind": "ancf"}))


def test_a_chain_beam_registered_in_one_place_runs_everywhere(monkeypatch):
    """ARCHITECTURE.md's claim: a new chain beam model is its builder plus one BEAMS record.
    A chain twice as stiff as the report's is accepted by validation, built in both formulations
    with exactly doubled springs, and simulated."""
    from cbh_exu import simulate
    from cbh_exu.beams import chain as chain_mod

    def stiff_chain(p):
        b = chain_mod.rigid_chain(p)
        return chain_mod.ChainBeam(b.lengths, b.masses, b.inertias, 2.0 * b.stiffness, b.damping,
                                   b.rest_angles, b.discretization)

    monkeypatch.setitem(BEAMS, "stiff_chain", BeamKind(chain=stiff_chain))
    ref = chain_mod.rigid_chain(P)
    for formulation in ("tree", "bodies"):
        p = P.replace(beam={"kind": "stiff_chain", "formulation": formulation},
                      sim={"t_end": 0.2})
        robot = build_robot(p)
        np.testing.assert_array_equal(robot.beam.stiffness, 2.0 * ref.stiffness)
        res = simulate(p)
        assert res.ok, res.reason
