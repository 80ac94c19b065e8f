"""The contact law in the ground plane (the spatial robot's, section 2.1.5) on a point mass.

A point mass on one corner, integrated with the fixed-step symplectic Euler scheme of
tests/support/helpers.py (``integrate_point``) written here in 3-D: ``contact.force_3d`` during each
step with the frozen state, ``contact.update_state_3d`` once at each step end. A slope is gravity
tilted against the ground's normal. Expected values are closed forms; the reduction to the planar
law is checked against ``contact.force``/``update_state`` themselves, bit for bit.
"""

from __future__ import annotations

import math
import random
from dataclasses import dataclass

import numpy as np
import pytest

from cbh_exu import contact as cl
from cbh_exu.params import Contact

P = Contact()  # Table 2.5
M = 0.25  # [kg]
G = 9.81
DT = 1e-3


@dataclass
class Run3D:
    t: np.ndarray
    r: np.ndarray  # (n+1, 3) x, y, z [m]
    v: np.ndarray  # (n+1, 3) [m/s]
    f: np.ndarray  # (n, 3) contact force of each step [N]
    before: list  # the frozen state each step was solved with
    states: list  # states at the step ends (states[0]: the initial one)


def integrate_point_3d(*, r0, v0=(0.0, 0.0, 0.0), state: cl.SpatialContactState,
                       gravity=(0.0, 0.0, -G), dt: float = DT, t_end: float = 1.0) -> Run3D:
    """Symplectic Euler: F = force_3d(r_n, v_n, s); v_{n+1} = v_n + dt·(F/m + g);
    r_{n+1} = r_n + dt·v_{n+1}; s = update_state_3d(r_{n+1}, v_{n+1}, s)."""
    n = int(round(t_end / dt))
    r, v = np.zeros((n + 1, 3)), np.zeros((n + 1, 3))
    f = np.zeros((n, 3))
    r[0], v[0] = r0, v0
    g = np.asarray(gravity, float)
    before, states = [], [state]
    for k in range(n):
        fk = cl.force_3d(*r[k], *v[k], state, P)
        f[k] = fk
        before.append(state)
        v[k + 1] = v[k] + dt * (np.asarray(fk) / M + g)
        r[k + 1] = r[k] + dt * v[k + 1]
        state = cl.update_state_3d(*r[k + 1], *v[k + 1], state, P)
        states.append(state)
    return Run3D(np.arange(n + 1) * dt, r, v, f, before, states)


def slope_gravity(alpha: float, phi: float) -> tuple[np.ndarray, np.ndarray]:
    """Gravity on a ground tilted by ``alpha`` [rad] whose downhill direction in the ground plane
    is at ``phi`` [rad] from x: (g vector in the ground's frame, downhill unit vector)."""
    down = np.array([math.cos(phi), math.sin(phi)])
    return np.array([G * math.sin(alpha) * down[0], G * math.sin(alpha) * down[1],
                     -G * math.cos(alpha)]), down


# ------------------------------------------------------------------ reduces to the planar law
def test_in_the_plane_it_is_the_planar_law_bit_for_bit() -> None:
    """y = v_y = 0 and the anchor's y on the point: every force and every state decision of the
    spatial law is the planar law's (the planar robot's equivalence rests on this)."""
    rng = random.Random(20)
    for _ in range(4000):
        x, z = rng.uniform(-0.01, 0.01), rng.uniform(-0.01, 2e-4)
        vx, vz = rng.choice([0.0, rng.uniform(-0.3, 0.3)]), rng.uniform(-0.3, 0.3)
        stance, sliding = rng.random() < 0.7, rng.random() < 0.5
        ax = rng.uniform(-0.01, 0.01)
        d = rng.choice([-1.0, 0.0, 1.0])
        s2 = cl.ContactState(stance, sliding and stance, ax, d if sliding and stance else 0.0)
        s3 = cl.SpatialContactState(stance, sliding and stance, ax, 0.0,
                                    (d, 0.0) if sliding and stance else (0.0, 0.0))
        fx, fz = cl.force(x, z, vx, vz, s2, P)
        f3 = cl.force_3d(x, 0.0, z, vx, 0.0, vz, s3, P)
        assert (f3[0], f3[2]) == (fx, fz) and f3[1] == 0.0
        n2 = cl.update_state(x, z, vx, vz, s2, P)
        n3 = cl.update_state_3d(x, 0.0, z, vx, 0.0, vz, s3, P)
        assert (n3.stance, n3.sliding, n3.anchor_x, n3.anchor_y) == (
            n2.stance, n2.sliding, n2.anchor_x, 0.0)
        assert n3.slide_dir == (n2.slide_dir, 0.0) or (n2.slide_dir == 0.0
                                                         and n3.slide_dir == (0.0, 0.0))
        assert n3.code == n2.code


