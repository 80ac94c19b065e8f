"""The report's ε couplings (chapter 3, appendix D.2), checked on the generated designs."""

from __future__ import annotations

import math

import numpy as np
import pytest

from cbh_exu.app.task_files import load_task
from cbh_exu.beams.chain import rigid_chain
from cbh_exu.params import HopperParams
from cbh_exu.studies.task_points import coupled_point, eps_values
from cbh_exu.studies.task_spec import TaskError, task_from_dict

BASE = HopperParams().replace(beam={"n_elements": 8})
EPS = (0.8, 0.9, 1.0, 1.1, 1.3)


def chains(name: str, eps=EPS, base: HopperParams = BASE):
    task = load_task(name)
    out = []
    for e in eps:
        p, info = coupled_point(task, base, e)
        out.append((e, p, info, rigid_chain(p)))
    return out


def test_stiffness_keeps_k_over_m_and_omega_goes_with_sqrt_eps():
    c0 = rigid_chain(BASE)
    for e, p, _, c in chains("stiffness"):
        np.testing.assert_allclose(c.stiffness / c.masses, c0.stiffness / c0.masses, rtol=1e-12)
        np.testing.assert_allclose(c.stiffness, c0.stiffness * e, rtol=1e-12)
        np.testing.assert_allclose(c.masses, c0.masses * e, rtol=1e-12)
        assert p.design.omega == pytest.approx(BASE.design.omega * math.sqrt(e), rel=1e-12)
        assert p.design.thickness == BASE.design.thickness


def test_size_keeps_the_small_deflection_force_and_k_over_m():
    c0 = rigid_chain(BASE)
    for e, p, _, c in chains("size"):
        np.testing.assert_allclose(c.lengths, c0.lengths * e, rtol=1e-9)
        np.testing.assert_allclose(c.stiffness / c.lengths**2, c0.stiffness / c0.lengths**2,
                                   rtol=1e-9)
        np.testing.assert_allclose(c.stiffness / c.masses, c0.stiffness / c0.masses, rtol=1e-9)
        np.testing.assert_allclose(c.rest_angles, c0.rest_angles, atol=1e-9)  # same shape
        assert p.design.omega == BASE.design.omega


def test_shape_keeps_k_over_m_with_xi_from_the_rediscretized_curve():
    # ξ is the report's l_elem ratio at its N = 16 (design.head_n_chords): exact for the N = 16
    # chain (its 15 elastic chords and the head chord are the 16 equal chords)
    base = BASE.replace(beam={"n_elements": 16})
    c0 = rigid_chain(base)
    for e, p, info, c in chains("shape", (0.6, 0.8, 1.0, 1.2), base):
        xi = c.lengths[0] / c0.lengths[0]
        assert info["xi"] == pytest.approx(xi, rel=1e-12)
        assert p.design.depth == pytest.approx(base.design.depth * e)
        assert p.design.height == base.design.height
        assert p.design.thickness == pytest.approx(base.design.thickness * xi, rel=1e-12)
        np.testing.assert_allclose(c.stiffness / c.masses, c0.stiffness / c0.masses, rtol=1e-9)
        np.testing.assert_allclose(c.masses, c0.masses * xi**2, rtol=1e-9)
        if e != 1.0:
            assert xi != pytest.approx(1.0)


def test_leg_weight_keeps_k_while_m_changes():
    c0 = rigid_chain(BASE)
    for e, _, _, c in chains("leg_weight"):
        np.testing.assert_allclose(c.stiffness, c0.stiffness, rtol=1e-12)
        np.testing.assert_allclose(c.masses, c0.masses * e**-2, rtol=1e-12)


@pytest.mark.parametrize(("name", "path", "lo", "hi"), [
    ("frequency", "design.omega", 18.5, 20.0),
    ("offset_angle", "design.offset_angle", 0.0, math.pi / 32),
])
def test_value_tasks_take_the_value_directly(name, path, lo, hi):
    task = load_task(name)
    values = eps_values(task)
    assert len(values) == 11 and values[0] == pytest.approx(lo) and values[-1] == pytest.approx(hi)
    p, info = coupled_point(task, BASE, 19.0 if name == "frequency" else 0.05)
    assert info[path] == (19.0 if name == "frequency" else 0.05)


def test_eps_rules():
    task = load_task("shape")
    np.testing.assert_allclose(eps_values(task, [0.8, 1.2], 3), [0.8, 1.0, 1.2])
    assert len(eps_values(task, [0.8, 1.2])) == 11
    assert len(eps_values(task, [0.8, 1.2], 21)) == 21
    np.testing.assert_allclose(eps_values(task, [0.8, 0.95, 1.1]), [0.8, 0.95, 1.1])
    np.testing.assert_allclose(eps_values(task, [0.8, 1.2], 2), [0.8, 1.2])  # two explicit
    np.testing.assert_allclose(eps_values(task, 1.1), [1.1])
    np.testing.assert_allclose(eps_values(task, "0.8,1.2", 3), [0.8, 1.0, 1.2])
    assert eps_values(task, None, None)[0] == task.eps_range[0]


