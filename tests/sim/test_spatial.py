"""The spatial robot (``robot.kind = spatial``, cbh_exu/robots/spatial.py) against the planar one,
closed forms and conservation laws.

- a symmetric design is the planar robot: the same undeformed geometry, masses and pitch
  inertias, the same statics under gravity as the planar structure, the same motion (lateral
  coordinate, yaw and roll stay 0; the 10 s speed within 0.5 %: slow tier);
- the out-of-plane bending and torsion springs against E·I·... formulas of a clamped straight
  beam (the chain's own discrete sums and the continuum cantilever);
- free flight without damping and contact: energy, horizontal momentum and the angular momentum
  about the vertical are conserved (to the integrator's O(dt²));
- mirror symmetry: ±rotor_offset_y turn and drift by the same amount the other way (slow).
The contact law itself on a point mass: tests/unit/test_spatial_contact.py.
"""

from __future__ import annotations

import functools
import math

import exudyn.itemInterface as eii
import numpy as np
import pytest

from cbh_exu.analysis.metrics import compute_metrics
from cbh_exu.analysis.structure import _static_settings
from cbh_exu.checks import problems
from cbh_exu.params import LATERAL_KEYS, HopperParams, ParameterError
from cbh_exu.params.models import apply_model
from cbh_exu.robots.chain_tree import Robot
from cbh_exu.robots.protocol import ClampedModel, HopperModel
from cbh_exu.robots.registry import build_robot
from cbh_exu.robots.spatial import SpatialChainRobot, joint_stiffness, static_response_3d
from cbh_exu.simulation import Result, simulate, start

SPATIAL = {"kind": "spatial"}
CHAINS = ("rigid_chain", "hencky_chain")
#: a speed where both chains hop (README: the converged beam hops from 21 rad/s)
OMEGA = {"rigid_chain": 20.0, "hencky_chain": 21.0}
NO_CONTACT = {"k_z": 0.0, "d_z": 0.0, "k_xy": 0.0, "d_xy": 0.0}
#: a straight vertical beam 0.3 m high (closed forms): 15 elastic chords and the head chord
STRAIGHT = {"shape": "polyline", "points": ((0.0, 0.0), (0.0, 0.3))}


def spatial(p: HopperParams, **robot) -> HopperParams:
    return p.replace(robot={**SPATIAL, **robot})


@functools.cache
def run(p: HopperParams, physical: bool = True) -> Result:
    res = simulate(p, physical=physical)
    assert res.ok, res.reason
    return res


# ================================================================== parameters
def test_robot_kind_selects_the_spatial_robot_for_every_chain_beam() -> None:
    for kind in CHAINS:
        for formulation in ("bodies", "tree"):  # beam.formulation is not used
            r = build_robot(spatial(HopperParams().replace(
                beam={"kind": kind, "formulation": formulation})))
            assert isinstance(r, SpatialChainRobot) and isinstance(r, HopperModel)
            assert isinstance(r, ClampedModel)
            assert r.n == 6 * (r.beam.n_segments + 2)
    assert not isinstance(build_robot(HopperParams()), SpatialChainRobot)
    assert HopperParams.from_dict({"robot": SPATIAL}).robot.kind == "spatial"
    with pytest.raises(ParameterError, match="unknown key 'robot.kindd'"):
        HopperParams.from_dict({"robot": {"kindd": "spatial"}})


@pytest.mark.parametrize("group,key", LATERAL_KEYS)
def test_the_planar_robot_refuses_lateral_perturbations_in_one_line(group: str, key: str) -> None:
    p = HopperParams().replace(**{group: {key: 0.01}})
    found = problems(p)
    assert len(found) == 1 and "\n" not in found[0]
    assert found[0].startswith(f"{group}.{key} = 0.01") and "robot.kind=spatial" in found[0]
    assert problems(spatial(p)) == []


def test_what_the_spatial_robot_refuses() -> None:
    p = spatial(HopperParams())
    assert problems(p) == []
    assert any("needs a chain beam" in m for m in problems(p.replace(beam={"kind": "ancf"})))
    for rho in (0.95, 1.0):  # Lie-group generalized-α with its joints diverged from 0.95 on
        assert any(m.startswith("sim.spectral_radius must be <= 0.9 with robot.kind=spatial")
                   for m in problems(p.replace(sim={"spectral_radius": rho})))
    assert problems(p.replace(sim={"spectral_radius": 0.9})) == []
    custom = p.replace(design={"material": "brass", "youngs_modulus": 1e11, "density": 8.5e3})
    assert any("design.poisson_ratio" in m for m in problems(custom))
    assert problems(custom.replace(design={"poisson_ratio": 0.34})) == []
    assert problems(p.replace(design={"poisson_ratio": 0.6}))[0].startswith(
        "design.poisson_ratio must be in [0, 0.5]")


