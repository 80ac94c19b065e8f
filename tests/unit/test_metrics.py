"""Every metric of :mod:`cbh_exu.analysis.metrics` on synthetic trajectories with closed-form
answers.

No simulation runs here: a :class:`Trajectory` is written from analytic motion (constant-velocity
drift of the foot, parabolic free-flight arcs of a foot edge with apex g·τ²/8, a rotor speed
ω_c − δ + A·sin(2π·f·t) whose controller power k·(ω_c − ω)·ω has the mean k·(δ·(ω_c − δ) − A²/2))
and handed to :func:`compute_metrics` with a stub robot whose ``kinematics`` reads the foot pose,
the beam's joint angles, the head height and the rotor angle and speed straight from the columns
of ``q``/``qt``. Every expected value below comes from those formulas, not from the code.

Sampling: dt = 1 ms, the hop period T = 0.4 s (400 samples) and the flight τ = 0.1 s (100
samples) so the 8 s window [2 s, 10 s] holds 20 whole periods. Shares (duty factor, flight and
slide share) are counted on samples, so they match the continuous-time fractions within a few
samples per period (tolerance 3·dt/T).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pytest

from cbh_exu.analysis.metrics import (
    HOP_1TO1_TOLERANCE,
    HOP_MIN_HEIGHT,
    compute_metrics,
    gait_metrics,
    window_start,
)
from cbh_exu.params import HopperParams
from cbh_exu.robots.chain_base import FootContactRobot
from cbh_exu.simulation import Result, Trajectory

G = 9.81
DT = 1e-3
T_END = 10.0
PERIOD = 0.4  # [s] hop (and rotor turn) period: 400 samples
FLIGHT = 0.1  # [s] flight time τ of an arc: 100 samples
F_HOP = 1.0 / PERIOD  # 2.5 Hz
OMEGA_MEAN = 2.0 * math.pi * F_HOP  # [rad/s] mean rotor speed: one turn per hop period
DELTA = 0.5  # [rad/s] mean lag of the rotor behind the command
AMP = 1.0  # [rad/s] amplitude of the rotor speed ripple
V_X = 0.1  # [m/s] forward drift of the foot
FOOT_L = 0.275  # [m] foot length: contact points at ±L/2
MASS = 0.5  # [kg] the stub robot's total mass
K_CTRL = 0.1  # [N·m·s/rad] rotor speed controller gain
TOL_SHARE = 3.0 * DT / PERIOD  # sample counting of a share, see the module doc


@dataclass
class _Point:
    local_x: float


@dataclass
class _Chain:
    """What :func:`cbh_exu.analysis.stress.beam_stress` reads of a chain beam: 2 joints (foot,
    head base) and one elastic chord plus the head segment."""

    rest_angles: np.ndarray
    stiffness: np.ndarray
    lengths: np.ndarray


class StubRobot:
    """A robot whose kinematics are the columns of q: foot x, z, pitch [0:3], the two joints'
    absolute segment angles [3:5], head height [5], rotor angle relative to the head [6]; qt[6]
    the rotor's relative speed."""

    def __init__(self, p: HopperParams, stiffness: float = 2.0):
        self.p = p
        self.points = [_Point(-0.5 * FOOT_L), _Point(0.5 * FOOT_L)]
        self.beam = _Chain(rest_angles=np.array([0.3, -0.2]),
                           stiffness=np.array([stiffness, stiffness]),
                           lengths=np.array([0.1, 0.05]))

    def total_mass(self) -> float:
        return MASS

    # a chain robot's stress: from the joint springs' moments (kinematics' foot pitch and angles)
    bending_stress = FootContactRobot.bending_stress

    def kinematics(self, q: np.ndarray, qt: np.ndarray) -> dict[str, np.ndarray]:
        head_z = q[:, 5]
        nodes = np.zeros((len(q), 3, 2))
        nodes[:, 1:, 1] = head_z[:, None]
        return {"foot": q[:, 0:3], "angles": q[:, 3:5], "nodes": nodes,
                "rotor_rel_angle": q[:, 6], "rotor_rel_omega": qt[:, 6]}


def params(t_end: float = T_END, **groups: dict) -> HopperParams:
    """The default design with the command ω_c = OMEGA_MEAN + δ (direction from the defaults)."""
    p = HopperParams()
    omega = OMEGA_MEAN + DELTA
    sim = {"t_end": t_end, "dt": DT, "speed_window": 8.0, **groups.pop("sim", {})}
    head = {"gain_k_ctrl": K_CTRL, **groups.pop("head", {})}
    design = {"omega": omega, **groups.pop("design", {})}
    return p.replace(sim=sim, head=head, design=design, **groups)


