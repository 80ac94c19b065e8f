"""The ANCF robot: interface parity with the chain robot, layout, physics sanity, short runs."""

from __future__ import annotations

import math

import numpy as np
import pytest

from cbh_exu.analysis.metrics import compute_metrics
from cbh_exu.params import HopperParams
from cbh_exu.robots.ancf import AncfRobot
from cbh_exu.robots.chain_tree import Robot
from cbh_exu.robots.parts import rotor_properties
from cbh_exu.robots.registry import build_robot
from cbh_exu.simulation import Simulation, simulate


def ancf(n: int = 8, **groups) -> HopperParams:
    return HopperParams().replace(beam={"kind": "ancf", "n_elements": n}, **groups)


def test_dispatch_and_layout() -> None:
    r = build_robot(ancf(8))
    assert isinstance(r, AncfRobot)
    r.mbs.Assemble()
    q0 = np.array(r.mbs.systemData.GetODE2Coordinates())
    # N = 8 counts the head: 7 ANCF elements (8 nodes), the head, the rotor
    assert q0.shape == (r.n,) and r.n == 3 + 4 * 8 + 3 + 3
    assert r.mbs.GetNodeODE2Index(r.beam.nodes[0]) == 3
    assert r.mbs.GetNodeODE2Index(r.head_node) == r.i_head
    assert r.mbs.GetNodeODE2Index(r.rotor_node) == r.i_rotor


def test_kinematics_keys_match_chain_robot() -> None:
    a = AncfRobot(ancf(8))
    c = Robot(HopperParams())
    z = np.zeros((2, a.n))
    ka = a.kinematics(z, z)
    kc = c.kinematics(np.zeros((2, c.n)), np.zeros((2, c.n)))
    assert set(kc) <= set(ka)
    # reference shape: the beam from the foot (0, 0) to the head base, the last of 16 equal
    # chords of the semicircle (radius R = 0.1516 m) at 15π/16; the head from there to (0, 2R)
    r = 0.1516
    base = r * np.array([-math.sin(15 * math.pi / 16), 1 - math.cos(15 * math.pi / 16)])
    assert np.allclose(ka["nodes"][0, 0], [0, 0]) and np.allclose(ka["nodes"][0, -2], base)
    assert np.allclose(ka["nodes"][0, -1], [0, 2 * r], atol=1e-12)
    assert np.allclose(ka["head"][0], (base + [0, 2 * r]) / 2, atol=1e-12)
    assert a.head_length == pytest.approx(2 * r * math.sin(math.pi / 32), rel=1e-12)
    assert np.allclose(ka["rotor_rel_angle"], 0) and np.allclose(ka["rotor_rel_omega"], 0)
    rho_a = 2.7e3 * 30e-3 * 1.1e-3
    arc = 15 / 16 * np.pi * r
    m = 0.073 + rho_a * (arc + a.head_length) + 0.088 + rotor_properties(a.p)[0]
    assert a.total_mass() == pytest.approx(m, rel=1e-9)
    assert a.total_mass() == pytest.approx(c.total_mass(), rel=0.01)
    e = a.energy(z, z)
    assert np.allclose(e["elastic"], 0, atol=1e-12) and np.allclose(e["kinetic"], 0)


def test_offset_angle_rotates_beam() -> None:
    r = AncfRobot(ancf(8, design={"offset_angle": 0.3}))
    k = r.kinematics(np.zeros((1, r.n)), np.zeros((1, r.n)))
    end = np.array([-math.sin(0.3), math.cos(0.3)]) * 0.3032  # the head's end, rotated
    assert np.allclose(k["nodes"][0, -1], end, atol=1e-12)
    wrapped = (k["angles"][0, 0] - (math.pi + 0.3) + math.pi) % (2 * math.pi) - math.pi
    assert abs(wrapped) < 1e-6  # start tangent -x, rotated by the offset


def test_mass_matrix_kinetic_energy_rigid_translation() -> None:
    r = AncfRobot(ancf(4))
    r.mbs.Assemble()
    qt = np.zeros(r.n)
    qt[0:2] = [1.0, 0.0]
    for j in range(5):  # every beam node translates with the foot, slopes unchanged
        qt[3 + 4 * j] = 1.0
    qt[r.i_head] = 1.0
    qt[r.i_rotor] = 1.0
    assert r.energy(np.zeros((1, r.n)), qt[None])["kinetic"][0] == pytest.approx(
        0.5 * r.total_mass(), rel=1e-9)


def test_rests_on_ground_and_rotor_follows_command() -> None:
    # slow rotor: the robot settles on its foot; the P controller drives ω_rel to ω_des·direction
    p = ancf(4, design={"omega": 2.0}, sim={"t_end": 1.5})
    sim = Simulation(p)
    res = sim.run()
    assert res.ok, res.reason
    tr = res.trajectory
    fz = tr.contact_fz[-1].sum()
    weight = res.robot.total_mass() * p.sim.gravity_g
    assert fz == pytest.approx(weight, rel=0.1)  # the ground pushes up with the weight
    k = res.robot.kinematics(tr.q, tr.qt)
    # direction -1; the eccentric rotor's weight torque m·g·c (≈ 0.013 N·m) over k_ctrl = 0.1
    # (plus the head's rocking) sets the P controller's speed error, ≈ 0.13 rad/s
    m, c, _ = rotor_properties(p)
    bound = m * p.sim.gravity_g * c / p.head.gain_k_ctrl
    assert np.all(np.abs(k["rotor_rel_omega"][-500:] + 2.0) < 2.0 * bound)
    assert k["foot"][-1, 1] < 0  # sunk into the soft ground


def test_short_run_agrees_with_hencky_chain() -> None:
    # the convergent chain and ANCF model the same beam and head: same motion at N = 16
    rows = {}
    for kind in ("hencky_chain", "ancf"):
        p = HopperParams().replace(beam={"kind": kind, "n_elements": 16}, sim={"t_end": 1.0})
        res = simulate(p)
        assert res.ok and compute_metrics(res)["success"], res.reason
        k = res.robot.kinematics(res.trajectory.q, res.trajectory.qt)
        rows[kind] = (res.trajectory.t, k["head"], k["foot"])
    t_h, head_h, foot_h = rows["hencky_chain"]
    t_a, head_a, foot_a = rows["ancf"]
    for j in range(2):
        hz = np.interp(t_a, t_h, head_h[:, j])
        assert np.max(np.abs(hz - head_a[:, j])) < 5e-3  # head motion within 5 mm over 1 s
    assert np.max(np.abs(np.interp(t_a, t_h, foot_h[:, 0]) - foot_a[:, 0])) < 5e-3


@pytest.mark.parametrize(("depth", "thickness", "n"), [(0.12, 0.7e-3, 16), (0.09, 0.7e-3, 16),
                                                       (0.15, 1.1e-3, 32)])
def test_slender_designs_run_without_solver_failure(depth, thickness, n) -> None:
    """Designs the tasks reach from Table 4.1 (t down to 0.7 mm, depth/half-height down to 0.6,
    up to 32 elements) must integrate; whether they stand up is physics (these thin ones fall)."""
    p = HopperParams().replace(beam={"kind": "ancf", "n_elements": n},
                               design={"depth": depth, "thickness": thickness},
                               sim={"t_end": 1.5})
    res = simulate(p)
    assert res.ok, res.reason
    assert res.steps >= 1500