# ================================================================== the same robot
@pytest.mark.parametrize("kind", CHAINS)
def test_undeformed_spatial_robot_is_the_planar_one(kind: str) -> None:
    p = HopperParams().replace(beam={"kind": kind})
    planar, sp = build_robot(p), build_robot(spatial(p))
    kin = []
    for r in (planar, sp):
        r.mbs.Assemble()
        q = np.array(r.mbs.systemData.GetODE2Coordinates())
        qt = np.array(r.mbs.systemData.GetODE2Coordinates_t())
        kin.append((r.kinematics(q, qt), r.energy(q, qt)))
    (ka, ea), (kb, eb) = kin
    for key in ("foot", "nodes", "angles", "com", "head", "rotor", "rotor_com",
                "rotor_rel_angle"):
        np.testing.assert_allclose(kb[key], ka[key], atol=1e-15, err_msg=key)
    assert kb["foot_y"][0] == kb["foot_yaw"][0] == kb["foot_roll"][0] == 0.0
    assert np.all(kb["nodes_3d"][..., 1] == 0.0)  # the beam in the robot's mid-plane
    assert sp.total_mass() == planar.total_mass()
    assert eb["potential"][0] == pytest.approx(ea["potential"][0], rel=1e-14)
    assert eb["elastic"][0] == pytest.approx(0.0, abs=1e-25)


def test_inertia_tensors_are_the_reports_with_the_planar_pitch_entries() -> None:
    p = HopperParams()
    r = build_robot(spatial(p))
    f = p.foot
    m, length, width = f.mass_M, f.length_L, f.width_W
    foot = r.mbs.GetObjectParameter(r.foot, "inertia")
    # Table 2.2's tensor 1/12 M diag(W², L², W² + L²) read in the y-up frame (x, up, lateral)
    np.testing.assert_allclose(foot[:3], [m * width**2 / 12, m * length**2 / 12,
                                          m * (width**2 + length**2) / 12], rtol=1e-15)
    assert foot[2] == f.pitch_inertia
    thin = build_robot(spatial(p.replace(foot={"pitch_inertia_model": "thin_plate"})))
    np.testing.assert_allclose(thin.mbs.GetObjectParameter(thin.foot, "inertia")[:3],
                               [m * width**2 / 12, m * (width**2 + length**2) / 12,
                                m * length**2 / 12], rtol=1e-15)
    b = r.beam
    d = p.design
    for i, body in enumerate(r.seg_bodies):
        j = r.mbs.GetObjectParameter(body, "inertia")
        mass = r.mbs.GetObjectParameter(body, "mass")
        m_i = b.masses[i] + (p.head.mass_top_M if i == b.n_segments - 1 else 0.0)
        pitch = b.inertias[i] + (p.head.mass_top_M * b.lengths[i] ** 2 / 12
                                 if i == b.n_segments - 1 else 0.0)
        assert mass == pytest.approx(m_i, rel=1e-15)
        # Table 2.3/2.4: m·diag(·, l², l²)/12 about the in-plane normal and the lateral axis
        assert j[1] == pytest.approx(pitch, rel=1e-15) and j[2] == pytest.approx(pitch, rel=1e-15)
        assert j[0] == pytest.approx(b.masses[i] * (d.width**2 + d.thickness**2) / 12, rel=1e-15)
        assert list(j[3:]) == [0.0, 0.0, 0.0]


@pytest.mark.parametrize("kind", CHAINS)
def test_joint_springs_closed_forms(kind: str) -> None:
    """k_b: the planar chain's; k_o = E·t·w³/12/l and k_t = G·J/l (J = w·t³/3·(1 − 0.63·t/w),
    G = E/(2·(1 + ν)), ν = 0.33 for aluminium) at the interior joints, twice that at the
    Hencky chain's clamps; every damper d = k·d_b/k_b."""
    p = HopperParams().replace(beam={"kind": kind})
    r = build_robot(spatial(p))
    k, c = joint_stiffness(p, r.beam)
    E, w, t, nu = 69e9, 30e-3, 1.1e-3, 0.33
    G = E / (2 * (1 + nu))
    J = w * t**3 / 3 * (1 - 0.63 * t / w)
    l = r.beam.lengths[0]
    ends = 2.0 if kind == "hencky_chain" else 1.0
    expect = np.array([G * J / l, E * t * w**3 / 12 / l, E * w * t**3 / 12 / l])
    np.testing.assert_allclose(k[1:-1], np.broadcast_to(expect, k[1:-1].shape), rtol=1e-12)
    np.testing.assert_allclose(k[[0, -1]], ends * np.broadcast_to(expect, (2, 3)), rtol=1e-12)
    assert list(k[:, 2]) == list(r.beam.stiffness) and list(c[:, 2]) == list(r.beam.damping)
    np.testing.assert_allclose(c / k, (r.beam.damping / r.beam.stiffness)[:, None]
                               * np.ones((1, 3)), rtol=1e-12)


