"""Physical validation of the assembled hopper: statics, energy, convergence, tracking, equivalence.

Each test compares a simulation against a closed form, a conservation law, a convergence study or
numbers computed independently in tests/support/helpers.py (from the report's tables). Runs are
short or shared (cached) so the module stays fast (~20 s on 2 cores).
"""

from __future__ import annotations

import functools
import math

import numpy as np
import pytest
from support import helpers as h

from cbh_exu import HopperParams, simulate
from cbh_exu import contact as contact_module
from cbh_exu.analysis.metrics import compute_metrics
from cbh_exu.robots.parts import rotor_properties
from cbh_exu.simulation import Result

G = 9.81
NO_CONTACT = {"k_z": 0.0, "d_z": 0.0, "k_xy": 0.0, "d_xy": 0.0}  # every contact force is 0


@functools.cache
def run(p: HopperParams, metrics: bool = True, physical: bool = True) -> Result:
    """One simulation per parameter set for the whole module (HopperParams is frozen/hashable).

    Free-flight runs skip the metrics: the head is below z = 0 at once, which metrics.py cannot
    handle yet (see test_early_fall_is_a_result_not_an_exception). They have no ground on
    purpose (``physical=False``: checks.physical_problems would refuse k_z = 0).
    """
    res = simulate(p, physical=physical)
    assert res.ok, res.reason
    return res


# These tests read the minimal coordinates of the kinematic-tree formulation directly (q = foot
# x, z, pitch, joint deviations, rotor angle) and compare with references computed from them
# independently; tests/sim/test_robot_bodies.py shows the default "bodies" formulation gives the
# same trajectories (1e-7 m at dt = 1e-4).
TREE = HopperParams().replace(beam={"formulation": "tree"})


def hopping(dt: float = 1e-3, **groups) -> HopperParams:
    """Table 4.1 at ω = 20 rad/s: hops forward at ~0.1 m/s."""
    groups.setdefault("design", {})
    groups["design"] = {"omega": 20.0, **groups["design"]}
    groups["sim"] = {"dt": dt, **groups.get("sim", {})}
    return TREE.replace(**groups)


# ================================================================== statics
def test_statics_sink_pitch_and_joint_moments() -> None:
    """Rotor stopped and hanging down: the robot rests on 4 corners × k_z = 560 N/m.

    The reference (helpers.static_equilibrium) solves the equilibrium independently: mean sink
    W/(4·k_z), pitch from the contact springs' moment k_z·L²·sinθcosθ = −W·(x_com − x_foot), and
    each joint's k·β_i = gravity moment of everything above it. The beam is offset by 0.09 rad so
    that the centre of mass is well off the foot middle and the foot pitches (beyond π/32 =
    0.098 rad its first joint would start below the ground, which is refused). The joint damping
    is raised to 0.3 N·m·s/rad only so that the light beam modes settle within 3 s (equilibria do
    not depend on dampers).
    """
    offset = 0.09
    ref = h.static_equilibrium(offset)
    p = TREE.replace(
        design={"omega": 1e-6, "offset_angle": offset},
        head={"initial_speed": 0.0, "initial_angle": -math.pi / 2 - ref.top_angle},
        beam={"joint_damping_d": 0.3}, sim={"t_end": 3.0})
    res = run(p)
    q, qt = res.trajectory.q[-1], res.trajectory.qt[-1]
    assert np.max(np.abs(qt)) < 1e-3  # at rest
    # weight / total k_z; the two contact points' mean sink is the foot middle's z
    weight = res.robot.total_mass() * G
    assert res.robot.total_mass() == pytest.approx(h.total_mass_ref(), rel=1e-12)
    assert ref.z0 == pytest.approx(-weight / 560.0, rel=1e-12)
    x_c = res.robot.p.foot.length_L / 2
    z_back, z_front = q[1] - x_c * math.sin(q[2]), q[1] + x_c * math.sin(q[2])
    assert 0.5 * (z_back + z_front) == pytest.approx(ref.z0, rel=1e-3)  # measured 5e-5
    assert z_back < 0 and z_front < 0  # both edges carry load
    assert q[2] == pytest.approx(ref.pitch, rel=1e-2)  # measured 0.2 %
    assert abs(ref.pitch) > 1e-3  # the pitch is not negligible in this configuration
    beta = q[3:-1]
    assert np.max(np.abs(beta - ref.beta)) < 5e-3 * np.max(np.abs(ref.beta))  # measured 9e-4
    # the contact forces carry the weight
    assert np.sum(res.trajectory.contact_fz[-1]) == pytest.approx(weight, rel=1e-3)