def test_the_law_is_isotropic_in_the_ground_plane() -> None:
    """A rotation of the ground plane rotates forces and anchors alike (no preferred direction:
    the report's magnitude/angle form)."""
    rng = random.Random(3)
    for _ in range(500):
        th = rng.uniform(-math.pi, math.pi)
        c, s = math.cos(th), math.sin(th)
        x, y, z = rng.uniform(-0.01, 0.01), rng.uniform(-0.01, 0.01), rng.uniform(-0.005, 0.0)
        vx, vy, vz = (rng.uniform(-0.2, 0.2) for _ in range(3))
        ax, ay = rng.uniform(-0.01, 0.01), rng.uniform(-0.01, 0.01)
        for sliding in (False, True):
            u = (vx / math.hypot(vx, vy), vy / math.hypot(vx, vy)) if sliding else (0.0, 0.0)
            st = cl.SpatialContactState(True, sliding, ax, ay, u)
            rot = cl.SpatialContactState(True, sliding, c * ax - s * ay, s * ax + c * ay,
                                         (c * u[0] - s * u[1], s * u[0] + c * u[1]))
            f = cl.force_3d(x, y, z, vx, vy, vz, st, P)
            fr = cl.force_3d(c * x - s * y, s * x + c * y, z, c * vx - s * vy, s * vx + c * vy,
                             vz, rot, P)
            assert fr == pytest.approx((c * f[0] - s * f[1], s * f[0] + c * f[1], f[2]),
                                       abs=1e-12)
            n, nr = (cl.update_state_3d(x, y, z, vx, vy, vz, st, P),
                     cl.update_state_3d(c * x - s * y, s * x + c * y, z, c * vx - s * vy,
                                        s * vx + c * vy, vz, rot, P))
            assert (n.stance, n.sliding) == (nr.stance, nr.sliding)


# ------------------------------------------------------------------ point mass on a slope
@pytest.mark.parametrize("fraction", [0.3, 0.8])
def test_sticking_on_a_slope_below_mu_settles_at_the_static_stretch(fraction: float) -> None:
    """tan α = fraction·μ_stick, downhill at 0.7 rad from x: the point never slides; it settles
    downhill at m·g·sin α/k_xy from the anchor (both components), the normal force m·g·cos α."""
    alpha = math.atan(fraction * P.mu_stick)
    g, down = slope_gravity(alpha, 0.7)
    z0 = -M * G * math.cos(alpha) / P.k_z
    st = cl.SpatialContactState(True, False, 0.0, 0.0)
    run = integrate_point_3d(r0=(0.0, 0.0, z0), state=st, gravity=g, t_end=20.0)
    assert all(s.stance and not s.sliding for s in run.states)
    assert all((s.anchor_x, s.anchor_y) == (0.0, 0.0) for s in run.states)
    np.testing.assert_allclose(run.f[:, 2], M * G * math.cos(alpha), rtol=1e-12)
    ft = np.hypot(run.f[:, 0], run.f[:, 1])
    assert np.max(ft) < P.mu_stick * M * G * math.cos(alpha)
    stretch = M * G * math.sin(alpha) / P.k_xy
    np.testing.assert_allclose(run.r[-1, :2], stretch * down, atol=1e-12)
    np.testing.assert_allclose(run.v[-1], 0.0, atol=1e-12)