# ================================================================== statics
def _planar_statics_under_gravity(p: HopperParams) -> np.ndarray:
    """Head centre (x, z) of the planar kinematic tree clamped at the foot, rotor locked, under
    gravity (Exudyn's static solver)."""
    robot = Robot.clamped_model(p.replace(contact=NO_CONTACT))
    mbs = robot.mbs
    ground = mbs.AddNode(eii.NodePointGround(visualization=eii.VNodePointGround(show=False)))
    robot.clamp(mbs.AddMarker(eii.MarkerNodeCoordinate(nodeNumber=ground, coordinate=0)))
    mbs.Assemble()
    assert mbs.SolveStatic(_static_settings(10, robot.total_mass() * 9.81))
    q = np.array(mbs.systemData.GetODE2Coordinates())
    q0 = np.zeros_like(q)
    head = robot.kinematics(q[None], q0[None])["head"][0]
    return head - robot.kinematics(q0[None], q0[None])["head"][0]


@pytest.mark.parametrize("kind", CHAINS)
def test_statics_under_gravity_is_the_planar_structures(kind: str) -> None:
    """Foot clamped, rotor locked: the head sinks and moves forward under the robot's weight
    exactly as in the planar structure (the large-deflection statics of the same chain); nothing
    moves sideways."""
    p = HopperParams().replace(beam={"kind": kind})
    ref = _planar_statics_under_gravity(p)
    assert ref[1] < -0.03  # the stress-free shape is ~38 mm above equilibrium (rigid chain)
    res = static_response_3d(spatial(p), at="head", gravity=True, load_steps=10)
    assert res.ok
    np.testing.assert_allclose(res.displacement[[0, 2]], ref, rtol=1e-7, atol=1e-10)
    assert abs(res.displacement[1]) < 1e-12 and np.max(np.abs(res.rotation[[0, 2]])) < 1e-12


@pytest.mark.parametrize("kind", CHAINS)
def test_out_of_plane_bending_and_torsion_of_a_clamped_straight_beam(kind: str) -> None:
    """A straight vertical beam (15 elastic chords of l = 18.75 mm, the head chord on top),
    foot clamped, no gravity. Lateral force F at the beam's end: the joints' rotations
    F·(L − s_i)/k_o,i give δ = Σ F·(L − s_i)²/k_o,i: for the rigid chain F·l³/(E·I_o)·Σj²
    (j = 1 … 15), for the Hencky chain exactly the trapezoidal rule F·L³/(3·E·I_o)·(1 + 1/(2·n²)).
    Torque T about the beam's axis at the head: φ = T·Σ 1/k_t,i, the Hencky chain's exactly
    T·L/(G·J), the rigid chain's (n + 1)·l·T/(G·J). (Small loads: linear to ~1e-6.)"""
    p = spatial(HopperParams().replace(design=STRAIGHT, beam={"kind": kind}))
    E, w, t, nu = 69e9, 30e-3, 1.1e-3, 0.33
    I_o = t * w**3 / 12
    GJ = E / (2 * (1 + nu)) * w * t**3 / 3 * (1 - 0.63 * t / w)
    n, L = 15, 0.3 * 15 / 16
    l = L / n
    F, T = 0.01, 1e-3
    lateral = static_response_3d(p, force=(0.0, F, 0.0), at="beam_end")
    twist = static_response_3d(p, torque=(0.0, 0.0, T), at="head")
    assert lateral.ok and twist.ok
    if kind == "rigid_chain":
        delta = F * l**3 / (E * I_o) * sum(j * j for j in range(1, n + 1))
        phi = (n + 1) * l * T / GJ
    else:
        delta = F * L**3 / (3 * E * I_o) * (1 + 1 / (2 * n * n))
        phi = T * L / GJ
    assert lateral.displacement[1] == pytest.approx(delta, rel=1e-4)
    assert abs(lateral.displacement[0]) < 1e-9 * delta
    assert twist.rotation[2] == pytest.approx(phi, rel=1e-5)
    assert np.max(np.abs(twist.displacement)) < 1e-12
    # in the plane (bending about the lateral axis): the same sums with I = w·t³/12
    inplane = static_response_3d(p, force=(F, 0.0, 0.0), at="beam_end")
    ratio = (w * t**3 / 12) / I_o
    assert inplane.displacement[0] == pytest.approx(delta / ratio, rel=1e-4)


# ================================================================== the physical start
STATIC = {"kind": "static", "spin_up_time": 0.5}


def _static_kinematics(p: HopperParams) -> tuple[start.StaticStart, dict]:
    st = start.static_equilibrium(p)
    robot = build_robot(p)
    return st, robot.kinematics(st.q[None], np.zeros((1, robot.n)))


@pytest.mark.parametrize("model,backend", [("converged", "python"), ("report", "python"),
                                           ("converged", "symbolic")])