# ================================================================== energy
def free_flight(*, rho: float = 1.0, d: float = 0.0, gain: float = 0.0, v0: float = 20.0,
                dt: float = 5e-4, t_end: float = 2.0) -> HopperParams:
    """No ground forces at all; gravity on: the robot falls freely while the rotor spins.

    Newton is converged tightly: these tests measure the integrator, not the Newton tolerance.
    """
    return TREE.replace(
        contact=NO_CONTACT, head={"gain_k_ctrl": gain, "initial_speed": v0},
        beam={"joint_damping_d": d},
        sim={"t_end": t_end, "dt": dt, "spectral_radius": rho, "newton_rel_tol": 1e-10,
             "newton_abs_tol": 1e-12})


@functools.cache
def balance(p: HopperParams) -> dict[str, np.ndarray]:
    """Energies of a run: total (robot.energy), internal (minus the centre of mass's kinetic and
    potential energy, König), joint damping loss and motor work.

    Damping loss and motor work use the step's mid velocity (v_n + v_{n+1})/2: with ρ∞ = 1
    generalized-α is the trapezoidal rule, whose discrete energy balance for a linear damper
    d·v is exactly Σ dt·d·v_mid².
    """
    res = run(p, metrics=False, physical=False)
    tr, robot = res.trajectory, res.robot
    e = robot.energy(tr.q, tr.qt)["total"]
    b = h.bodies(tr.q, tr.qt, p.head.initial_angle)
    pos, vel = b.com()
    m = b.total
    e_int = e - 0.5 * m * np.sum(vel**2, axis=1) - m * G * pos[:, 1]
    dt = np.diff(tr.t)
    beta_t = tr.qt[:, 3:3 + h.N_ELEM]
    mid = 0.5 * (beta_t[1:] + beta_t[:-1])
    loss = np.r_[0.0, np.cumsum(dt * p.beam.joint_damping_d * np.sum(mid**2, axis=1))]
    w = tr.qt[:, -1]
    w_mid = 0.5 * (w[1:] + w[:-1])
    cmd = p.head.direction * p.design.omega
    work = np.r_[0.0, np.cumsum(dt * p.head.gain_k_ctrl * (cmd - w_mid) * w_mid)]
    return {"t": tr.t, "total": e, "internal": e_int, "loss": loss, "work": work, "com": pos,
            "com_v": vel, "mass": m}


@pytest.mark.parametrize("d", [0.0, 0.003])
def test_free_flight_energy_is_conserved(d: float) -> None:
    """ρ∞ = 1, controller off: total energy + joint damping loss is constant.

    Relative to the vibration (internal) energy E_int(0) ≈ 7.4e-3 J the error stays below 1e-4
    (measured 1.9e-5 at dt = 5e-4). The inertial-frame total also holds to 1e-6 of the potential
    energy released by the fall (measured 1e-7): its error is larger in absolute terms because
    the fall velocity multiplies the rotor's velocity in ½m|v|² (trapezoidal O(dt²) error).
    """
    b = balance(free_flight(d=d))
    e0 = b["internal"][0]
    assert e0 > 5e-3  # the spinning rotor: ½·J·ω² ≈ 8.8e-3 J (part of it is CoM motion)
    drift_int = b["internal"] - e0 + b["loss"]
    assert np.max(np.abs(drift_int)) < 1e-4 * e0
    drift_tot = b["total"] - b["total"][0] + b["loss"]
    fall = b["mass"] * G * abs(b["com"][-1, 1] - b["com"][0, 1])
    assert fall > 10.0
    assert np.max(np.abs(drift_tot)) < 1e-6 * fall
    if d > 0:  # the damping loss is resolved: much larger than the error bound
        assert b["loss"][-1] > 100 * 1e-4 * e0
    # the centre of mass falls with exactly g and keeps its horizontal velocity
    t = b["t"]
    coef = np.polyfit(t, b["com"][:, 1], 2)
    assert 2 * coef[0] == pytest.approx(-G, rel=1e-6)
    assert np.ptp(b["com_v"][:, 0]) < 1e-5  # the rotor's own speed is ~0.7 m/s