@pytest.mark.parametrize(("eps", "n", "match"), [
    ("abc", None, "eps must be a number"),
    ([1.2, 0.8], None, "increasing"),
    ([0.8, 1.2], 0, "n must be an integer >= 1"),
    (None, 0, "n must be an integer >= 1"),
    ([0.8, 1.2], 1, "n must be >= 2"),
    ([0.8, 0.9, 1.0], 5, "explicit values but n=5"),
    ([-1.0, 1.0], None, "must be > 0"),
    ([0.8, float("nan")], None, "finite"),
])
def test_bad_sweeps_give_one_line_errors(eps, n, match):
    with pytest.raises(TaskError, match=match) as err:
        eps_values(load_task("size"), eps, n)
    assert "\n" not in str(err.value)
    assert isinstance(err.value, ValueError)


def test_unknown_task():
    with pytest.raises(ValueError, match="unknown task 'nope' .*available: .*frequency"):
        load_task("nope")


def test_user_task_from_yaml_schema():
    t = task_from_dict({"name": "damping", "kind": "sweep", "mode": "scale",
                        "couplings": {"beam.joint_damping_d": 1, "design.omega": 0.5},
                        "eps_range": [0.5, 2.0], "n_points": 4})
    p, info = coupled_point(t, BASE, 2.0)
    assert p.beam.joint_damping_d == pytest.approx(2 * BASE.beam.joint_damping_d)
    assert info["design.omega"] == pytest.approx(BASE.design.omega * math.sqrt(2))
    assert len(eps_values(t)) == 4


@pytest.mark.parametrize(("data", "match"), [
    ({"name": "x", "couplings": {"design.widht": 1}}, "unknown parameter 'design.widht'"),
    ({"name": "x", "couplings": {"design.width": "a"}}, "must be a finite number"),
    ({"name": "x"}, "needs couplings"),
    ({"name": "x", "mode": "value"}, "needs 'parameter:'"),
    ({"name": "x", "mode": "fancy", "couplings": {"design.width": 1}}, "mode must be one of"),
    ({"name": "x", "couplings": {"design.width": 1}, "eps_range": [1.2, 0.8]}, "increasing"),
    ({"name": "x", "couplings": {"design.width": 1}, "n_points": 0}, "n_points"),
    ({"name": "x", "couplings": {"design.width": 1}, "epsrange": [1, 2]}, "unknown key"),
    ({"name": "x", "couplings": {"design.width": 1}, "xi_couplings": {"design.width": 1}},
     "in both"),
])
def test_bad_task_definitions(data, match):
    with pytest.raises(TaskError, match=match) as err:
        task_from_dict(data)
    assert "\n" not in str(err.value)


def test_shape_task_rejects_a_circle_design():
    from cbh_exu.studies.task_points import check_applicable

    with pytest.raises(TaskError, match="design.depth.*circle"):
        check_applicable(load_task("size"), BASE.replace(design={"shape": "circle"}))


def test_every_shipped_task_file_loads():
    import yaml

    from cbh_exu.app.config import CONF_DIR
    from cbh_exu.studies.optimize import parse_stages

    sweeps = 0
    for path in sorted((CONF_DIR / "task").glob("*.yaml")):
        if yaml.safe_load(path.read_text()).get("kind", "sweep") != "sweep":
            continue  # simulate, optimize, fidelity, fmu, robustness, ...: their own runners
        assert load_task(path.stem).n_points == 11
        sweeps += 1
    assert sweeps == 7  # frequency, stiffness, size, shape, offset_angle, leg_weight, rotor_offset
    stages, rounds, accept = parse_stages(load_task_dict("optimize"), load_task)
    assert [s.task.name for s in stages] == ["frequency", "stiffness", "size", "shape"]
    assert rounds == 1 and accept == "improve"


def load_task_dict(name):
    import yaml

    from cbh_exu.app.config import CONF_DIR

    return yaml.safe_load((CONF_DIR / "task" / f"{name}.yaml").read_text())


# ------------------------------------------------------------------------------------------------
# value sweeps far outside their range


def test_value_sweep_far_outside_its_range_is_flagged() -> None:
    from cbh_exu.studies.task_points import range_warning

    freq = load_task("frequency")
    msg = range_warning(freq, [0.8, 1.0, 1.2])  # reads like a scale factor: ω = 0.8 rad/s
    assert msg and "design.omega" in msg and "rad/s" in msg and "\n" not in msg
    assert range_warning(freq, [18.0, 21.0]) is None
    assert range_warning(freq, [10.0, 30.0]) is None  # wider, same order: fine
    assert range_warning(load_task("stiffness"), [0.1, 5.0]) is None  # scale tasks: no rule
    assert range_warning(load_task("offset_angle"), [0.0, 0.05]) is None
    assert range_warning(load_task("offset_angle"), [0.0, 3.14]) is not None