def test_static_start_of_the_symmetric_spatial_robot_is_the_planar_one(model, backend) -> None:
    """Hencky-24 (the converged model) and the report's chain, both contact backends: the
    spatial robot stands as the planar one (foot, every joint and the head to 1e-6 m, the
    foot's pitch to 1e-6 rad; measured ~1e-12), upright and straight (lateral coordinates,
    yaw and roll 0), its four corners carrying what the planar two edges carry."""
    p = apply_model(HopperParams(), model).replace(start={"kind": "static"},
                                                   contact={"backend": backend})
    (sa, ka), (sb, kb) = _static_kinematics(p), _static_kinematics(spatial(p))
    assert kb["head"][0, 1] - ka["head"][0, 1] == pytest.approx(0.0, abs=1e-6)
    assert ka["head"][0, 1] < -0.04 + build_robot(p).kinematics(
        np.zeros((1, len(sa.q))), np.zeros((1, len(sa.q))))["head"][0, 1]  # it sank ~43 mm
    np.testing.assert_allclose(kb["nodes"], ka["nodes"], atol=1e-6)
    np.testing.assert_allclose(kb["foot"], ka["foot"], atol=1e-6)
    assert np.max(np.abs(kb["nodes_3d"][..., 1])) < 1e-12
    assert abs(kb["foot_yaw"][0]) < 1e-12 and abs(kb["foot_roll"][0]) < 1e-12
    assert all(s.stance and not s.sliding for s in sb.states)
    fa = np.array(sa.contact_forces(build_robot(p)))
    fb = np.array(sb.contact_forces(build_robot(spatial(p))))
    np.testing.assert_allclose(fb[[0, 2]][:, [0, 2]] * 2, fa, atol=1e-8)  # (F_x, F_z) per edge
    np.testing.assert_allclose(fb[:, 1], 0.0, atol=1e-12)


def test_static_start_of_a_rotor_offset_is_mirror_symmetric() -> None:
    """±5 mm rotor offset: the robot leans toward the rotor (its centre of mass moves to it,
    the foot rolls down on that side) by the same amount either way; the four normal forces
    carry the weight, the two sides swap them."""
    p = spatial(apply_model(HopperParams(), "converged"))
    (sa, ka), (sb, kb) = (_static_kinematics(p.replace(head={"rotor_offset_y": d}))
                          for d in (0.005, -0.005))
    assert ka["foot_roll"][0] < -1e-4  # + offset (rotor to the left): the left side goes down
    assert kb["foot_roll"][0] == pytest.approx(-ka["foot_roll"][0], rel=1e-6)
    assert kb["head_3d"][0, 1] == pytest.approx(-ka["head_3d"][0, 1], rel=1e-6)
    robot = build_robot(p.replace(head={"rotor_offset_y": 0.005}))
    fa = np.array(sa.contact_forces(robot))
    weight = robot.total_mass() * p.sim.gravity_g
    assert fa[:, 2].sum() == pytest.approx(weight, rel=1e-8)
    fb = np.array(sb.contact_forces(robot))
    np.testing.assert_allclose(fb[[1, 0, 3, 2], 2], fa[:, 2], rtol=1e-6)  # left <-> right
    assert fa[0, 2] > fa[1, 2]  # the left corners (rotor side) carry more


def test_static_start_turned_by_an_initial_yaw_is_the_turned_equilibrium() -> None:
    """The law has no preferred ground direction: the equilibrium of a robot started with
    heading ψ is the unturned one turned by ψ about the vertical through the foot's middle
    (every body, to 1e-9 m), its stick anchors turned with it (the corners' forces too)."""
    psi = 0.7
    p = spatial(apply_model(HopperParams(), "converged")).replace(
        head={"rotor_offset_y": 0.004}, design={"clamp_yaw": 0.02})
    (sa, ka), (sb, kb) = _static_kinematics(p), _static_kinematics(p.replace(
        robot={"initial_yaw": psi}))
    c, s = math.cos(psi), math.sin(psi)
    xa, ya = ka["nodes_3d"][..., 0], ka["nodes_3d"][..., 1]
    np.testing.assert_allclose(kb["nodes_3d"][..., 0], c * xa - s * ya, atol=1e-9)
    np.testing.assert_allclose(kb["nodes_3d"][..., 1], s * xa + c * ya, atol=1e-9)
    np.testing.assert_allclose(kb["nodes_3d"][..., 2], ka["nodes_3d"][..., 2], atol=1e-12)
    assert kb["foot_yaw"][0] == pytest.approx(ka["foot_yaw"][0] + psi, abs=1e-9)
    fa = np.array(sa.contact_forces(build_robot(p)))
    fb = np.array(sb.contact_forces(build_robot(p.replace(robot={"initial_yaw": psi}))))
    np.testing.assert_allclose(fb[:, 2], fa[:, 2], atol=1e-9)
    np.testing.assert_allclose(fb[:, 0], c * fa[:, 0] - s * fa[:, 1], atol=1e-9)
    np.testing.assert_allclose(fb[:, 1], s * fa[:, 0] + c * fa[:, 1], atol=1e-9)