def test_free_flight_energy_error_is_second_order_in_dt() -> None:
    """The remaining error is the integrator's O(dt²) (not a modelling error, which would not
    shrink with dt): halving dt divides it by ~4 (measured 3.8)."""
    err = []
    for dt in (1e-3, 5e-4):
        b = balance(free_flight(dt=dt))
        err.append(np.max(np.abs(b["internal"] - b["internal"][0])))
    assert 3.0 < err[0] / err[1] < 5.0


def test_default_spectral_radius_numerical_dissipation() -> None:
    """What the default ρ∞ = 0.8 loses against ρ∞ = 1 in 2 s of free vibration at dt = 1e-3.

    Measured: ~3e-8 J, i.e. ~5e-6 of the vibration energy (the excited modes are slow, ω·dt ≲
    0.1, where generalized-α barely damps). A ρ∞ = 0 run loses ~100x more.
    """
    ref = balance(free_flight(dt=1e-3))
    dflt = balance(free_flight(dt=1e-3, rho=0.8))
    e0 = ref["internal"][0]
    loss = ref["internal"][-1] - dflt["internal"][-1]
    assert 0.0 < loss < 5e-5 * e0


def test_energy_balance_with_the_speed_controller() -> None:
    """Controller on (k_ctrl = 0.1, spin-up from rest to 20 rad/s), joint damping on:
    ΔE = motor work ∫T·ω_rel dt − damping loss, T = k_ctrl·(ω_des − ω_rel).

    Measured at dt = 5e-4, ρ∞ = 1: error 4e-6 J against a motor work of 1.5e-2 J (2.6e-4).
    """
    p = free_flight(d=0.003, gain=0.1, v0=0.0, t_end=2.0)
    b = balance(p)
    work = b["work"][-1]
    assert work > 1e-2  # ½·J·ω² of the rotor ≈ 8.8e-3 J plus the losses
    resid = b["internal"] - b["internal"][0] + b["loss"] - b["work"]
    assert np.max(np.abs(resid)) < 1e-3 * work
    resid_tot = b["total"] - b["total"][0] + b["loss"] - b["work"]
    fall = b["mass"] * G * abs(b["com"][-1, 1] - b["com"][0, 1])
    assert np.max(np.abs(resid_tot)) < 1e-6 * fall
    # the rotor ends at its commanded speed (relative to the head)
    assert res_omega(p) == pytest.approx(p.head.direction * p.design.omega, rel=1e-3)


def res_omega(p: HopperParams) -> float:
    return float(run(p, metrics=False, physical=False).trajectory.qt[-1, -1])


# ================================================================== convergence
@pytest.mark.slow
def test_forward_speed_converges_in_dt() -> None:
    """Table 4.1 at ω = 20 rad/s for the full 10 s: speed at dt and dt/2 within 2 %.

    Measured: 0.10136 (1e-3), 0.10203 (5e-4), 0.10230 (2.5e-4) m/s: differences 0.66 % and
    0.26 %, i.e. ~first order (the contact state switches at step ends).
    """
    coarse = compute_metrics(run(hopping(1e-3)))["speed"]
    fine = compute_metrics(run(hopping(5e-4)))["speed"]
    assert fine > 0.05  # it hops forward
    assert coarse == pytest.approx(fine, rel=0.02)