def test_sliding_on_a_slope_above_mu_accelerates_downhill() -> None:
    """tan α = 1.5·μ_stick: the point slides downhill along a straight line with
    a = g·(sin α − μ_slide·cos α), the friction opposite its 2-D velocity."""
    alpha = math.atan(1.5 * P.mu_stick)
    g, down = slope_gravity(alpha, -2.0)
    z0 = -M * G * math.cos(alpha) / P.k_z
    run = integrate_point_3d(r0=(0.0, 0.0, z0), state=cl.SpatialContactState(True, False),
                             gravity=g, t_end=2.0)
    sliding = np.array([s.sliding for s in run.before])
    assert sliding.mean() > 0.95
    # the path is the downhill line through the anchor
    cross = run.r[:, 0] * down[1] - run.r[:, 1] * down[0]
    assert np.max(np.abs(cross)) < 1e-12
    # friction = μ_slide·F_z against the velocity the step started with
    v = run.v[:-1]
    f = run.f
    k = np.flatnonzero(sliding & (np.hypot(v[:, 0], v[:, 1]) > 0))
    unit = v[k, :2] / np.hypot(v[k, 0], v[k, 1])[:, None]
    np.testing.assert_allclose(f[k, :2], -P.mu_slide * f[k, 2:3] * unit, rtol=1e-9,
                               atol=1e-15)
    a = np.diff(run.v[:, :2], axis=0)[k] / DT
    a_ref = G * (math.sin(alpha) - P.mu_slide * math.cos(alpha))
    np.testing.assert_allclose(a, np.broadcast_to(a_ref * down, a.shape), rtol=1e-9)


def test_sliding_point_decelerates_along_its_2d_velocity_then_sticks_and_reanchors() -> None:
    """Flat ground, thrown sideways-forward at (0.6, −0.8) m/s: Coulomb friction μ_slide·m·g
    opposite the 2-D velocity stops it on the line of its initial velocity, at the closed-form
    deceleration; once μ_slide·F_z > d_xy·|v| it sticks, anchored where it is."""
    z0 = -M * G / P.k_z
    v0 = np.array([0.6, -0.8, 0.0])
    st = cl.SpatialContactState(True, True, 0.0, 0.0, (0.6, -0.8))
    run = integrate_point_3d(r0=(0.0, 0.0, z0), v0=v0, state=st, t_end=1.0)
    sliding = np.array([s.sliding for s in run.before])
    k_stick = int(np.flatnonzero(~sliding)[0])
    # decelerates along the initial direction with μ_slide·g
    cross = run.r[:k_stick + 1, 0] * v0[1] - run.r[:k_stick + 1, 1] * v0[0]
    assert np.max(np.abs(cross)) < 1e-12
    speed = np.hypot(run.v[:k_stick, 0], run.v[:k_stick, 1])
    np.testing.assert_allclose(speed, 1.0 - P.mu_slide * G * run.t[:k_stick], rtol=1e-9)
    # it sticks at the first step end below the release speed, re-anchored at that point
    v_release = P.mu_slide * M * G / P.d_xy
    assert speed[-1] < v_release + P.mu_slide * G * DT
    s = run.states[k_stick]
    assert (s.anchor_x, s.anchor_y) == (run.r[k_stick, 0], run.r[k_stick, 1])
    assert all(not x.sliding for x in run.states[k_stick:])


def test_slide_direction_follows_the_velocity_vector_and_is_frozen_for_a_step() -> None:
    """A sliding point pushed sideways: each step's friction opposes the velocity of the step's
    start (the direction frozen at the previous step end), not a per-axis sign."""
    z0 = -M * G / P.k_z
    st = cl.SpatialContactState(True, True, 0.0, 0.0, (1.0, 0.0))
    run = integrate_point_3d(r0=(0.0, 0.0, z0), v0=(1.0, 0.0, 0.0), state=st,
                             gravity=(0.0, 3.0, -G), t_end=0.3)
    for k in range(1, len(run.f)):
        s = run.before[k]
        if not s.sliding:
            continue
        v = run.v[k, :2]
        np.testing.assert_allclose(s.slide_dir, v / np.hypot(*v), rtol=1e-12)
        np.testing.assert_allclose(run.f[k, :2], -P.mu_slide * run.f[k, 2] * v / np.hypot(*v),
                                   rtol=1e-9)
    # the path bends toward the push (+y): friction never acts across the velocity
    assert run.r[-1, 1] > 0.05 and run.v[-1, 1] > 0.2