def test_static_start_rolled_is_the_equilibrium_tilted_onto_its_edge() -> None:
    """``robot.initial_roll`` with the static start: the equilibrium tilted about the foot's
    middle by the roll and lifted by W/2·sin(roll), released at rest: the lower (right) edge as
    deep in the ground as in the equilibrium and in stick, the upper edge airborne."""
    roll = 0.05
    p = spatial(apply_model(HopperParams(), "converged"))
    (sa, _), (sb, kb) = _static_kinematics(p), _static_kinematics(p.replace(
        robot={"initial_roll": roll}))
    assert kb["foot_roll"][0] == pytest.approx(roll, abs=1e-6)  # (its pitch, 2 mrad, couples)
    robot = build_robot(p.replace(robot={"initial_roll": roll}))
    corners = {(pt.local_x > 0, pt.local_y > 0): k for pt, *k in
               robot.points_kinematics(sb.q, np.zeros_like(sb.q))}
    up = build_robot(p)
    z0 = {(pt.local_x > 0, pt.local_y > 0): k[2] for pt, *k in
          up.points_kinematics(sa.q, np.zeros_like(sa.q))}
    for front in (False, True):
        right, left = corners[(front, False)], corners[(front, True)]
        assert right[2] == pytest.approx(z0[(front, False)], abs=2e-5)  # [m]
        assert left[2] - right[2] == pytest.approx(p.foot.width_W * math.sin(roll), rel=1e-4)
    assert [s.code for s in sb.states] == [0, 1, 0, 1]  # back left, back right, front l, front r


@pytest.mark.slow
def test_static_start_of_a_perturbed_robot_is_at_rest_in_the_simulated_robot() -> None:
    """The twin's equilibrium (Tait-Bryan nodes, cbh_exu/robots/spatial.py static_twin) mapped
    onto the simulated Lie-group robot is its equilibrium: rotor offset, clamp yaw and heading
    all set, the rotor off and hanging below its axis, nothing moves over 0.3 s (velocities
    below 1e-4 (measured 7e-9), coordinates within 1e-7; the stress-free shape falls)."""
    p = spatial(apply_model(HopperParams(), "converged")).replace(
        head={"rotor_offset_y": 0.01}, design={"clamp_yaw": 0.03},
        robot={"initial_yaw": 0.4}, start={"spin_up_time": 1e6}, sim={"t_end": 0.3})
    for _ in range(4):  # the rotor hanging: its weight has no moment about its axis
        _, kin = _static_kinematics(p)
        p = p.replace(head={"initial_angle": p.head.initial_angle - math.pi / 2
                            - float(kin["rotor_abs_angle"][0])})
    res = simulate(p)
    assert res.ok, res.reason
    tr = res.trajectory
    assert np.max(np.abs(tr.qt)) < 1e-4
    assert np.max(np.abs(tr.q - tr.q[0])) < 1e-7
    assert (tr.contact_state == 1).all()
    fall = simulate(p.replace(start={"kind": "stress_free"})).trajectory
    assert np.max(np.abs(fall.qt[:, 6:-6])) > 0.05  # the beam falls


# ================================================================== motion
@pytest.fixture(scope="module")
def short_pair() -> tuple[Result, Result]:
    """0.3 s of the Table 4.1 hop (both edges in and out of contact): planar and spatial."""
    p = HopperParams().replace(design={"omega": 20.0}, sim={"t_end": 0.3})
    return run(p), run(spatial(p))


def test_symmetric_spatial_run_is_the_planar_run(short_pair) -> None:
    a, b = short_pair
    ka = a.robot.kinematics(a.trajectory.q, a.trajectory.qt)
    kb = b.robot.kinematics(b.trajectory.q, b.trajectory.qt)
    assert b.steps == a.steps and b.newton_iterations == a.newton_iterations
    # the same equations in other coordinates, each solved to the Newton tolerance (measured
    # 6e-9 rad, 1.4e-9 m)
    np.testing.assert_allclose(kb["foot"], ka["foot"], atol=3e-8)
    np.testing.assert_allclose(kb["nodes"], ka["nodes"], atol=1e-8)
    np.testing.assert_allclose(kb["rotor_rel_omega"], ka["rotor_rel_omega"], atol=1e-6)
    # exactly in the mid-plane: the mirror-symmetric forces cancel bit for bit
    assert np.all(kb["foot_y"] == 0.0) and np.all(kb["foot_yaw"] == 0.0)
    assert np.all(kb["foot_roll"] == 0.0) and np.all(kb["nodes_3d"][..., 1] == 0.0)
    # the contact: four corners carrying what the planar two edge points carry (two each)
    np.testing.assert_allclose(b.trajectory.contact_fz[:, [0, 2]] * 2, a.trajectory.contact_fz,
                               atol=1e-4)
    np.testing.assert_array_equal(b.trajectory.contact_fz[:, 0], b.trajectory.contact_fz[:, 1])
    np.testing.assert_array_equal(b.trajectory.contact_state[:, [0, 2]],
                                  a.trajectory.contact_state)
    ea, eb = a.robot.energy(a.trajectory.q, a.trajectory.qt), b.robot.energy(
        b.trajectory.q, b.trajectory.qt)
    np.testing.assert_allclose(eb["total"], ea["total"], atol=1e-8)
    sa, sb = (r.robot.bending_stress(r.trajectory.q).sigma for r in short_pair)
    assert np.max(sa) > 5e7
    np.testing.assert_allclose(sb, sa, rtol=1e-6, atol=10.0)  # [Pa]


