"""Where a run starts (cbh_exu/simulation/start.py): the static start against an independent
elastica, rest, the spin-up, and the report's start unchanged.

The independent solution: the Table 4.1 beam is a semicircle (depth 0.1516 m = height/2), so its
stress-free curvature is the constant −1/R; the inextensible elastica θ' = κ₀ + M/EI,
M' = −r' × N with the weight beyond each section N(s) (known without the shape) is shot from the
foot's clamp to the head (the last of 16 equal chords: rigid, M_top plus its chord's beam mass, the
rotor held at its angle), and the foot stands on the contact's springs: two edges (two corners
each) with normal springs k_z and stick springs k_xy anchored at their initial x. Three equations
(forces, moment about the foot middle) in the foot's x, z and pitch, with the gravity's direction
seen from the foot, solved by scipy; nothing of cbh_exu but the parameter defaults is used.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.optimize import brentq, fsolve

from cbh_exu.checks import problems, validate
from cbh_exu.params import HopperParams, ParameterError, start_warnings
from cbh_exu.robots.registry import build_robot
from cbh_exu.simulation import Simulation, simulate, start
from cbh_exu.simulation.stepper import Stepper

STATIC = {"kind": "static", "spin_up_time": 0.0}


# ------------------------------------------------------------------------------------------------
# the independent static solution of Table 4.1


def _table41() -> dict[str, float]:
    p = HopperParams()
    d, h, f, c = p.design, p.head, p.foot, p.contact
    assert d.shape == "ellipse" and d.depth == pytest.approx(d.height / 2)  # a semicircle
    radius = d.depth
    rho_a = 2700.0 * d.width * d.thickness  # aluminium, Table 2.3
    arc = math.pi * radius
    m_rot = h.rotor_mass_m + h.link_mass_m
    return {
        "R": radius, "EI": 69e9 * d.width * d.thickness**3 / 12.0, "rhoA": rho_a,
        "Le": 15.0 / 16.0 * arc,  # the elastic arc: 15 of 16 equal chords (arcs on a circle)
        "lh": 2.0 * radius * math.sin(math.pi / 32.0),  # the head chord
        "m_head": h.mass_top_M + rho_a * 2.0 * radius * math.sin(math.pi / 32.0),
        "m_rot": m_rot,
        "c_rot": (h.rotor_mass_m * h.rotor_radius_r + h.link_mass_m * h.rotor_radius_r / 2) / m_rot,
        "rotor_angle": h.initial_angle, "m_foot": f.mass_M, "L_foot": f.length_L,
        "k_z": c.k_z, "k_xy": c.k_xy, "g": p.sim.gravity_g,
    }


def _elastica(c: dict[str, float], gx: float, gz: float) -> tuple[float, np.ndarray, np.ndarray]:
    """Clamped at the foot (origin, tangent −x), gravity (gx, gz) in the foot's frame: the moment
    at the clamp [N m] (of all weights beyond it, about the foot's middle), the head centre [m]
    and the undeformed head centre [m], in the foot's frame."""
    radius, ei, rho_a, le = c["R"], c["EI"], c["rhoA"], c["Le"]
    m_tip = c["m_head"] + c["m_rot"]

    def rhs(s, y):
        th, _, _, _ = y
        m_b = rho_a * (le - s) + m_tip  # mass beyond s
        return [-1.0 / radius + y[1] / ei, -m_b * (math.cos(th) * gz - math.sin(th) * gx),
                math.cos(th), math.sin(th)]

    def shoot(m0: float, full: bool = False):
        y = solve_ivp(rhs, (0.0, le), [math.pi, m0, 0.0, 0.0], rtol=1e-12, atol=1e-14).y[:, -1]
        th, m_end, x, z = y
        ha = th - math.pi / 32.0  # the head chord: half its turning angle behind the tangent
        hc = np.array([x, z]) + 0.5 * c["lh"] * np.array([math.cos(ha), math.sin(ha)])
        rc = hc + c["c_rot"] * np.array([math.cos(ha + c["rotor_angle"]),
                                         math.sin(ha + c["rotor_angle"])])
        m_tip_moment = sum(m * ((r[0] - x) * gz - (r[1] - z) * gx)
                           for m, r in ((c["m_head"], hc), (c["m_rot"], rc)))
        return (m_end - m_tip_moment, hc) if full else m_end - m_tip_moment

    m0 = brentq(shoot, -5.0, 5.0, xtol=1e-15)
    _, hc = shoot(m0, True)
    th0 = math.pi - le / radius
    base0 = np.array([-radius * math.sin(le / radius), radius - radius * math.cos(le / radius)])
    ha0 = th0 - math.pi / 32.0
    hc0 = base0 + 0.5 * c["lh"] * np.array([math.cos(ha0), math.sin(ha0)])
    return m0, hc, hc0


def independent_static(c: dict[str, float]) -> dict[str, np.ndarray]:
    """The robot standing on the contact springs: foot (x, z, pitch) and head centre [m]."""
    g = c["g"]
    mass = c["m_foot"] + c["rhoA"] * c["Le"] + c["m_head"] + c["m_rot"]
    lx = (-0.5 * c["L_foot"], 0.5 * c["L_foot"])

    def equations(u):
        xf, zf, phi = u
        m0, _, _ = _elastica(c, -g * math.sin(phi), -g * math.cos(phi))
        fx, fz, mom = 0.0, -mass * g, m0
        for lj in lx:
            xj, zj = xf + lj * math.cos(phi), zf + lj * math.sin(phi)
            fn = max(0.0, -2.0 * c["k_z"] * zj)  # two corners per edge
            ft = -2.0 * c["k_xy"] * (xj - lj)  # anchored at the initial x
            fx, fz = fx + ft, fz + fn
            mom += lj * math.cos(phi) * fn - lj * math.sin(phi) * ft
        return [fx, fz, mom]

    sink = mass * g / (4.0 * c["k_z"])
    xf, zf, phi = fsolve(equations, [0.0, -sink, 0.0], xtol=1e-14)
    _, hc, hc0 = _elastica(c, -g * math.sin(phi), -g * math.cos(phi))
    rot = np.array([[math.cos(phi), -math.sin(phi)], [math.sin(phi), math.cos(phi)]])
    return {"foot": np.array([xf, zf, phi]), "head": np.array([xf, zf]) + rot @ hc,
            "head_rel": hc - hc0}


@pytest.fixture(scope="module")
def independent():
    return independent_static(_table41())


def test_the_independent_elastica_agrees_with_the_reviewers():
    """Foot clamped, gravity straight down: the head 38.43 mm lower and 46.16 mm forward (the
    reviewer's independent elastica, issue 17)."""
    _, hc, hc0 = _elastica(_table41(), 0.0, -9.81)
    assert (hc - hc0) * 1e3 == pytest.approx([46.16, -38.43], abs=0.01)


def _static_kinematics(p: HopperParams):
    st = start.static_equilibrium(p)
    robot = build_robot(p)
    kin = robot.kinematics(st.q[None], np.zeros((1, len(st.q))))
    return st, kin


@pytest.mark.slow
@pytest.mark.parametrize("n", [32, 64])
def test_static_start_of_ancf_is_the_independent_equilibrium(independent, n):
    p = HopperParams().replace(beam={"kind": "ancf", "n_elements": n}, start=STATIC)
    st, kin = _static_kinematics(p)
    tol = {32: 2e-5, 64: 5e-6}[n]  # [m]
    assert kin["foot"][0, :2] == pytest.approx(independent["foot"][:2], abs=1e-7)
    assert kin["foot"][0, 2] == pytest.approx(independent["foot"][2], abs=1e-6)
    assert kin["head"][0] == pytest.approx(independent["head"], abs=tol)
    # the stress-free shape is 38 mm above it: the head falls by that much at t = 0 otherwise
    assert independent["head"][1] - build_robot(p).kinematics(
        np.zeros((1, len(st.q))), np.zeros((1, len(st.q))))["head"][0, 1] < -0.038
    assert all(s.stance and not s.sliding for s in st.states)


@pytest.mark.slow
@pytest.mark.parametrize("kind,n,formulation,backend,tol_mm", [
    ("rigid_chain", 16, "bodies", "python", 1.0),
    ("rigid_chain", 16, "tree", "symbolic", 1.0),
    ("hencky_chain", 16, "bodies", "python", 0.5),
    ("hencky_chain", 32, "tree", "python", 0.1),
    ("ancf", 16, "bodies", "symbolic", 0.1),
])
def test_every_model_stands_near_the_independent_equilibrium(independent, kind, n, formulation,
                                                             backend, tol_mm):
    """Every beam kind, both chain formulations and the symbolic contact solve the static start;
    the coarse models' heads are within their discretization error (bench/RESULTS.md)."""
    p = HopperParams().replace(beam={"kind": kind, "n_elements": n, "formulation": formulation},
                               contact={"backend": backend}, start=STATIC)
    _, kin = _static_kinematics(p)
    assert kin["foot"][0, 1] == pytest.approx(independent["foot"][1], abs=2e-6)
    assert kin["head"][0] == pytest.approx(independent["head"], abs=tol_mm * 1e-3)


# ------------------------------------------------------------------------------------------------
# at rest


def _hanging_rotor(p: HopperParams) -> HopperParams:
    """``p`` with the rotor's angle set so that its centre of mass hangs below its axis in the
    static equilibrium (no weight moment: nothing moves when the hold is released)."""
    for _ in range(4):
        _, kin = _static_kinematics(p)
        angle = p.head.initial_angle - math.pi / 2 - float(kin["rotor_abs_angle"][0])
        p = p.replace(head={"initial_angle": angle})
    return p


@pytest.mark.slow
@pytest.mark.parametrize("kind,formulation,backend", [
    ("rigid_chain", "bodies", "python"), ("rigid_chain", "tree", "python"),
    ("hencky_chain", "bodies", "symbolic"), ("ancf", "bodies", "python"),
])
def test_static_start_stays_at_rest_with_the_rotor_off(kind, formulation, backend):
    """The rotor command 0 (a spin-up that has not started) and the rotor hanging: every
    coordinate stays at rest (velocities ~0, not the ~0.3 m/s fall of the stress-free shape)."""
    p = HopperParams().replace(beam={"kind": kind, "formulation": formulation},
                               contact={"backend": backend},
                               start={"kind": "static", "spin_up_time": 1e6},
                               sim={"t_end": 0.3})
    p = _hanging_rotor(p)
    res = Simulation(p).run()
    assert res.ok, res.reason
    tr = res.trajectory
    assert np.max(np.abs(tr.qt)) < 1e-4
    assert np.max(np.abs(tr.q - tr.q[0])) < 1e-7
    assert (tr.contact_state == 1).all()  # in stick throughout
    fall = simulate(p.replace(start={"kind": "stress_free"})).trajectory
    assert np.max(np.abs(fall.qt[:, :3])) > 0.05


def test_released_rotor_creeps_as_its_controller_lets_it():
    """With the rotor horizontal (Table 4.1, angle 0) its weight moment m·g·c·cos θ is carried by
    the speed controller once the hold is gone: ω_rel = moment / k_ctrl (a closed form), while the
    foot stays put."""
    p = HopperParams().replace(start={"kind": "static", "spin_up_time": 1e6}, sim={"t_end": 0.1})
    res = Simulation(p).run()
    assert res.ok
    tr = res.trajectory
    kin = res.robot.kinematics(tr.q, tr.qt)
    c = _table41()
    i = slice(20, None)  # after the release transient (~10 steps)
    moment = c["m_rot"] * c["g"] * c["c_rot"] * np.cos(kin["rotor_abs_angle"][i])
    want = -moment / p.head.gain_k_ctrl  # the weight turns it clockwise: negative
    assert kin["rotor_rel_omega"][i] == pytest.approx(want, rel=0.03, abs=2e-3)
    assert np.max(np.abs(tr.qt[:, :3])) < 2e-3
    assert np.max(np.abs(tr.q[:, :2] - tr.q[0, :2])) < 1e-5  # [m]
    assert np.max(np.abs(tr.q[:, 2] - tr.q[0, 2])) < 1e-4  # [rad]: the creeping rotor tilts it


# ------------------------------------------------------------------------------------------------
# the spin-up


def test_smoothstep_is_a_c1_ramp():
    s = start.smoothstep
    assert s(-1.0) == 0.0 and s(0.0) == 0.0 and s(1.0) == 1.0 and s(2.0) == 1.0
    assert s(0.5) == 0.5
    h = 1e-6
    assert (s(h) - s(0.0)) / h == pytest.approx(0.0, abs=1e-5)
    assert (s(1.0) - s(1.0 - h)) / h == pytest.approx(0.0, abs=1e-5)
    u = np.linspace(0.0, 1.0, 101)
    assert np.all(np.diff([s(x) for x in u]) > 0)
    assert start.spin_up_factor(0.3, 0.0) == 1.0 and start.spin_up_factor(0.3, 0.6) == 0.5


def _excess(p: HopperParams) -> float:
    """The largest rotor speed above the command [rad/s] (in the commanded sense) of a run."""
    res = simulate(p)
    assert res.ok, res.reason
    tr = res.trajectory
    w = p.head.direction * res.robot.kinematics(tr.q, tr.qt)["rotor_rel_omega"]
    cmd = np.array([p.design.omega * start.spin_up_factor(t, p.start.spin_up_time)
                    for t in tr.t])
    return float(np.max(w - cmd))


@pytest.mark.parametrize("kind", ["stress_free", "static"])
def test_spin_up_removes_the_first_step_overshoot(kind):
    """The step command overshoots to ~32.9 rad/s in the first step for 19.45 commanded (the
    controller's J/k_ctrl = 0.44 ms is shorter than the 1 ms step); ramped over 0.2 s the rotor
    never runs more than 0.3 rad/s (1.5 %) above its command."""
    p = HopperParams().replace(sim={"t_end": 0.3}, start={"kind": kind, "spin_up_time": 0.0})
    assert _excess(p) > 10.0
    assert _excess(p.replace(start={"spin_up_time": 0.2})) < 0.3


def test_spin_up_reaches_the_command_and_then_leaves_it_alone():
    p = HopperParams().replace(sim={"t_end": 0.2}, start={"spin_up_time": 0.05})
    sim = Simulation(p)
    commands = []
    robot = sim.robot
    original = robot.set_omega_command
    robot.set_omega_command = lambda w: (commands.append(w), original(w))[1]
    sim.spin_up.robot = robot
    assert sim.run().ok
    # steps 1..49 set the commands of steps 2..50 (the first one is set at construction); the
    # remaining 150 steps of the run leave the system item alone
    assert commands[-1] == p.design.omega and 48 <= len(commands) <= 50
    assert all(a < b for a, b in zip(commands, commands[1:], strict=False))
    assert sim.spin_up.done


def test_stepper_commands_are_ramped_during_the_spin_up():
    """The FMU's omega_command during the spin-up is ramped like design.omega (and set as is
    after it)."""
    p = HopperParams().replace(sim={"t_end": 1.0}, start={"spin_up_time": 0.1})
    st = Stepper(p).initialize()
    try:
        st.set_omega_command(10.0)
        st.do_step(0.0, 0.05)
        assert st.sim.spin_up.omega == 10.0 and not st.sim.spin_up.done
        assert abs(st.outputs()["rotor_speed"]) < 10.0 * start.smoothstep(0.5) + 0.5
        st.do_step(0.05, 0.1)
        assert st.sim.spin_up.done
        assert st.outputs()["rotor_speed"] == pytest.approx(10.0, abs=0.5)
    finally:
        st.close()


# ------------------------------------------------------------------------------------------------
# the report's start is today's run


def test_report_start_is_bitwise_the_builders_state(monkeypatch):
    """start=report (stress_free, no spin-up) adds nothing: the run is bitwise the one without
    the start module (its two hooks replaced by the pre-start behaviour)."""
    p = HopperParams().replace(sim={"t_end": 0.3})
    assert p.start == HopperParams().start
    assert p.start.kind == "stress_free" and p.start.spin_up_time == 0.0
    a = simulate(p).trajectory
    monkeypatch.setattr(start, "place", lambda robot, params: None)
    monkeypatch.setattr(start, "spin_up", lambda robot, params: None)
    b = simulate(p).trajectory
    assert np.array_equal(a.t, b.t) and np.array_equal(a.q, b.q) and np.array_equal(a.qt, b.qt)
    assert np.array_equal(a.contact_state, b.contact_state)


def test_static_start_runs_from_its_equilibrium():
    p = HopperParams().replace(sim={"t_end": 0.01}, start=STATIC)
    st = start.static_equilibrium(p)
    sim = Simulation(p)
    q0 = sim.trajectory().q[0]
    assert np.array_equal(q0, st.q)
    assert [pt.state for pt in sim.robot.points] == st.states


# ------------------------------------------------------------------------------------------------
# validation


def test_static_start_with_a_spinning_rotor_is_refused():
    p = HopperParams().replace(start=STATIC, head={"initial_speed": 5.0})
    found = problems(p)
    assert len(found) == 1 and found[0].startswith("head.initial_speed must be 0 with"
                                                   " start.kind=static")
    with pytest.raises(ParameterError, match="start.kind=static"):
        validate(p)


@pytest.mark.parametrize("change,key", [
    ({"kind": "upright"}, "start.kind"), ({"spin_up_time": -1.0}, "start.spin_up_time"),
    ({"spin_up_time": math.inf}, "start.spin_up_time"),
])
def test_bad_start_values_are_refused_by_key(change, key):
    found = problems(HopperParams().replace(start=change))
    assert len(found) == 1 and found[0].startswith(key)


def test_a_spin_up_into_the_window_is_a_warning():
    p = HopperParams()
    assert start_warnings(p.replace(start={"spin_up_time": 2.0})) == []  # the window opens at 2 s
    msg = start_warnings(p.replace(start={"spin_up_time": 2.5}))
    assert len(msg) == 1 and msg[0].startswith("start.spin_up_time (2.5 s) ends after")
    assert problems(p.replace(start={"spin_up_time": 2.5})) == []  # not a refusal


def test_the_stepper_starts_where_simulate_starts():
    """The FMU's path (Stepper -> Simulation) starts from the static equilibrium too, and steps
    as simulate does (to round-off, as with the report's start)."""
    p = HopperParams().replace(sim={"t_end": 0.02}, start={"kind": "static", "spin_up_time": 0.01})
    st = Stepper(p).initialize()
    try:
        q, qt = st.state_vectors()
        assert np.array_equal(q, start.static_equilibrium(p).q) and not qt.any()
        for k in range(4):
            st.do_step(0.005 * k, 0.005)
        q, _ = st.state_vectors()
    finally:
        st.close()
    ref = simulate(p).trajectory.q[-1]
    np.testing.assert_allclose(q, ref, rtol=0, atol=1e-12)


#: a design of the default search box (a trial of tests/test_search.py's kill -9 case) that has
#: no static equilibrium: its load steps approach a limit point; with Exudyn's default smallest
#: step (1e-8) the static solve crept towards it for minutes and the search test timed out
NO_EQUILIBRIUM = {"depth": 0.29338978941790855, "height": 0.15291503507993134,
                  "thickness": 0.0007810399498135404, "width": 0.02740702180278779,
                  "omega": 28.650017074820195, "offset_angle": -0.12092597015989877}


@pytest.mark.slow
def test_a_design_without_an_equilibrium_fails_its_static_start_at_once():
    """In a subprocess with a time limit (the solve is C++: no Python signal stops it), so that a
    regression fails instead of hanging the suite."""
    import json
    import subprocess
    import sys

    code = ("import json, sys\n"
            "from cbh_exu.params import HopperParams\n"
            "from cbh_exu.simulation.start import StaticStartError, static_equilibrium\n"
            "p = HopperParams().replace(design=json.loads(sys.argv[1]), beam={'kind':"
            " 'hencky_chain', 'n_elements': 8}, start={'kind': 'static'})\n"
            "try:\n    static_equilibrium(p)\nexcept StaticStartError as exc:\n"
            "    print(exc)\n")
    out = subprocess.run([sys.executable, "-c", code, json.dumps(NO_EQUILIBRIUM)],
                         capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr[-2000:]
    assert "found no equilibrium of the robot on the ground" in out.stdout