def arcs(i: np.ndarray, period_n: int, flight_n: int, apex: float) -> tuple[np.ndarray,
                                                                              np.ndarray]:
    """Heights of parabolic free-flight arcs z = g'/2·s·(τ − s) (apex ``apex`` at s = τ/2) that
    start every ``period_n`` samples and last ``flight_n`` samples, and the airborne mask
    (0 < s < τ: lift-off and touch-down samples are on the ground)."""
    k = i % period_n
    s, tau = k * DT, flight_n * DT
    g_eff = 8.0 * apex / tau**2
    air = (k > 0) & (k < flight_n)
    return np.where(air, 0.5 * g_eff * s * (tau - s), 0.0), air


def synthetic(p: HopperParams, *, pose: str = "pronk", apex: float = G * FLIGHT**2 / 8,
              hop_every: int = 1, joint_dev: float = 0.0, head_z: np.ndarray | None = None,
              ok: bool = True, slide_front: bool = False, shift: int = 0) -> Result:
    """A Result of analytic motion (module doc).

    ``pose="pronk"``: the whole foot flies (pitch 0, both edges in the air together); ``"rock"``:
    only the back edge lifts (the foot pitches about its front edge, which stays on the ground).
    ``hop_every``: an arc every that many rotor turns. In stance a point slides for the first τ
    after touch-down, then sticks (``slide_front``: the front edge always slides).
    ``joint_dev``: the head joint's deviation from its rest angle at its peak (t = 5 s).
    ``shift``: the arcs start that many samples earlier (the window may open mid-flight).
    """
    n = int(round(p.sim.t_end / DT))
    i = np.arange(n + 1)
    t = i / round(1.0 / DT)  # correctly rounded: t = 2 s is a sample
    period_n, flight_n = int(round(PERIOD / DT)) * hop_every, int(round(FLIGHT / DT))
    z_arc, air = arcs(i + shift, period_n, flight_n, apex)
    q = np.zeros((n + 1, 7))
    qt = np.zeros((n + 1, 7))
    q[:, 0] = V_X * t
    q[:, 5] = 0.25 if head_z is None else head_z
    half = 0.5 * FOOT_L
    if pose == "pronk":
        q[:, 1] = z_arc
        air_pts = np.stack([air, air], axis=1)
    else:  # rock about the front edge: z_back = z_front + L·(−sin pitch)
        q[:, 2] = -np.arcsin(z_arc / FOOT_L)
        q[:, 1] = -half * np.sin(q[:, 2])  # the front edge stays at z = 0
        air_pts = np.stack([air, np.zeros_like(air)], axis=1)
    rest = StubRobot(p).beam.rest_angles
    bump = joint_dev * np.exp(-((t - 5.0) / 0.05) ** 2)  # peak exactly at t = 5 s
    q[:, 3] = q[:, 2] + rest[0]
    q[:, 4] = q[:, 3] + rest[1] + bump
    cmd = p.head.direction * p.design.omega
    sign = p.head.direction
    phase = 2.0 * math.pi * F_HOP * t
    qt[:, 6] = cmd - sign * DELTA + AMP * np.sin(phase)
    q[:, 6] = (cmd - sign * DELTA) * t - AMP / (2 * math.pi * F_HOP) * (np.cos(phase) - 1.0)
    since_landing = ((i + shift) % period_n) - flight_n  # samples since touch-down (>= 0 in stance)
    state = np.where(air_pts, 0, 1)
    sliding = (~air_pts) & (since_landing >= 0)[:, None] & (since_landing < flight_n)[:, None]
    state[sliding] = 2
    if slide_front:
        state[:, 1] = np.where(air_pts[:, 1], 0, 2)
    zeros = np.zeros((n + 1, 2))
    tr = Trajectory(t=t, q=q, qt=qt, contact_fx=zeros, contact_fz=zeros,
                    contact_state=state.astype(np.int8))
    return Result(params=p, ok=ok, reason="" if ok else "synthetic failure", trajectory=tr,
                  robot=StubRobot(p), wall_time=1.0, steps=n)


# ------------------------------------------------------------------------------------------------
# speed, distance, window


def test_window_start_closed_form() -> None:
    assert window_start(10.0, 8.0) == pytest.approx(2.0)
    assert window_start(1.0, 8.0) == pytest.approx(0.2)  # shorter than the window: last 80 %
    assert window_start(8.0, 8.0) == pytest.approx(1.6)