def test_symbolic_contact_is_the_python_contact_off_the_mid_plane() -> None:
    p = spatial(HopperParams().replace(design={"omega": 20.0}, head={"rotor_offset_y": 0.01},
                                       sim={"t_end": 0.2}))
    a = run(p)
    b = run(p.replace(contact={"backend": "symbolic"}))
    ka = a.robot.kinematics(a.trajectory.q, a.trajectory.qt)
    kb = b.robot.kinematics(b.trajectory.q, b.trajectory.qt)
    assert np.max(np.abs(ka["foot_y"])) > 1e-5  # it moves sideways
    for key in ("foot", "foot_y", "foot_yaw", "foot_roll"):
        np.testing.assert_allclose(kb[key], ka[key], atol=1e-9, err_msg=key)


@pytest.mark.parametrize("update", ["step", "event"])
def test_contact_update_policies_run_the_spatial_law(update: str) -> None:
    p = spatial(HopperParams().replace(design={"omega": 20.0}, head={"rotor_offset_y": 0.005},
                                       sim={"t_end": 0.2, "contact_update": update}))
    res = run(p)
    codes = set(np.unique(res.trajectory.contact_state))
    assert {1, 2} <= codes  # stick and slide both happen
    assert all(type(pt.state).__name__ == "SpatialContactState" for pt in res.robot.points)


def test_initial_yaw_turns_the_whole_motion() -> None:
    """A symmetric robot started with a heading ψ0 moves as the one started with 0, turned by ψ0
    about the vertical through the foot's middle (the law has no preferred ground direction).

    Converged Newton and 0.25 ms steps (the rotor's spin-up in the first step): the two runs
    differ by ~5e-10 m (at 1 ms and the default Newton tolerance the first step's iterates
    differ by ~5e-5 m: each is within the tolerance)."""
    psi = 0.4
    p = spatial(HopperParams().replace(design={"omega": 20.0}, sim={
        "t_end": 0.05, "dt": 2.5e-4, "newton_rel_tol": 1e-10, "newton_abs_tol": 1e-12}))
    a = run(p)
    b = run(p.replace(robot={"initial_yaw": psi}))
    ka = a.robot.kinematics(a.trajectory.q, a.trajectory.qt)
    kb = b.robot.kinematics(b.trajectory.q, b.trajectory.qt)
    c, s = math.cos(psi), math.sin(psi)
    xa, ya = ka["nodes_3d"][..., 0], ka["nodes_3d"][..., 1]
    np.testing.assert_allclose(kb["nodes_3d"][..., 0], c * xa - s * ya, atol=1e-8)
    np.testing.assert_allclose(kb["nodes_3d"][..., 1], s * xa + c * ya, atol=1e-8)
    np.testing.assert_allclose(kb["nodes_3d"][..., 2], ka["nodes_3d"][..., 2], atol=1e-8)
    np.testing.assert_allclose(kb["foot_yaw"], ka["foot_yaw"] + psi, atol=1e-9)
    np.testing.assert_allclose(kb["foot"][:, 1], ka["foot"][:, 1], atol=1e-9)  # height
    # the pitch (~1e-7 rad in these steps) to the Lie-group node's precision near the identity:
    # the unturned foot's rotation vector comes from a matrix logarithm good to ~6e-8 rad there
    np.testing.assert_allclose(kb["foot"][:, 2], ka["foot"][:, 2], atol=6e-8)


def test_initial_roll_rests_on_the_lower_edge_and_signs() -> None:
    roll = 0.05
    r = build_robot(spatial(HopperParams(), initial_roll=roll))
    r.mbs.Assemble()
    q = np.array(r.mbs.systemData.GetODE2Coordinates())
    kin = r.kinematics(q, np.zeros_like(q))
    assert kin["foot_roll"][0] == pytest.approx(roll, rel=1e-12)  # + = left side up
    corners = r.points_kinematics(q, np.zeros_like(q))
    z = {(pt.local_x > 0, pt.local_y > 0): c[2] for pt, *c in corners}
    assert min(z.values()) == pytest.approx(0.0, abs=1e-15)  # resting on an edge
    assert z[(True, False)] == pytest.approx(0.0, abs=1e-15)  # the right edge is down
    assert z[(True, True)] == pytest.approx(r.p.foot.width_W * math.sin(roll), rel=1e-12)
    # a rotor offset +y puts the rotor's plane to the left of the beam's mid-plane
    k2 = _initial_kinematics(spatial(HopperParams().replace(head={"rotor_offset_y": 0.01})))
    assert k2["rotor_3d"][0, 1] - k2["head_3d"][0, 1] == pytest.approx(0.01, rel=1e-12)
    # a clamp yaw + turns the beam counter-clockwise seen from above: the head, behind the foot
    # (x < 0), moves to −y
    k0 = _initial_kinematics(spatial(HopperParams()))
    k3 = _initial_kinematics(spatial(HopperParams().replace(design={"clamp_yaw": 0.1})))
    x0 = k0["head_3d"][0, 0]
    assert x0 < 0
    np.testing.assert_allclose(k3["head_3d"][0], [x0 * math.cos(0.1), x0 * math.sin(0.1),
                                                  k0["head_3d"][0, 2]], atol=1e-15)
    assert k3["foot_yaw"][0] == 0.0  # the foot itself keeps its heading


