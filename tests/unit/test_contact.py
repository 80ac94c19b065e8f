"""The report's ground-contact law (section 2.1.5) on a single point mass, and its state machine.

The point-mass runs integrate m·a = F_contact + F_applied − m·g with a fixed-step symplectic Euler
scheme written in tests/support/helpers.py: ``contact.force`` is evaluated during each step with the
frozen state, ``contact.update_state`` once at each step end. Expected values are closed forms.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from support import helpers as h

from cbh_exu import contact as cl
from cbh_exu.params import Contact

P = Contact()  # Table 2.5: μ_slide 0.4, μ_stick 0.5, k_z 140, d_z 15, k_xy 20, d_xy 8, 1e-4 m
M = 0.25  # point mass [kg]
G = 9.81
Z_STATIC = -M * G / P.k_z  # static sink of a point resting on one corner
STICK = cl.ContactState(stance=True, sliding=False, anchor_x=0.0)
DT = 1e-3


# ------------------------------------------------------------------ point mass: sticking
@pytest.mark.parametrize("fraction", [0.3, 0.8])
def test_sticking_below_the_limit_settles_at_the_static_stretch(fraction: float) -> None:
    f_limit = P.mu_stick * M * G
    f_a = fraction * f_limit
    run = h.integrate_point(P, m=M, z0=Z_STATIC, state=STICK, f_applied=(f_a, 0.0), dt=DT,
                            t_end=20.0)
    # never slides, never lifts, the anchor never moves
    assert all(s.stance and not s.sliding for s in run.states)
    assert all(s.anchor_x == 0.0 for s in run.states)
    # the normal force carries the weight exactly (the point starts at the static sink)
    np.testing.assert_allclose(run.fz, M * G, rtol=1e-12)
    # the transient tangential force (spring + damper) stays below μ_stick·F_z
    assert np.max(np.abs(run.fx)) < f_limit
    # settles exactly at F_t/k_xy from the anchor: no creep beyond the spring's stretch
    assert run.x[-1] == pytest.approx(f_a / P.k_xy, abs=1e-12)
    i10 = int(round(10.0 / DT))
    assert abs(run.x[-1] - run.x[i10]) < 1e-9  # no drift between t = 10 s and 20 s
    assert run.fx[-1] == pytest.approx(-f_a, abs=1e-11)


def test_damper_overshoot_above_the_limit_starts_a_slide() -> None:
    # a force 5 % below μ_stick·F_z: the overdamped spring-damper's transient |F_t| = F_a − m·ẍ
    # overshoots the limit, and the report's switch uses the full spring + damper force
    f_a = 0.95 * P.mu_stick * M * G
    run = h.integrate_point(P, m=M, z0=Z_STATIC, state=STICK, f_applied=(f_a, 0.0), dt=DT,
                            t_end=1.0)
    k = next(i for i, s in enumerate(run.states) if s.sliding)
    ft = -P.k_xy * run.x[k] - P.d_xy * run.vx[k]
    assert abs(ft) > P.mu_stick * M * G  # the step end that switched really exceeded it
    assert abs(ft) < f_a * 1.06
    assert all(not s.sliding for s in run.states[:k])


# ------------------------------------------------------------------ point mass: sliding
def test_sliding_above_the_limit_accelerates_with_coulomb_friction() -> None:
    f_a = 1.5 * P.mu_stick * M * G
    run = h.integrate_point(P, m=M, z0=Z_STATIC, state=STICK, f_applied=(f_a, 0.0), dt=DT,
                            t_end=2.0)
    sliding = np.array([s.sliding for s in run.state_before])
    assert sliding.mean() > 0.95
    # while sliding: |F_t| = μ_slide·F_z, opposing the motion, and F_z = m·g
    np.testing.assert_allclose(run.fx[sliding], -P.mu_slide * run.fz[sliding], rtol=1e-12)
    np.testing.assert_allclose(run.fz[sliding], M * G, rtol=1e-12)
    # the acceleration is the closed form a = (F_applied − μ_slide·m·g)/m
    a = np.diff(run.vx) / DT
    a_ref = (f_a - P.mu_slide * M * G) / M
    np.testing.assert_allclose(a[sliding], a_ref, rtol=1e-9)
    # once faster than μ_slide·F_z/d_xy it never sticks again: v grows linearly to the end
    v_release = P.mu_slide * M * G / P.d_xy
    last_stick = int(np.flatnonzero(~sliding).max())
    assert run.vx[last_stick + 1] < 1.5 * v_release
    assert run.vx[-1] == pytest.approx(run.vx[last_stick + 1] + a_ref * (run.t[-1]
                                       - run.t[last_stick + 1]), rel=1e-9)


def test_sliding_point_decelerates_then_sticks_and_reanchors() -> None:
    v0 = 1.0
    slide = cl.ContactState(stance=True, sliding=True, anchor_x=0.0, slide_dir=1.0)
    run = h.integrate_point(P, m=M, z0=Z_STATIC, vx0=v0, state=slide, dt=DT, t_end=8.0)
    sliding = np.array([s.sliding for s in run.state_before])
    k = int(np.argmin(sliding))  # first step in stick = the step end where it re-stuck
    assert sliding[:k].all() and not sliding[k:].any()  # one slide phase, then stick for good
    # deceleration μ_slide·g while sliding
    np.testing.assert_allclose(np.diff(run.vx)[:k] / DT, -P.mu_slide * G, rtol=1e-9)
    # it sticks at the first step end where μ_slide·F_z > d_xy·|v|
    v_release = P.mu_slide * M * G / P.d_xy
    assert run.vx[k] < v_release <= run.vx[k - 1]
    # re-anchored exactly where the point was at that step end
    assert run.states[k].anchor_x == run.x[k]
    # slid distance: (v0² − v_stick²)/(2·μ_slide·g), to the scheme's O(v·dt)
    assert run.x[k] == pytest.approx((v0**2 - run.vx[k] ** 2) / (2 * P.mu_slide * G),
                                     abs=v0 * DT)
    # after sticking, with no applied force, the spring-damper pulls it back onto the anchor
    assert run.x[-1] == pytest.approx(run.x[k], abs=1e-6)


# ------------------------------------------------------------------ stickiness hysteresis
def test_hysteresis_in_stance_vs_in_air() -> None:
    z = 0.5 * P.stickyness  # lifted a little: 0 < z < stickynessVal
    from_stance = cl.ContactState(True, False, anchor_x=-0.01)
    from_air = cl.ContactState(False, False, anchor_x=-0.01)
    assert cl.in_stance(z, from_stance, P)
    assert not cl.in_stance(z, from_air, P)
    assert cl.update_state(0.0, z, 0.0, 0.0, from_stance, P).stance
    assert not cl.update_state(0.0, z, 0.0, 0.0, from_air, P).stance
    # in stance the stick spring still pulls (F_x = −k_xy·(x − anchor)), in the air nothing acts
    fx, fz = cl.force(0.0, z, 0.0, 0.0, from_stance, P)
    assert fx == pytest.approx(-P.k_xy * 0.01, rel=1e-14) and fz == 0.0
    assert cl.force(0.0, z, 0.0, -0.01, from_air, P) == (0.0, 0.0)
    # and in stance above ground the damper alone may push: F_z = −k_z·z − d_z·v_z > 0
    _, fz = cl.force(0.0, z, 0.0, -0.01, from_stance, P)
    assert fz == pytest.approx(-P.k_z * z + P.d_z * 0.01, rel=1e-14)
    # z < 0 is always stance, whatever the old state; z >= stickynessVal always air
    for s in (from_stance, from_air):
        assert cl.in_stance(-1e-12, s, P)
        assert not cl.in_stance(P.stickyness, s, P)
        assert not cl.in_stance(1.0, s, P)
    assert not cl.in_stance(0.0, from_air, P)  # z = 0 from the air: not yet touching


def test_lift_off_happens_at_stickyness_touchdown_at_zero() -> None:
    # prescribed vertical motion through the ground: up at 1 mm/s, then down again
    dz = 1e-6
    state = cl.ContactState(True, False, 0.0)
    z, lift_z = -5e-5, None
    while lift_z is None:
        z += dz
        state = cl.update_state(0.0, z, 0.0, 1e-3, state, P)
        if not state.stance:
            lift_z = z
    assert lift_z == pytest.approx(P.stickyness, abs=1.01 * dz)  # not at z = 0
    touch_z = None
    while touch_z is None:
        z -= dz
        state = cl.update_state(0.0, z, 0.0, -1e-3, state, P)
        if state.stance:
            touch_z = z
    assert -1.01 * dz < touch_z < 0.0  # not at z = stickynessVal


def test_point_mass_bounce_obeys_the_hysteresis() -> None:
    # dropped from 2 cm: lands, and the report's law keeps it in stance until z >= stickynessVal
    run = h.integrate_point(P, m=M, z0=0.02, dt=1e-4, t_end=1.0)
    stance = np.array([s.stance for s in run.states])
    z = run.z
    # every air -> stance switch happens at z < 0, every stance -> air switch at z >= stickiness
    up = np.flatnonzero(stance[:-1] & ~stance[1:]) + 1
    down = np.flatnonzero(~stance[:-1] & stance[1:]) + 1
    assert down.size >= 1
    assert np.all(z[down] < 0.0)
    assert np.all(z[up] >= P.stickyness)
    # stance samples above ground exist only below stickynessVal
    assert np.all(z[stance] < P.stickyness)
    # and it ends resting at the static sink
    assert z[-1] == pytest.approx(Z_STATIC, rel=1e-3)


# ------------------------------------------------------------------ normal force
def test_normal_force_only_pushes() -> None:
    zs = np.linspace(-0.02, 0.02, 41)
    vzs = np.linspace(-2.0, 2.0, 41)
    for z in zs:
        for vz in vzs:
            fz = cl.normal_force(z, vz, P)
            assert fz >= 0.0
            assert fz == pytest.approx(max(0.0, -P.k_z * z - P.d_z * vz), abs=1e-15)
    # a penetrated point leaving fast is not pulled back: -k·z − d·vz < 0 -> 0
    assert cl.normal_force(-0.01, 1.0, P) == 0.0
    assert cl.force(0.0, -0.01, 0.0, 1.0, STICK, P)[1] == 0.0
    assert cl.normal_force(-0.01, 0.0, P) == pytest.approx(1.4, rel=1e-14)


def test_force_in_each_mode() -> None:
    z, vz = -0.01, 0.0
    fz = P.k_z * 0.01
    stick = cl.ContactState(True, False, anchor_x=0.1)
    assert cl.force(0.12, z, 0.05, vz, stick, P) == pytest.approx(
        (-P.k_xy * 0.02 - P.d_xy * 0.05, fz), rel=1e-14)
    for d in (1.0, -1.0):
        slide = cl.ContactState(True, True, anchor_x=0.1, slide_dir=d)
        # Coulomb against the frozen sliding direction, independent of the spring's stretch
        assert cl.force(5.0, z, 3.0 * d, vz, slide, P) == pytest.approx(
            (-P.mu_slide * fz * d, fz), rel=1e-14)
    assert cl.force(0.12, 0.01, 0.05, vz, cl.ContactState(), P) == (0.0, 0.0)


def test_limits_helpers() -> None:
    assert cl.stick_force_limit(2.0, P) == pytest.approx(1.0)
    assert cl.slide_release_speed(2.0, P) == pytest.approx(0.4 * 2.0 / 8.0)
    assert math.isinf(cl.slide_release_speed(2.0, Contact(d_xy=0.0)))


# ------------------------------------------------------------------ update_state transitions
Z_IN = -0.01  # penetrated by 1 cm: F_z = 1.4 N per corner at v_z = 0
FZ_IN = P.k_z * 0.01


def test_air_to_air_anchor_follows_the_point() -> None:
    s = cl.update_state(0.3, 0.05, 1.0, 0.5, cl.ContactState(False, False, 0.0), P)
    assert s == cl.ContactState(False, False, anchor_x=0.3)
    assert s.code == 0


def test_air_to_stance_touchdown_sticks_at_the_last_airborne_anchor() -> None:
    air = cl.ContactState(False, False, anchor_x=0.2)
    # small stretch: |k·dx + d·v| = 20·0.001 + 8·0.01 = 0.1 N < μ_stick·1.4 N = 0.7 N
    s = cl.update_state(0.201, Z_IN, 0.01, -0.1, air, P)
    assert s.stance and not s.sliding and s.anchor_x == 0.2 and s.code == 1


def test_air_to_stance_fast_touchdown_slides_at_once() -> None:
    air = cl.ContactState(False, False, anchor_x=0.2)
    s = cl.update_state(0.201, Z_IN, -1.0, 0.0, air, P)  # d_xy·|v| = 8 N > 0.7 N
    assert s.stance and s.sliding and s.slide_dir == -1.0 and s.anchor_x == 0.2
    assert s.code == 2


def test_stick_to_stick_keeps_the_anchor() -> None:
    s = cl.update_state(0.02, Z_IN, 0.0, 0.0, STICK, P)  # 0.4 N < 0.7 N
    assert s == cl.ContactState(True, False, anchor_x=0.0)


def test_stick_to_slide_at_mu_stick() -> None:
    # exactly at the limit it still sticks (strict >), just above it slides
    dx_limit = P.mu_stick * FZ_IN / P.k_xy
    at = cl.update_state(dx_limit, Z_IN, 0.0, 0.0, STICK, P)
    assert not at.sliding
    above = cl.update_state(dx_limit * (1 + 1e-9), Z_IN, 0.003, 0.0, STICK, P)
    # spring force −20·0.035 − 8·0.003 = −0.724 N exceeds 0.7 N
    assert above.sliding and above.slide_dir == 1.0 and above.anchor_x == 0.0
    # the damper counts too: no stretch, but |d_xy·v| = 0.8 N > 0.7 N
    s = cl.update_state(0.0, Z_IN, -0.1, 0.0, STICK, P)
    assert s.sliding and s.slide_dir == -1.0


def test_slide_to_slide_while_fast_updates_the_direction() -> None:
    slide = cl.ContactState(True, True, anchor_x=0.0, slide_dir=1.0)
    v_release = P.mu_slide * FZ_IN / P.d_xy  # 0.07 m/s
    s = cl.update_state(0.5, Z_IN, 2 * v_release, 0.0, slide, P)
    assert s == cl.ContactState(True, True, anchor_x=0.0, slide_dir=1.0)
    s = cl.update_state(0.5, Z_IN, -2 * v_release, 0.0, slide, P)
    assert s.sliding and s.slide_dir == -1.0
    # exactly at the release speed it keeps sliding (strict >)
    assert cl.update_state(0.5, Z_IN, v_release, 0.0, slide, P).sliding


def test_slide_to_stick_reanchors_at_the_current_position() -> None:
    slide = cl.ContactState(True, True, anchor_x=0.0, slide_dir=1.0)
    v_release = P.mu_slide * FZ_IN / P.d_xy
    s = cl.update_state(0.5, Z_IN, 0.5 * v_release, 0.0, slide, P)
    assert s == cl.ContactState(True, False, anchor_x=0.5)
    assert s.code == 1


def test_stance_to_air_resets_stick_slide() -> None:
    slide = cl.ContactState(True, True, anchor_x=0.0, slide_dir=1.0)
    s = cl.update_state(0.4, 2 * P.stickyness, 1.0, 1.0, slide, P)
    assert s == cl.ContactState(False, False, anchor_x=0.4)
    s = cl.update_state(0.4, P.stickyness, 0.0, 0.0, STICK, P)  # z = stickynessVal: air
    assert not s.stance


def test_stance_within_stickyness_without_normal_force() -> None:
    # lifted inside the stickiness band F_z = 0: a sticking point with any tangential force
    # slides (|F_t| > μ_stick·0), and a sliding point cannot re-stick (μ_slide·0 > d·|v| fails)
    z = 0.5 * P.stickyness
    s = cl.update_state(0.001, z, 0.0, 0.0, STICK, P)
    assert s.stance and s.sliding
    s2 = cl.update_state(0.001, z, 0.01, 0.0, s, P)
    assert s2.stance and s2.sliding
    assert cl.force(0.001, z, 0.01, 0.0, s2, P) == (0.0, 0.0)
