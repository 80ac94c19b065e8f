"""Speed variants reproduce the reference contact law (cbh_exu.contact) to round-off.

- the inlined Python contact function (robot.py) is bitwise the law of ``contact.force``;
- the symbolic backend (contact_symbolic.py, C++) gives the Python backend's trajectory to
  round-off and the same contact states, for 2 and 4 contact points.

No test here asserts wall time (see bench/bench_speed.py for timings).
"""

from __future__ import annotations

import math
import random

import numpy as np
import pytest

from cbh_exu import contact as cl
from cbh_exu.params import HopperParams
from cbh_exu.robots.chain_tree import Robot
from cbh_exu.simulation import Simulation

# tight Newton tolerances: both backends then solve the same discrete equations to round-off
TIGHT = {"newton_rel_tol": 1e-12, "newton_abs_tol": 1e-12}


def reference_generalized_force(robot: Robot, q, q_t) -> np.ndarray:
    """The contact load written directly with ``contact.force`` (the original hook)."""
    f = np.zeros(robot.n)
    c, s = math.cos(q[2]), math.sin(q[2])
    pc = robot.p.contact
    for pt in robot.points:
        lx = pt.local_x
        fx, fz = cl.force(q[0] + lx * c, q[1] + lx * s, q_t[0] - lx * s * q_t[2],
                          q_t[1] + lx * c * q_t[2], pt.state, pc)
        fx *= pt.corners
        fz *= pt.corners
        f[0] += fx
        f[1] += fz
        f[2] += lx * (c * fz - s * fx)
    return f


@pytest.mark.parametrize("points", [2, 4])
def test_python_contact_function_is_bitwise_the_law(points):
    robot = Robot(HopperParams().replace(contact={"points": points}))
    rng = random.Random(1)
    states = [cl.ContactState(False, False, 0.01), cl.ContactState(True, False, -0.02),
              cl.ContactState(True, True, 0.03, 1.0), cl.ContactState(True, True, 0.0, -1.0),
              cl.ContactState(True, True, 0.0, 0.0)]
    for _ in range(3000):
        for pt in robot.points:
            pt.state = rng.choice(states)
        q = [rng.uniform(-0.1, 0.1), rng.uniform(-2e-3, 2e-3), rng.uniform(-0.05, 0.05)]
        q += [0.0] * (robot.n - 3)
        qt = [rng.uniform(-1, 1) for _ in range(robot.n)]
        got = np.array(robot.contact_user_function(robot.mbs, 0.0, 0, q, qt))
        want = reference_generalized_force(robot, q, qt)
        assert np.array_equal(got, want), (q[:3], qt[:3], got[:3], want[:3])


def _run(p: HopperParams, reference_hook: bool = False):
    sim = Simulation(p)
    if reference_hook:
        robot = sim.robot

        def hook(mbs, t, itemNumber, q, q_t):  # noqa: N803
            return reference_generalized_force(robot, q, q_t)

        sim.robot.mbs.SetObjectParameter(sim.robot.tree, "forceUserFunction", hook)
    res = sim.run()
    assert res.ok, res.reason
    return res


def test_python_fast_path_gives_the_reference_trajectory_bitwise():
    p = HopperParams().replace(design={"omega": 20.0}, sim={"t_end": 1.0},
                               beam={"formulation": "tree"})
    a = _run(p, reference_hook=True).trajectory
    b = _run(p).trajectory
    assert np.array_equal(a.q, b.q)
    assert np.array_equal(a.contact_state, b.contact_state)


@pytest.mark.parametrize("points", [2, 4])
@pytest.mark.parametrize("omega", [20.0, 19.45])
def test_symbolic_backend_matches_python(points, omega):
    base = HopperParams().replace(design={"omega": omega}, sim={"t_end": 1.5, **TIGHT},
                                  contact={"points": points})
    py = _run(base).trajectory
    sy = _run(base.replace(contact={"points": points, "backend": "symbolic"})).trajectory
    assert py.q.shape == sy.q.shape
    x_py, x_sy = py.q[-1, 0], sy.q[-1, 0]
    assert abs(x_py - x_sy) <= 1e-9 * abs(x_py), (x_py, x_sy)
    assert np.max(np.abs(py.q - sy.q)) < 1e-9
    assert np.array_equal(py.contact_state, sy.contact_state)
    assert np.any(py.contact_state == 1)  # the run does touch the ground
    np.testing.assert_allclose(sy.contact_fz, py.contact_fz, rtol=0, atol=1e-8)


def test_symbolic_variables_follow_the_contact_states():
    robot = Robot(HopperParams().replace(contact={"backend": "symbolic", "points": 4}))
    states = [cl.ContactState(True, True, 0.5, -1.0), cl.ContactState(False, False, 0.25),
              cl.ContactState(True, False, 0.125), cl.ContactState(True, True, -0.5, 1.0)]
    for pt, st in zip(robot.points, states, strict=True):
        pt.state = st
    robot.symbolic_contact.set_states(robot.points)
    for var, st in zip(robot.symbolic_contact.variables, states, strict=True):
        assert var.stance.Evaluate() == float(st.stance)
        assert var.sliding.Evaluate() == float(st.sliding)
        assert var.anchor_x.Evaluate() == st.anchor_x
        assert var.slide_dir.Evaluate() == st.slide_dir


@pytest.mark.parametrize("mode", ["step", "event"])
def test_ancf_symbolic_backend_matches_python(mode):
    """The ANCF robot shares the chain's contact (FootContact): both backends, both updates.

    Newton tolerances 1e-8 (the stiff axial ANCF terms do not converge to 1e-10 and below; at
    1e-9 the event runs at 2 ms start cutting steps differently for the two backends).
    """
    tight = {"newton_rel_tol": 1e-8, "newton_abs_tol": 1e-8}
    base = HopperParams().replace(design={"omega": 20.0}, beam={"kind": "ancf", "n_elements": 8},
                                  sim={"t_end": 1.5, "dt": 2e-3, "contact_update": mode, **tight})
    py = _run(base).trajectory
    sy = _run(base.replace(contact={"backend": "symbolic"})).trajectory
    assert py.q.shape == sy.q.shape
    assert np.max(np.abs(py.q - sy.q)) < 1e-9
    assert np.array_equal(py.contact_state, sy.contact_state)
    assert np.any(py.contact_state == 1) and np.any(py.contact_state == 0)
    np.testing.assert_allclose(sy.contact_fz, py.contact_fz, rtol=0, atol=1e-8)