# ================================================================== rotor speed tracking
def test_rotor_tracks_its_commanded_speed() -> None:
    """P controller T = k_ctrl·(ω_des − ω): the error is ≈ disturbance torque / k_ctrl.

    The rotor (m = 41.4 g, centre of mass at c = 31.6 mm) feels gravity and the head's
    acceleration: e = ω − ω_des ≈ [m·c·(e_r × (g − a_head)) − J_axis·ω̇_abs]/k_ctrl (J/k_ctrl
    = 0.44 ms, far below a rotor period). Gravity alone gives an amplitude m·g·c/k = 0.128 rad/s
    (rms 0.091); hopping head accelerations (~1.2 g rms) roughly double it. Bounds: rms < 2 % of
    ω, max < 5 % of ω; measured rms 0.177 rad/s (0.89 %), max 0.727 rad/s (3.6 %). The error's
    time history matches that torque prediction to 2 % rms (measured 1.4 %).
    """
    p = hopping(1e-3)
    res = run(p)
    met = compute_metrics(res)
    omega = p.design.omega
    m, c = h.M_ROT + h.M_LINK, h.rotor_com_radius()
    gravity_rms = m * G * c / h.K_CTRL / math.sqrt(2)
    assert 0.5 * gravity_rms < met["omega_error_rms"] < 0.02 * omega
    assert met["omega_error_max"] < 0.05 * omega
    # the torque prediction, from the trajectory's head acceleration (window of the metrics)
    tr = res.trajectory
    keep = np.r_[True, np.diff(tr.t) > 0]  # sample times must increase (guard)
    t, q, qt = tr.t[keep], tr.q[keep], tr.qt[keep]
    kin = res.robot.kinematics(q, qt)
    a_head = np.gradient(kin["head_v"], t, axis=0)
    w_dot = np.gradient(kin["rotor_abs_omega"], t)
    phi = kin["rotor_abs_angle"]
    g_eff = np.array([0.0, -G]) - a_head
    torque = m * c * (np.cos(phi) * g_eff[:, 1] - np.sin(phi) * g_eff[:, 0])
    e_pred = (torque - h.rotor_inertia_axis() * w_dot) / h.K_CTRL
    e = qt[:, -1] - p.head.direction * omega
    w = t >= 2.0
    assert np.sqrt(np.mean(e[w] ** 2)) == pytest.approx(met["omega_error_rms"], rel=1e-2)
    assert np.sqrt(np.mean((e - e_pred)[w] ** 2)) < 0.02 * np.sqrt(np.mean(e[w] ** 2))


# ================================================================== model equivalence
def test_two_points_with_two_corners_equal_four_corner_points() -> None:
    """The in-plane equivalence of contact.points = 2 (2 corners each) and 4 (1 corner each).

    With Newton converged tightly, so that only the summation order of the forces differs.
    """
    tight = {"t_end": 2.0, "newton_rel_tol": 1e-10, "newton_abs_tol": 1e-12}
    two = run(hopping(sim=tight))
    four = run(hopping(contact={"points": 4}, sim=tight))
    a, b = two.trajectory, four.trajectory
    assert np.array_equal(a.t, b.t)
    np.testing.assert_allclose(b.q, a.q, rtol=0, atol=1e-11)  # measured 9e-14
    np.testing.assert_allclose(b.qt, a.qt, rtol=0, atol=1e-8)
    for j2, (j4a, j4b) in ((0, (0, 1)), (1, (2, 3))):
        np.testing.assert_allclose(b.contact_fz[:, j4a] + b.contact_fz[:, j4b],
                                   a.contact_fz[:, j2], rtol=0, atol=1e-9)
        np.testing.assert_allclose(b.contact_fx[:, j4a] + b.contact_fx[:, j4b],
                                   a.contact_fx[:, j2], rtol=0, atol=1e-9)
        assert np.array_equal(b.contact_state[:, j4a], a.contact_state[:, j2])
        assert np.array_equal(b.contact_state[:, j4b], a.contact_state[:, j2])
    assert np.any(a.contact_state == 0) and np.any(a.contact_state == 2)  # it hops and slides