def _initial_kinematics(p: HopperParams) -> dict:
    r = build_robot(p)
    r.mbs.Assemble()
    q = np.array(r.mbs.systemData.GetODE2Coordinates())
    return r.kinematics(q, np.zeros_like(q))


# ================================================================== conservation
def free_flight(dt: float) -> HopperParams:
    """No contact, no damping, no controller; the rotor spins at 20 rad/s off the mid-plane
    (10 mm): the beam twists, bends out of its plane and the whole robot tumbles slightly."""
    return spatial(HopperParams().replace(
        contact=NO_CONTACT, head={"gain_k_ctrl": 0.0, "initial_speed": 20.0,
                                  "rotor_offset_y": 0.01},
        beam={"joint_damping_d": 0.0},
        sim={"t_end": 1.0, "dt": dt, "newton_rel_tol": 1e-10, "newton_abs_tol": 1e-12}))


@pytest.mark.slow
def test_free_flight_conserves_energy_momentum_and_angular_momentum() -> None:
    """ρ∞ = 0.8 (the spatial robot needs numerical damping: its joints are index-3 constraints
    on Lie-group nodes), Newton converged. The springs, the spherical joints and the rotor's
    revolute joint are internal: the horizontal momentum and the angular momentum about the
    centre of mass (gravity has no moment about it) are constant, while the bodies' own spin and
    their orbit about the centre of mass exchange ~3e-4 N·m·s; measured to 4e-9 N·m·s at
    dt = 5e-4 s, 1.1e-9 at 2.5e-4 (the integrator's O(dt²)). The energy error: 1.5e-7 J of
    0.46 J at 5e-4 s, 6e-8 J at 2.5e-4."""
    errors, drifts = [], []
    for dt in (5e-4, 2.5e-4):
        res = run(free_flight(dt), physical=False)
        tr, r = res.trajectory, res.robot
        e = r.energy(tr.q, tr.qt)["total"]
        assert np.max(np.abs(r.joint_rotations(tr.q)[..., 0])) > 1e-4  # the beam twists
        errors.append(np.max(np.abs(e - e[0])))
        pos, rot, vel, om = r._bodies(tr.q, tr.qt)
        bodies = [r.foot, *r.seg_bodies, r.rotor]
        m = np.array([r.mbs.GetObjectParameter(b, "mass") for b in bodies])
        J = np.array([r.mbs.GetObjectParameter(b, "inertia")[:3] for b in bodies])
        mom = np.einsum("b,tbk->tk", m, vel)
        np.testing.assert_allclose(mom[:, [0, 2]], np.broadcast_to(mom[0, [0, 2]], (len(mom), 2)),
                                   atol=1e-9)
        com = np.einsum("b,tbk->tk", m, pos) / m.sum()
        spin = np.einsum("tbij,tbj->ti", rot, J[None] * om)  # Σ R·J·ω in the world frame
        orbit = np.cross(pos - com[:, None], m[None, :, None] * vel).sum(axis=1)
        exchange = np.max(np.ptp(orbit, axis=0))
        assert exchange > 1e-4
        drift = np.max(np.ptp(spin + orbit, axis=0))
        assert drift < 1e-4 * exchange
        drifts.append(drift)
    e0 = 0.456
    assert errors[0] < 1e-6 * e0 and errors[1] < errors[0]
    assert drifts[1] < 0.5 * drifts[0]


# ================================================================== 10 s hops (slow)
@pytest.mark.slow
@pytest.mark.parametrize("kind", CHAINS)
def test_ten_second_hop_of_the_symmetric_spatial_robot_is_the_planar_hop(kind: str) -> None:
    """Speed within 0.5 % (measured −0.004 % rigid, +0.03 % Hencky); lateral displacement and
    yaw below 1e-6 (measured exactly 0)."""
    p = HopperParams().replace(design={"omega": OMEGA[kind]}, beam={"kind": kind})
    a, b = run(p), run(spatial(p))
    assert compute_metrics(a)["gait"] == compute_metrics(b)["gait"] == "hop_1to1"
    assert compute_metrics(b)["speed"] == pytest.approx(compute_metrics(a)["speed"], rel=5e-3)
    kin = b.robot.kinematics(b.trajectory.q, b.trajectory.qt)
    assert np.max(np.abs(kin["foot_y"])) < 1e-6 and np.max(np.abs(kin["foot_yaw"])) < 1e-6
    assert np.max(np.abs(kin["nodes_3d"][..., 1])) < 1e-6