def test_speed_and_distance_of_a_constant_drift() -> None:
    m = compute_metrics(synthetic(params()))
    assert m["distance"] == pytest.approx(V_X * 8.0, rel=1e-9)
    assert m["speed"] == pytest.approx(V_X, rel=1e-9)
    assert m["ok"] is True and m["fallen"] is False and math.isnan(m["t_fall"])
    assert m["success"] is True


def test_short_run_measures_its_last_80_percent() -> None:
    m = compute_metrics(synthetic(params(t_end=1.0)))
    assert m["distance"] == pytest.approx(V_X * 0.8, rel=1e-9)
    assert m["speed"] == pytest.approx(V_X, rel=1e-9)


def test_fall_in_the_window_measures_up_to_the_fall_over_the_whole_window() -> None:
    t = np.arange(10001) / 1000.0
    t_fall = 6.0
    head_z = 0.25 * (t_fall - t) / t_fall  # reaches z = 0 at t = 6 s
    m = compute_metrics(synthetic(params(), head_z=head_z))
    assert m["fallen"] is True and m["success"] is False
    assert m["t_fall"] == pytest.approx(t_fall, abs=DT)
    # the report's MATLAB: distance up to the fall over the full 8 s window
    assert m["distance"] == pytest.approx(V_X * (t_fall - 2.0), abs=V_X * DT)
    assert m["speed"] == pytest.approx(V_X * (t_fall - 2.0) / 8.0, abs=V_X * DT)


def test_fall_before_the_window_has_no_speed() -> None:
    t = np.arange(10001) / 1000.0
    m = compute_metrics(synthetic(params(), head_z=0.25 - 0.25 * t))  # on the ground at 1 s
    assert m["fallen"] is True and m["t_fall"] == pytest.approx(1.0, abs=DT)
    assert math.isnan(m["speed"]) and math.isnan(m["distance"]) and m["success"] is False
    assert "duty_factor" not in m  # no window metrics


def test_failed_run_has_no_speed_and_no_success() -> None:
    m = compute_metrics(synthetic(params(), ok=False))
    assert m["ok"] is False and m["reason"] == "synthetic failure"
    assert math.isnan(m["speed"]) and m["success"] is False


def test_run_that_stopped_early_is_no_success() -> None:
    res = synthetic(params())
    tr = res.trajectory
    k = 9000  # the trajectory ends at 9 s of a nominal 10 s run
    res.trajectory = Trajectory(tr.t[:k], tr.q[:k], tr.qt[:k], tr.contact_fx[:k],
                                tr.contact_fz[:k], tr.contact_state[:k])
    m = compute_metrics(res)
    assert m["success"] is False and m["fallen"] is False


# ------------------------------------------------------------------------------------------------
# hop height, duty factor, hop frequency, flight and slide shares


def test_pronk_hop_height_frequency_duty_and_shares() -> None:
    m = compute_metrics(synthetic(params()))
    apex = G * FLIGHT**2 / 8.0  # the free-flight arc of flight time τ
    assert m["hop_height_mean"] == pytest.approx(apex, rel=1e-9)
    assert m["hop_height_max"] == pytest.approx(apex, rel=1e-9)
    assert m["lift_height_median"] == pytest.approx(apex, rel=1e-9)
    assert m["hop_frequency"] == pytest.approx(F_HOP, rel=1e-9)  # 20 lift-offs in 8 s
    assert m["duty_factor"] == pytest.approx(1.0 - FLIGHT / PERIOD, abs=TOL_SHARE)
    assert m["flight_share"] == pytest.approx(FLIGHT / PERIOD, abs=TOL_SHARE)  # both edges up
    # slides τ of its T − τ stance
    assert m["slide_share"] == pytest.approx(FLIGHT / (PERIOD - FLIGHT), abs=TOL_SHARE)


def test_a_flight_cut_by_the_window_start_is_not_an_apex() -> None:
    # the window opens 70 ms into a flight, past its apex (50 ms): the rest of that arc is lower
    # than every apex; only flights that lift off in the window count (as for hop_frequency)
    apex = G * FLIGHT**2 / 8.0
    m = compute_metrics(synthetic(params(), shift=70))
    assert m["hop_height_mean"] == pytest.approx(apex, rel=1e-9)
    assert m["hop_frequency"] == pytest.approx(F_HOP, rel=1e-9)