# ================================================================== determinism
def test_same_parameters_give_bitwise_identical_runs() -> None:
    p = hopping(sim={"t_end": 2.0})
    a, b = simulate(p), simulate(p)
    for name in ("t", "q", "qt", "contact_fx", "contact_fz", "contact_state"):
        assert np.array_equal(getattr(a.trajectory, name), getattr(b.trajectory, name)), name
    assert a.newton_iterations == b.newton_iterations and a.steps == b.steps
    assert compute_metrics(a)["speed"] == compute_metrics(b)["speed"]


# ================================================================== failure handling
SHORT = HopperParams().replace(sim={"t_end": 0.1})


def _touching(z: float) -> bool:
    return z < -1e-5  # only once the foot has landed: inside the solver, not at build time


def test_exception_inside_the_solver_is_a_failed_result_naming_it(monkeypatch) -> None:
    original = contact_module.force

    def exploding(x, z, vx, vz, state, p):
        if _touching(z):
            raise RuntimeError("contact exploded")
        return original(x, z, vx, vz, state, p)

    monkeypatch.setattr(contact_module, "force", exploding)
    res = simulate(SHORT)
    assert res.ok is False
    assert res.reason.startswith("solver error")
    assert "contact exploded" in res.reason
    assert 0 < res.steps < 100
    assert compute_metrics(res)["ok"] is False and compute_metrics(res)["success"] is False


def test_nan_contact_force_is_a_failed_result(monkeypatch) -> None:
    original = contact_module.force

    def nan_force(x, z, vx, vz, state, p):
        if _touching(z):
            return math.nan, math.nan
        return original(x, z, vx, vz, state, p)

    monkeypatch.setattr(contact_module, "force", nan_force)
    res = simulate(SHORT)
    assert res.ok is False and res.reason
    assert compute_metrics(res)["success"] is False


def test_exception_while_building_is_a_failed_result(monkeypatch) -> None:
    def broken(*args, **kwargs):
        raise RuntimeError("broken contact law")

    monkeypatch.setattr(contact_module, "force", broken)
    res = simulate(SHORT)
    assert res.ok is False and "broken contact law" in res.reason
    assert res.trajectory is None


def test_build_failure_carries_failed_metrics() -> None:
    res = simulate(HopperParams().replace(design={"thickness": -1.0}))
    assert compute_metrics(res)["ok"] is False and compute_metrics(res)["success"] is False
    assert math.isnan(compute_metrics(res)["speed"])


def test_early_fall_is_a_result_not_an_exception() -> None:
    # a 0.3 mm beam collapses under the head within the first 2 s of a 10 s run
    res = simulate(HopperParams().replace(design={"thickness": 3e-4}, sim={"t_end": 3.0}))
    assert compute_metrics(res)["fallen"] is True and compute_metrics(res)["success"] is False


def test_newton_that_cannot_converge_is_a_failed_result() -> None:
    p = SHORT.replace(sim={"newton_max_iter": 1, "newton_rel_tol": 1e-14,
                           "newton_abs_tol": 1e-14})
    res = simulate(p)
    assert res.ok is False and "converge" in res.reason
    assert compute_metrics(res)["success"] is False


def test_invalid_design_is_a_failed_result() -> None:
    res = simulate(HopperParams().replace(design={"thickness": -1.0}))
    assert res.ok is False and "design.thickness" in res.reason
    assert res.trajectory is None


def test_trajectory_times_strictly_increase() -> None:
    res = run(hopping(sim={"t_end": 2.0}))
    assert np.all(np.diff(res.trajectory.t) > 0)


def test_rotor_properties_used_by_the_tree() -> None:
    # guard for the tracking test's reference numbers
    m, c, _ = rotor_properties(HopperParams())
    assert (m, c) == pytest.approx((h.M_ROT + h.M_LINK, h.rotor_com_radius()), rel=1e-12)
