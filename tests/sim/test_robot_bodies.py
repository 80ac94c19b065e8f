"""beam.formulation = bodies (cbh_exu.robot_bodies) against the kinematic tree (cbh_exu.robot)."""

from __future__ import annotations

import math

import exudyn as exu
import numpy as np
import pytest

from cbh_exu.checks import validate
from cbh_exu.evaluate import evaluate
from cbh_exu.params import HopperParams, ParameterError
from cbh_exu.robots.chain_bodies import BodyChainRobot
from cbh_exu.robots.chain_tree import Robot
from cbh_exu.robots.registry import build_robot
from cbh_exu.simulation import Simulation, simulate, solver_settings
from cbh_exu.simulation.stepper import Stepper

TIGHT = {"newton_rel_tol": 1e-10, "newton_abs_tol": 1e-10}
DESIGN = HopperParams().replace(design={"omega": 20.0})


def bodies(p: HopperParams) -> HopperParams:
    return p.replace(beam={"formulation": "bodies"})


def tree(p: HopperParams) -> HopperParams:
    return p.replace(beam={"formulation": "tree"})


def run(p: HopperParams):
    res = Simulation(p).run()
    assert res.ok, res.reason
    return res


@pytest.fixture(scope="module")
def fine_pair():
    """0.5 s at dt = 1e-4 with tight Newton: both formulations (measured: same solution)."""
    p = DESIGN.replace(sim={"t_end": 0.5, "dt": 1e-4, **TIGHT})
    return run(tree(p)), run(bodies(p))


def test_build_robot_dispatches_on_formulation():
    assert isinstance(build_robot(tree(HopperParams())), Robot)
    r = build_robot(bodies(HopperParams()))
    assert isinstance(r, BodyChainRobot)
    assert r.n == 3 * (r.beam.n_segments + 2)
    r.mbs.Assemble()
    assert len(r.mbs.systemData.GetODE2Coordinates()) == r.n
    assert r.mbs.GetNodeODE2Index(r.rotor_node) == r.i_rotor
    assert r.total_mass() == pytest.approx(Robot(HopperParams()).total_mass(), rel=1e-15)


def test_body_robot_selects_sparse_solver_and_constant_mass_matrix():
    p = bodies(HopperParams())
    ss = solver_settings(p, 10, build_robot(p))
    assert ss.linearSolver.solverType == exu.LinearSolverType.EigenSparse
    assert ss.timeIntegration.reuseConstantMassMatrix
    ss_tree = solver_settings(p, 10, build_robot(tree(p)))
    assert ss_tree.linearSolver.solverType == exu.LinearSolverType.EXUdense


def test_invalid_formulation_names_the_key():
    with pytest.raises(ParameterError, match=r"beam\.formulation 'minimal' is unknown"
                                             r" \(allowed: tree, bodies\)"):
        validate(HopperParams().replace(beam={"formulation": "minimal"}))
    assert not simulate(HopperParams().replace(beam={"formulation": "x"})).ok


def test_undamped_generalized_alpha_is_refused_for_constrained_models():
    """rho_inf = 1 with index-3 joint constraints stalls Newton (measured: free flight at
    dt = 5e-4 failed to converge with bodies and with ANCF, ran with the tree); validation says
    so up front."""
    for beam in ({"formulation": "bodies"}, {"kind": "ancf", "n_elements": 4}):
        with pytest.raises(ParameterError, match="sim.spectral_radius"):
            validate(HopperParams().replace(beam=beam, sim={"spectral_radius": 1.0}))
    validate(HopperParams().replace(beam={"formulation": "tree"}, sim={"spectral_radius": 1.0}))
    validate(HopperParams().replace(beam={"formulation": "bodies"},
                                    sim={"spectral_radius": 0.99}))


@pytest.mark.slow
def test_fine_step_trajectories_agree(fine_pair):
    a, b = (r.trajectory for r in fine_pair)
    assert np.array_equal(a.t, b.t)
    ka = fine_pair[0].robot.kinematics(a.q, a.qt)
    kb = fine_pair[1].robot.kinematics(b.q, b.qt)
    d = np.abs(ka["foot"] - kb["foot"]).max(axis=0)  # measured 9.4e-8 m, 1.0e-7 m, 8.7e-7 rad
    assert d[0] < 1e-6 and d[1] < 1e-6 and d[2] < 3e-6, d
    assert np.ptp(a.q[:, 0]) > 0.01 and a.q[:, 1].max() > 3e-3  # it does move and hop
    assert np.array_equal(a.contact_state, b.contact_state)
    for key in ("nodes", "com", "head", "rotor", "rotor_com"):  # measured <= 4.4e-7 m
        assert np.abs(ka[key] - kb[key]).max() < 3e-6, key
    for key in ("angles", "rotor_abs_angle", "rotor_rel_angle"):  # measured <= 2.2e-6 rad
        assert np.abs(ka[key] - kb[key]).max() < 1e-5, key
    assert ka["nodes"].shape == kb["nodes"].shape
    assert np.abs(kb["nodes"][:, 0] - kb["foot"][:, :2]).max() < 1e-9  # joint 0 is the clamp