def test_rocking_on_the_back_edge() -> None:
    apex = 0.03  # the report's ~3 cm lift of the back edge
    m = compute_metrics(synthetic(params(), pose="rock", apex=apex, slide_front=True))
    assert m["lifting_point"] == 0  # the back edge
    assert m["hop_height_mean"] == pytest.approx(apex, rel=1e-9)  # only the back edge's arcs
    assert m["hop_frequency"] == pytest.approx(F_HOP, rel=1e-9)
    assert m["flight_share"] == 0.0  # the front edge never leaves the ground
    # back edge in stance 1 − τ/T of the time, front edge always
    assert m["duty_factor"] == pytest.approx(1.0 - 0.5 * FLIGHT / PERIOD, abs=TOL_SHARE)
    # stance time: back (T − τ) with τ of it sliding, front T sliding throughout
    slide = (FLIGHT + PERIOD) / (2 * PERIOD - FLIGHT)
    assert m["slide_share"] == pytest.approx(slide, abs=TOL_SHARE)
    assert m["gait"] == "hop_1to1" and m["hop_1to1"] is True


# ------------------------------------------------------------------------------------------------
# gait classification: lifts per rotor turn, hop_1to1 / hop_other / shuffle


def test_one_lift_per_rotor_turn_is_a_1to1_hop() -> None:
    m = compute_metrics(synthetic(params()))
    assert m["lifts_per_turn"] == pytest.approx(1.0, rel=1e-9)  # 20 lifts, 20 turns
    assert m["hop_1to1"] is True and m["gait"] == "hop_1to1"


def test_a_lift_every_other_turn_is_hop_other() -> None:
    m = compute_metrics(synthetic(params(), hop_every=2))
    assert m["lifts_per_turn"] == pytest.approx(0.5, rel=1e-9)
    assert m["hop_frequency"] == pytest.approx(F_HOP / 2, rel=1e-9)
    assert m["hop_1to1"] is False and m["gait"] == "hop_other"


def test_lifts_below_the_minimum_height_are_a_shuffle() -> None:
    m = compute_metrics(synthetic(params(), apex=0.5 * HOP_MIN_HEIGHT))
    assert m["lifts_per_turn"] == pytest.approx(1.0, rel=1e-9)
    assert m["lift_height_median"] == pytest.approx(0.5 * HOP_MIN_HEIGHT, rel=1e-9)
    assert m["hop_1to1"] is False and m["gait"] == "shuffle"