@pytest.mark.slow
def test_ten_second_hop_in_the_converged_model_is_the_planar_hop() -> None:
    """The converged model (Hencky chain of 24, the static start and the 0.5 s spin-up) at
    21 rad/s, where it hops: speed within 0.5 % of the planar robot's (measured 2e-8
    relative), lateral displacement and yaw below 1e-6 (measured exactly 0), the same steps."""
    p = apply_model(HopperParams().replace(design={"omega": 21.0}), "converged")
    a, b = run(p), run(spatial(p))
    ma, mb = compute_metrics(a), compute_metrics(b)
    assert ma["gait"] == mb["gait"] == "hop_1to1"
    assert mb["speed"] == pytest.approx(ma["speed"], rel=5e-3)
    kin = b.robot.kinematics(b.trajectory.q, b.trajectory.qt)
    assert np.max(np.abs(kin["foot_y"])) < 1e-6 and np.max(np.abs(kin["foot_yaw"])) < 1e-6
    assert np.max(np.abs(kin["nodes_3d"][..., 1])) < 1e-6
    assert mb["lateral_drift"] == 0.0 and mb["heading_change"] == 0.0
    assert mb["fell_sideways"] is False and mb["max_roll"] < 1e-6


@pytest.mark.slow
def test_mirrored_rotor_offsets_turn_and_drift_the_other_way() -> None:
    """head.rotor_offset_y = ±5 mm over 10 s: the same heading change and lateral drift (within
    2 %; measured to all printed digits), opposite signs; the robot stays upright."""
    p = spatial(HopperParams().replace(design={"omega": 20.0}))
    out = []
    for d in (0.005, -0.005):
        res = run(p.replace(head={"rotor_offset_y": d}))
        kin = res.robot.kinematics(res.trajectory.q, res.trajectory.qt)
        out.append((kin["foot_yaw"][-1], kin["foot_y"][-1]))
        assert not compute_metrics(res)["fallen"] and np.max(np.abs(kin["foot_roll"])) < 0.05
    (yaw_a, y_a), (yaw_b, y_b) = out
    assert abs(yaw_a) > 0.05 and abs(y_a) > 0.01  # it really turns and drifts
    assert yaw_b == pytest.approx(-yaw_a, rel=0.02)
    assert y_b == pytest.approx(-y_a, rel=0.02)


@pytest.mark.slow
def test_a_robot_released_far_enough_rolled_falls_sideways() -> None:
    """Table 4.1 (centre of mass h = 0.186 m above the foot: statically it tips beyond
    atan(W/2/h) = 0.587 rad) released from rest rolled by 0.3 rad comes back upright; released at
    0.85 rad it goes over its edge (|roll| passes π/2, then the foot-corner contact lets it roll
    on): fell_sideways, no success. The metrics' max_roll is the largest |roll|."""
    p = spatial(HopperParams().replace(design={"omega": 20.0}, sim={"t_end": 1.5}))
    kin0 = _initial_kinematics(p)
    h = kin0["com_3d"][0, 2] - kin0["foot_3d"][0, 2]
    assert math.atan(0.5 * p.foot.width_W / h) == pytest.approx(0.587, abs=2e-3)
    up = run(p.replace(robot={"initial_roll": 0.3}))
    m = compute_metrics(up)
    assert m["fell_sideways"] is False and m["max_roll"] == pytest.approx(0.3, abs=1e-6)
    kin = up.robot.kinematics(up.trajectory.q[-1:], up.trajectory.qt[-1:])
    assert abs(kin["foot_roll"][0]) < 0.05
    over = compute_metrics(run(p.replace(robot={"initial_roll": 0.85})))
    assert over["fell_sideways"] is True and over["success"] is False
    assert over["max_roll"] > 0.5 * math.pi


# ================================================================== signals in the run's files
def test_trajectory_files_carry_the_lateral_signals(tmp_path) -> None:
    """trajectory.npz/.csv of a spatial run: foot_y [m], foot_yaw, foot_roll [rad] as the
    kinematics give them; a planar run's files have no such columns."""
    from cbh_exu.app.outputs import write_trajectory

    p = HopperParams().replace(design={"omega": 20.0}, head={"rotor_offset_y": 0.01},
                               sim={"t_end": 0.1})
    res = run(spatial(p))
    files = write_trajectory(res, tmp_path / "s.npz", tmp_path / "s.csv")
    header = files["csv"].read_text().splitlines()[0].split(",")
    for col in ("foot_y [m]", "foot_yaw [rad]", "foot_roll [rad]"):
        assert col in header
    data = np.loadtxt(files["csv"], delimiter=",", skiprows=1)
    kin = res.robot.kinematics(res.trajectory.q, res.trajectory.qt)
    np.testing.assert_allclose(data[:, header.index("foot_y [m]")], kin["foot_y"], atol=1e-14)
    npz = np.load(files["npz"])
    assert np.array_equal(npz["foot_roll"], kin["foot_roll"]) and np.max(np.abs(kin["foot_y"])) > 0
    planar = write_trajectory(run(p.replace(head={"rotor_offset_y": 0.0})), tmp_path / "p.npz",
                              tmp_path / "p.csv")
    assert "foot_y" not in planar["csv"].read_text().splitlines()[0]
    assert "foot_y" not in np.load(planar["npz"]).files