@pytest.mark.slow
def test_fine_step_energies_agree(fine_pair):
    (ra, rb) = fine_pair
    a, b = ra.trajectory, rb.trajectory
    ea, eb = ra.robot.energy(a.q, a.qt), rb.robot.energy(b.q, b.qt)
    for key in ("kinetic", "potential", "elastic", "total"):  # measured <= 5.2e-7 J
        assert np.abs(ea[key] - eb[key]).max() < 5e-6, key
    # the body robot's kinetic energy is 1/2 qt^T M qt of its own (constant) mass matrix
    assert ea["elastic"].max() > 0.05


@pytest.mark.slow
def test_ten_second_speed_agrees():
    sa = evaluate(tree(DESIGN)).metrics["speed"]
    sb = evaluate(bodies(DESIGN)).metrics["speed"]
    assert sa > 0.05
    assert abs(sb - sa) < 5e-3 * abs(sa), (sa, sb)  # measured 0.10 %


@pytest.mark.slow
def test_hencky_chain_with_bodies():
    # at the hop's onset the formulations' time-discretization errors differ (1.5 % in x after
    # 2 s at dt = 1e-3): compare at dt = 2.5e-4 (measured 4e-5 with the step update, 3.6e-3 event)
    p = DESIGN.replace(beam={"kind": "hencky_chain"}, sim={"t_end": 2.0, "dt": 2.5e-4})
    ra, rb = run(tree(p)), run(bodies(p))
    a, b = ra.trajectory, rb.trajectory
    assert rb.robot.beam.n_segments == 16  # 15 bars and the head
    assert rb.robot.kinematics(b.q[:1], b.qt[:1])["nodes"].shape == (1, 17, 2)
    assert abs(a.q[-1, 0] - b.q[-1, 0]) < 5e-3 * abs(a.q[-1, 0]), (a.q[-1, 0], b.q[-1, 0])


def test_settled_sink_is_weight_over_contact_stiffness():
    # rotor practically stopped and hanging down, beam and rotor damped so that it settles in 4 s:
    # the robot rests on its two contact points (4 corners x k_z = 560 N/m)
    p0 = bodies(HopperParams().replace(design={"omega": 1e-9}, sim={"t_end": 4.0},
                                       beam={"joint_damping_d": 0.3}, head={"gain_k_ctrl": 1.0}))
    top = float(BodyChainRobot(p0).theta_ref[-1])
    p = p0.replace(head={"gain_k_ctrl": 1.0, "initial_angle": -math.pi / 2 - top})
    res = run(p)
    tr, robot = res.trajectory, res.robot
    weight = robot.total_mass() * p.sim.gravity_g
    assert tr.q[-1, 1] == pytest.approx(-weight / (4 * p.contact.k_z), rel=1e-3)  # measured 7e-6
    assert np.sum(tr.contact_fz[-1]) == pytest.approx(weight, rel=1e-3)
    assert np.array_equal(tr.contact_state[-1], [1, 1])
    kin = robot.kinematics(tr.q[-1], tr.qt[-1])
    assert np.abs(kin["foot_v"]).max() < 1e-4
    assert kin["rotor_com"][0, 1] < kin["head"][0, 1]  # the rotor hangs below its axis
    e = robot.energy(tr.q, tr.qt)
    assert e["total"][-1] < e["total"][0]  # contact and joint dampers only dissipate
    assert e["kinetic"][-1] < 1e-6


def test_two_and_four_contact_points_are_equivalent():
    p = bodies(DESIGN.replace(sim={"t_end": 1.0}))
    a = run(p).trajectory
    b = run(p.replace(contact={"points": 4})).trajectory
    assert np.max(np.abs(a.q - b.q)) < 1e-9
    assert np.array_equal(a.contact_state, b.contact_state[:, 1::2])
    np.testing.assert_allclose(a.contact_fz, b.contact_fz[:, 0::2] + b.contact_fz[:, 1::2],
                               rtol=0, atol=1e-7)


def test_symbolic_contact_with_bodies_matches_python():
    p = bodies(DESIGN.replace(sim={"t_end": 1.0, **TIGHT}))
    a = run(p).trajectory
    b = run(p.replace(contact={"backend": "symbolic"})).trajectory
    assert np.max(np.abs(a.q - b.q)) < 1e-9
    assert np.array_equal(a.contact_state, b.contact_state)


def test_stepper_omega_command_with_bodies():
    st = Stepper(bodies(HopperParams().replace(sim={"t_end": 0.5}, beam={"n_elements": 4})),
                 record=False).initialize()
    t = 0.0
    for _ in range(30):
        assert st.do_step(t, 1e-2), st.failure
        t += 1e-2
    st.set_omega_command(30.0)
    v_before = st.outputs()["rotor_speed"]
    assert v_before == pytest.approx(19.45, abs=1.0)
    st.do_step(t, 1e-2)
    assert st.outputs()["rotor_speed"] > v_before + 0.5
    assert st.robot.mbs.GetObjectParameter(st.robot.motor, "velocityOffset") == -30.0
    st.close()
