"""Beam element properties against the report's formulas and numbers (Table 2.3, appendix A).

The expected values are computed here from the report's literal table entries
(tests/support/helpers.py), never read back from the package.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from support import helpers as h

from cbh_exu import HopperParams
from cbh_exu.beams.chain import element_mass, element_stiffness, rigid_chain
from cbh_exu.robots.chain_tree import Robot
from cbh_exu.robots.parts import rotor_properties


def test_appendix_a_steel_element_stiffness() -> None:
    # Appendix A, Table A.1: steel, w = 10 mm, t = 1.25 mm, l = 38.4 mm -> 8.5 N·m/rad (E-B)
    k = element_stiffness(200e9, 10e-3, 1.25e-3, 38.4e-3)
    assert k == pytest.approx(8.5, abs=0.05)  # the report prints two digits
    assert k == pytest.approx(200e9 * 10e-3 * 1.25e-3**3 / 12 / 38.4e-3, rel=1e-14)
    # and it is not the motion-capture reference 9.5 of Table A.1
    assert abs(k - 9.5) > 0.5


def test_element_mass_formula() -> None:
    assert element_mass(7800.0, 10e-3, 1.25e-3, 38.4e-3) == pytest.approx(
        7800.0 * 38.4e-3 * 10e-3 * 1.25e-3, rel=1e-14)


def test_table_4_1_chain_properties() -> None:
    chain = rigid_chain(HopperParams())
    l = h.chord_length()  # 2R·sin(π/(2N)), R = 0.1516 m, N = 16
    assert l == pytest.approx(0.0294051 * 0.1516 / 0.15, rel=1e-5)
    m = 2700.0 * l * 0.03 * 1.1e-3
    k = 69e9 * 0.03 * (1.1e-3) ** 3 / 12.0 / l
    assert chain.n_segments == 16
    np.testing.assert_allclose(chain.lengths, l, rtol=1e-10)
    np.testing.assert_allclose(chain.masses, m, rtol=1e-10)
    np.testing.assert_allclose(chain.inertias, m * l**2 / 12.0, rtol=1e-10)
    np.testing.assert_allclose(chain.stiffness, k, rtol=1e-10)
    # Table 2.3 (d_elem·l_16/l_elem with l_elem = l_16 to round-off: the report's N)
    np.testing.assert_allclose(chain.damping, 0.003, rtol=1e-12)
    # the numbers themselves, to three digits, as a reader would check them by hand
    assert m == pytest.approx(2.648e-3, rel=1e-3)
    assert k == pytest.approx(7.726, rel=1e-3)


def test_table_4_1_rest_angles_are_the_semicircle() -> None:
    chain = rigid_chain(HopperParams())
    np.testing.assert_allclose(chain.rest_angles, h.rest_angles_ref(), atol=1e-9)
    # the chords turn by π in total, the top chord is at +π/(2N) (pointing forward, +x)
    assert np.sum(chain.rest_angles) == pytest.approx(math.pi / 32, abs=1e-9)


def test_undeformed_nodes_lie_on_the_circle() -> None:
    robot = Robot(HopperParams())
    q = np.zeros((1, robot.n))
    nodes = robot.kinematics(q, q)["nodes"][0]
    phi = np.arange(17) * math.pi / 16  # equal chords of a circle: equal angle steps
    r = h.RADIUS
    expected = np.stack([-r * np.sin(phi), r * (1 - np.cos(phi))], -1)
    np.testing.assert_allclose(nodes, expected, atol=1e-9)
    np.testing.assert_allclose(nodes[-1], [0.0, 2 * r], atol=1e-9)  # head at height b


def test_total_mass_from_tables() -> None:
    robot = Robot(HopperParams())
    # Tables 2.2-2.4 plus the beam ρ·w·t·(N·l): 0.073 + 0.088 + 0.0334 + 0.008 + 0.04237
    expected = h.total_mass_ref()
    assert expected == pytest.approx(0.24477, abs=1e-5)
    assert robot.total_mass() == pytest.approx(expected, rel=1e-12)


def test_foot_and_rotor_inertias() -> None:
    p = HopperParams()
    # the report simulation's value (y-up SimMechanics frame, README "Reading the report")
    assert p.foot.pitch_inertia == pytest.approx(h.FOOT_PITCH_INERTIA, rel=1e-14)
    assert p.foot.pitch_inertia == pytest.approx(8.34e-4, rel=1e-3)  # the figure
    # ... 1.81x the thin plate's M·L²/12, one override away
    plate = p.replace(foot={"pitch_inertia_model": "thin_plate"}).foot.pitch_inertia
    assert plate == pytest.approx(0.073 * 0.275**2 / 12, rel=1e-14)
    assert p.foot.pitch_inertia / plate == pytest.approx(1.81, abs=0.005)
    m, c, i_com = rotor_properties(p)
    assert m == pytest.approx(0.0414, rel=1e-12)
    assert c == pytest.approx(h.rotor_com_radius(), rel=1e-12)
    # parallel-axis theorem back to the axis: point mass m r² + rod m_link r²/3
    assert i_com + m * c**2 == pytest.approx(h.rotor_inertia_axis(), rel=1e-12)
