"""The readings of the report that the model rests on (README "Reading the report"), one test each.

Each reading follows the report's own code (appendices C, D) where its tables round or its text is
ambiguous. The expected values are taken from the report's listings, not from the package.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import yaml
from support import helpers as h

from cbh_exu.analysis.metrics import compute_metrics
from cbh_exu.beams.chain import ChainBeam, element_mass, element_stiffness
from cbh_exu.evaluate import evaluate
from cbh_exu.geometry import discretize, ellipse
from cbh_exu.params import HopperParams
from cbh_exu.robots.chain_bodies import BodyChainRobot
from cbh_exu.robots.registry import build_robot
from cbh_exu.simulation import Simulation, simulate

ROOT = Path(__file__).resolve().parents[2]


def test_reading_1_exact_table_4_1_geometry_from_current_param_m() -> None:
    # current_param.m: params.shapeparams.a = .3032/2*.72 (the .72 is the final design's factor)
    d = HopperParams().design
    assert d.depth == 0.3032 / 2 and d.height == 0.3032
    conf = yaml.safe_load((ROOT / "conf" / "design" / "table4_1.yaml").read_text())
    assert conf["depth"] == 0.1516 and conf["height"] == 0.3032  # the default design file too
    # Table 4.1 prints them rounded
    assert round(d.depth, 2) == 0.15 and round(d.height, 1) == 0.3


def test_reading_2_foot_pitch_inertia_in_the_y_up_frame() -> None:
    # I.B = 1/12*M.B*[B.B^2 0 0; 0 L.B^2 0; 0 0 (B.B^2+L.B^2)] in a y-up model: the lateral axis
    # (the pitch axis of the planar hopper) is z, whose entry is M·(L² + W²)/12
    foot = HopperParams().foot
    assert foot.pitch_inertia == pytest.approx(h.FOOT_PITCH_INERTIA, rel=1e-14)
    thin = HopperParams().replace(foot={"pitch_inertia_model": "thin_plate"}).foot
    assert thin.pitch_inertia == pytest.approx(h.FOOT_M * h.FOOT_L**2 / 12, rel=1e-14)


def report_chain(p: HopperParams) -> ChainBeam:
    """The report's 16-element chain exactly as before the head became a part of the design:
    16 equal chords of the whole curve, k = EI/l and d_elem at every joint (Table 2.3)."""
    d = p.design
    disc = discretize(ellipse(d.depth, d.height), 16)
    l = disc.element_length
    m = element_mass(d.rho, d.width, d.thickness, l)
    return ChainBeam(lengths=np.full(16, l), masses=np.full(16, m),
                     inertias=np.full(16, m * l**2 / 12), stiffness=np.full(16, element_stiffness(
                         d.E, d.width, d.thickness, l)), damping=np.full(16, 0.003),
                     rest_angles=np.array(disc.turning_angles), discretization=disc)


@pytest.mark.parametrize("omega", [19.45, 20.0])
def test_reading_3_default_chain_is_the_reports_chain_to_round_off(omega: float) -> None:
    p = HopperParams().replace(design={"omega": omega}, sim={"t_end": 1.5})
    ref = Simulation(p, robot=BodyChainRobot(p, report_chain(p))).run()
    new = Simulation(p).run()
    assert ref.ok and new.ok
    assert ref.trajectory.q.shape == new.trajectory.q.shape
    np.testing.assert_allclose(new.trajectory.q, ref.trajectory.q, rtol=0, atol=1e-9)
    assert np.array_equal(new.trajectory.contact_state, ref.trajectory.contact_state)


@pytest.mark.parametrize(("kind", "n"), [("rigid_chain", 8), ("rigid_chain", 32),
                                         ("hencky_chain", 16), ("hencky_chain", 32),
                                         ("ancf", 8), ("ancf", 32)])
def test_reading_3_one_head_for_every_beam_model(kind: str, n: int) -> None:
    """The head (the top one of the report's 16 equal chords, M_top plus its chord's beam mass,
    the rotor axis at its middle) is the same whatever the beam model and its N."""
    r = h.RADIUS
    base = r * np.array([-math.sin(15 * math.pi / 16), 1 - math.cos(15 * math.pi / 16)])
    top = np.array([0.0, 2 * r])
    p = HopperParams().replace(beam={"kind": kind, "n_elements": n})
    robot = build_robot(p)
    z = np.zeros((1, robot.n))
    kin = robot.kinematics(z, z)
    np.testing.assert_allclose(kin["nodes"][0, -2], base, atol=1e-12)  # the head's base
    np.testing.assert_allclose(kin["nodes"][0, -1], top, atol=1e-12)  # its far end
    np.testing.assert_allclose(kin["head"][0], (base + top) / 2, atol=1e-12)  # the rotor axis
    chord = 2 * r * math.sin(math.pi / 32)
    beam_mass = h.RHO_ALU * h.WIDTH * h.THICKNESS * (math.pi * r)  # the whole curve
    assert robot.total_mass() == pytest.approx(
        h.FOOT_M + beam_mass + h.M_TOP + h.M_ROT + h.M_LINK, rel=2e-3)  # chords vs arc
    assert np.linalg.norm(top - base) == pytest.approx(chord, rel=1e-12)


@pytest.mark.slow
def test_table_4_1_hops_at_the_defaults() -> None:
    """`python -m cbh_exu` hops: one lift of the back edge per rotor turn, >= 1 cm, success."""
    m = evaluate(HopperParams()).metrics
    assert m["success"] and m["gait"] == "hop_1to1"
    assert m["lift_height_median"] >= 0.01 and m["hop_height_max"] >= 0.01
    assert m["lifts_per_turn"] == pytest.approx(1.0, abs=0.1)
    assert m["speed"] > 0.02  # it moves forward (0.15/0.3 with the thin plate: 0.0004 m/s)


def test_rounded_table_with_thin_plate_barely_moves() -> None:
    """The two readings matter: the printed 0.15/0.3 with the thin plate's inertia shuffles."""
    p = HopperParams().replace(design={"depth": 0.15, "height": 0.3},
                               foot={"pitch_inertia_model": "thin_plate"})
    m = evaluate(p).metrics
    assert m["success"] and m["gait"] != "hop_1to1" and abs(m["speed"]) < 0.005


def _x_at_end(kind: str, n: int, omega: float = 21.0, t_end: float = 3.0) -> float:
    p = HopperParams().replace(design={"omega": omega}, beam={"kind": kind, "n_elements": n},
                               sim={"t_end": t_end})
    res = simulate(p)
    assert res.ok and compute_metrics(res)["success"], res.reason
    return float(compute_metrics(res)["distance"])


@pytest.mark.slow
def test_flexible_models_converge_to_one_robot() -> None:
    """With the head fixed by the design the refined beams are one robot: forward distance in the
    window of a 3 s hop at ω = 21 rad/s (the continuum robot's 1:1 hop; at 20 rad/s it sits at the
    onset, bench/RESULTS.md). Measured: ANCF 16/32/64 within 0.7 %, Hencky 32/64 within 0.1 %,
    Hencky vs ANCF 2.5 % (the Hencky chain lumps the beam's mass into bars)."""
    a16, a32 = _x_at_end("ancf", 16), _x_at_end("ancf", 32)
    h32, h64 = _x_at_end("hencky_chain", 32), _x_at_end("hencky_chain", 64)
    assert a16 > 0.05
    assert abs(a16 / a32 - 1) < 0.02
    assert abs(h32 / h64 - 1) < 0.01
    assert abs(h32 / a32 - 1) < 0.05