def _gait(lifts: int, turns: float, apex: float = 0.01, n: int = 4000) -> dict:
    """gait_metrics of one edge with ``lifts`` equal arcs of apex ``apex`` and a rotor that
    turns ``turns`` times (the other edge stays on the ground)."""
    i = np.arange(n)
    period_n = n // lifts
    k = i % period_n
    air = (k > 0) & (k < period_n // 2)
    s = k / (period_n // 2)
    z = np.where(air, 4.0 * apex * s * (1 - s), 0.0)
    state = np.stack([np.where(air, 0, 1), np.ones(n, int)], axis=1)
    z_pts = np.stack([z, np.zeros(n)], axis=1)
    angle = np.linspace(0.0, -2.0 * math.pi * turns, n)  # clockwise: |Δ| counts
    return gait_metrics(state, z_pts, angle)


@pytest.mark.parametrize("lifts,turns,gait", [
    (20, 20.0, "hop_1to1"),
    (20, 20.0 / (1.0 + 0.5 * HOP_1TO1_TOLERANCE), "hop_1to1"),  # within the tolerance
    (20, 20.0 / (1.0 + 2.0 * HOP_1TO1_TOLERANCE), "hop_other"),  # outside it
    (10, 20.0, "hop_other"),
])
def test_gait_metrics_lifts_per_turn(lifts: int, turns: float, gait: str) -> None:
    g = _gait(lifts, turns)
    assert g["lifts_per_turn"] == pytest.approx(lifts / turns, rel=1e-9)
    assert g["lift_height_median"] == pytest.approx(0.01, rel=1e-3)  # sampled parabola apex
    assert g["lifting_point"] == 0 and g["gait"] == gait
    assert g["hop_1to1"] is (gait == "hop_1to1")
    assert g["flight_share"] == 0.0 and g["slide_share"] == 0.0


def test_gait_metrics_without_lifts_and_without_samples() -> None:
    n = 100
    g = gait_metrics(np.full((n, 2), 2), np.zeros((n, 2)), np.linspace(0, 10, n))
    assert g["gait"] == "shuffle" and g["lift_height_median"] == 0.0
    assert g["lifts_per_turn"] == 0.0 and g["slide_share"] == 1.0
    g = gait_metrics(np.zeros((1, 2)), np.zeros((1, 2)), np.zeros(1))
    assert g["gait"] == "undefined" and math.isnan(g["lifts_per_turn"])


# ------------------------------------------------------------------------------------------------
# rotor: speed error, motor power, cost of transport


def test_rotor_speed_error_motor_power_and_cost_of_transport() -> None:
    p = params()
    m = compute_metrics(synthetic(p))
    omega_c = p.design.omega
    # ω_rel − ω_cmd = ∓δ + A·sin: RMS sqrt(δ² + A²/2), largest |.| = δ + A
    assert m["omega_error_rms"] == pytest.approx(math.sqrt(DELTA**2 + AMP**2 / 2), rel=1e-3)
    assert m["omega_error_max"] == pytest.approx(DELTA + AMP, rel=1e-9)
    # mean of k·(ω_c − ω)·ω over whole periods, ω = ω_c − δ + A·sin (same with the sense −1)
    power = K_CTRL * (DELTA * (omega_c - DELTA) - AMP**2 / 2)
    assert power > 0
    assert m["motor_power_mean"] == pytest.approx(power, rel=1e-3)
    # CoT = energy / (m·g·distance) = P·8 s / (m·g·v·8 s)
    assert m["total_mass"] == MASS
    assert m["cost_of_transport"] == pytest.approx(power / (MASS * G * V_X), rel=1e-3)


def test_cost_of_transport_without_distance_is_infinite() -> None:
    res = synthetic(params())
    res.trajectory.q[:, 0] = 0.0  # no drift
    m = compute_metrics(res)
    assert m["distance"] == 0.0 and m["speed"] == 0.0
    assert m["cost_of_transport"] == math.inf


def test_cost_of_transport_counts_backward_distance() -> None:
    res = synthetic(params())
    res.trajectory.q[:, 0] *= -1.0  # the same drift backwards
    m = compute_metrics(res)
    assert m["speed"] == pytest.approx(-V_X, rel=1e-9)
    power = K_CTRL * (DELTA * (params().design.omega - DELTA) - AMP**2 / 2)
    assert m["cost_of_transport"] == pytest.approx(power / (MASS * G * V_X), rel=1e-3)


# ------------------------------------------------------------------------------------------------
# bending stress and success


def _sigma(p: HopperParams, k: float, dev: float) -> float:
    """σ = k·|Δβ| / W, W = w·t²/6 (a chain joint's spring moment over the section modulus)."""
    return k * abs(dev) / (p.design.width * p.design.thickness**2 / 6.0)


def test_stress_of_the_head_joint_and_yield() -> None:
    p = params()
    k, dev = 2.0, 0.01
    m = compute_metrics(synthetic(p, joint_dev=dev))
    assert m["max_bending_stress"] == pytest.approx(_sigma(p, k, dev), rel=1e-9)
    assert m["stress_ratio"] == pytest.approx(_sigma(p, k, dev) / p.design.sigma_y, rel=1e-9)
    assert m["t_max_stress"] == pytest.approx(5.0, abs=1e-12)
    assert m["max_stress_position"] == 1.0  # the head joint: the end of the elastic beam
    assert m["yielded"] is False and m["success"] is True
    dev_yield = 1.5 * p.design.sigma_y / _sigma(p, k, 1.0)  # 1.5 x the yield strength
    m = compute_metrics(synthetic(p, joint_dev=dev_yield))
    assert m["stress_ratio"] == pytest.approx(1.5, rel=1e-9)
    assert m["yielded"] is True and m["success"] is False


def test_stress_metrics_are_the_windows_and_the_start_has_its_own() -> None:
    """A start-up peak (t = 0.5 s, before the 8 s window opens at 2 s) three times the steady one
    (t = 5 s) is the run's peak, not the window's: the window's stress decides the yield."""
    p = params()
    k, dev = 2.0, 0.01
    res = synthetic(p, joint_dev=dev)
    tr = res.trajectory
    dev_start = 1.5 * p.design.sigma_y / _sigma(p, k, 1.0)  # the start bends it past yield
    tr.q[:, 4] += dev_start * np.exp(-((tr.t - 0.5) / 0.05) ** 2)
    m = compute_metrics(res)
    assert m["max_bending_stress"] == pytest.approx(_sigma(p, k, dev), rel=1e-9)
    assert m["t_max_stress"] == pytest.approx(5.0, abs=1e-12)
    assert m["max_bending_stress_run"] == pytest.approx(_sigma(p, k, dev_start), rel=1e-6)
    assert m["t_max_stress_run"] == pytest.approx(0.5, abs=1e-12)
    assert m["yielded"] is False and m["success"] is True
    assert m["stress_ratio"] == pytest.approx(_sigma(p, k, dev) / p.design.sigma_y, rel=1e-9)


# ------------------------------------------------------------------------------------------------
# lateral motion (the spatial robot's kinematics keys foot_y, foot_yaw, foot_roll)


class LateralStub(StubRobot):
    """The stub robot plus the spatial robot's lateral keys, given as arrays over the samples."""

    def __init__(self, p: HopperParams, lateral: dict[str, np.ndarray]):
        super().__init__(p)
        self.lateral = lateral

    def kinematics(self, q: np.ndarray, qt: np.ndarray) -> dict[str, np.ndarray]:
        kin = super().kinematics(q, qt)
        n = len(q)
        kin.update({k: v[:n] for k, v in self.lateral.items()})
        return kin


def _circle(radius: float, speed: float = V_X, roll: np.ndarray | None = None) -> Result:
    """The foot's middle on a circle of ``radius`` [m] turning left at ``speed`` [m/s]
    (heading ψ = v·t/R, x = R·sin ψ, y = R·(1 − cos ψ)), the rotor turning once per 0.4 s,
    the foot rolled by ``roll`` [rad] (0 by default)."""
    res = synthetic(params())
    t = res.trajectory.t
    psi = speed * t / radius
    q = res.trajectory.q
    q[:, 0] = radius * np.sin(psi)
    y = radius * (1.0 - np.cos(psi))
    roll = np.zeros_like(t) if roll is None else roll
    res.robot = LateralStub(res.params, {"foot_y": y, "foot_yaw": psi, "foot_roll": roll})
    return res


def test_planar_robot_has_no_lateral_motion() -> None:
    """Kinematics without lateral keys (every planar robot): exactly 0, False; the path along
    x is the forward distance."""
    m = compute_metrics(synthetic(params()))
    assert m["lateral_drift"] == 0.0 and m["heading_change"] == 0.0 and m["max_roll"] == 0.0
    assert m["heading_per_metre"] == 0.0 and m["fell_sideways"] is False
    assert m["path_speed"] == pytest.approx(V_X, rel=1e-9)


def test_a_circle_gives_its_curvature_and_its_path_speed() -> None:
    """R = 1.8 m at 0.1 m/s over the 8 s window [2, 10] s: heading change v·8/R, curvature 1/R
    and the speed along the path v (chords once per rotor turn: 1 − θ²/24 ≈ 1 − 2e-5 of the
    arc), the lateral drift R·(cos ψ(2) − cos ψ(10)); the x chord is shorter than the path."""
    radius = 1.8
    m = compute_metrics(_circle(radius))
    psi0, psi1 = V_X * 2.0 / radius, V_X * 10.0 / radius
    assert m["heading_change"] == pytest.approx(V_X * 8.0 / radius, rel=1e-12)
    assert m["heading_per_metre"] == pytest.approx(1.0 / radius, rel=1e-4)
    assert m["path_speed"] == pytest.approx(V_X, rel=1e-4)
    assert m["lateral_drift"] == pytest.approx(radius * (math.cos(psi0) - math.cos(psi1)),
                                               rel=1e-12)
    assert m["speed"] == pytest.approx(radius * (math.sin(psi1) - math.sin(psi0)) / 8.0,
                                       rel=1e-9)
    assert m["speed"] < 0.99 * m["path_speed"]
    assert m["success"] is True and m["fell_sideways"] is False


@pytest.mark.parametrize("final,tipped", [(1.5, False), (1.6, True), (-1.6, True)])
def test_standing_on_the_foot_edge_is_falling_sideways(final: float, tipped: bool) -> None:
    """The roll grows linearly to ``final``: fell_sideways once |roll| reached π/2 (the foot on
    its long edge), no success then; max_roll is the largest |roll|."""
    t = np.arange(10001) / 1000.0
    m = compute_metrics(_circle(1e3, roll=final * t / 10.0))
    assert m["max_roll"] == pytest.approx(abs(final), rel=1e-12)
    assert m["fell_sideways"] is tipped and m["success"] is (not tipped)
