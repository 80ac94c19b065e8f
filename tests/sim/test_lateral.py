"""task=lateral (cbh_exu/studies/lateral.py, its adapter in cbh_exu/app/runners.py): the spatial
robot perturbed out of its plane, a row per perturbation.

Refusals before work (one line naming the key); the study on the pool: mirrored rotor offsets
turn by the same curvature the other way (the mirror symmetry of the robot, not the code's own
numbers), the design itself goes straight, every metric of METRICS in lateral.csv, the paths
in the plot; robust=K goes through evaluate's one rule.
"""

from __future__ import annotations

import csv
import math

import numpy as np
import pytest
from omegaconf import OmegaConf

from cbh_exu.analysis.metrics import METRICS
from cbh_exu.app.runners import StudyConfigError, run_lateral
from cbh_exu.params import HopperParams
from cbh_exu.studies import lateral

#: a short, small spatial hop (Hencky 8, the static start, 20 rad/s, 0.6 s)
P = HopperParams().replace(
    robot={"kind": "spatial"}, beam={"kind": "hencky_chain", "n_elements": 8},
    start={"kind": "static", "spin_up_time": 0.1}, design={"omega": 20.0}, sim={"t_end": 0.6})
ROWS = [{}, {"head.rotor_offset_y": 0.01}, {"head.rotor_offset_y": -0.01}]


def cfg(**task):
    return OmegaConf.create({"task": {"name": "lateral", "kind": "lateral",
                                      "perturbations": ROWS, **task}, "workers": 1})


@pytest.mark.parametrize("rows,words", [
    ([], "non-empty list"), ("x", "non-empty list"), ([{"head.rotor_offset": 0.01}],
                                                      "'head.rotor_offset' is no parameter"),
    ([{"head.rotor_offset_y": "a"}], "head.rotor_offset_y must be a finite number"),
    ([3], r"perturbations\[0\] must be a mapping")])
def test_bad_perturbations_are_refused_in_one_line(rows, words) -> None:
    with pytest.raises(lateral.LateralError, match=words) as info:
        lateral.parse_perturbations(rows)
    assert "\n" not in str(info.value)


def test_the_task_refuses_the_planar_robot_and_bad_rows_before_work(tmp_path) -> None:
    with pytest.raises(StudyConfigError, match="needs robot.kind=spatial"):
        run_lateral(cfg(), P.replace(robot={"kind": "planar"}), tmp_path)
    with pytest.raises(StudyConfigError, match=r"perturbations\[1\] .*robot.initial_roll"):
        run_lateral(cfg(perturbations=[{}, {"robot.initial_roll": 3.0}]), P, tmp_path)
    with pytest.raises(StudyConfigError, match="unknown key"):
        run_lateral(cfg(rows=1), P, tmp_path)
    assert not (tmp_path / "lateral.csv").exists()


def test_label_and_perturbed() -> None:
    assert lateral.label({}) == "design"
    assert lateral.label({"head.rotor_offset_y": 0.005}) == "head.rotor_offset_y=0.005"
    q = lateral.perturbed(P, {"head.rotor_offset_y": 0.005, "design.clamp_yaw": 0.01})
    assert q.head.rotor_offset_y == 0.005 and q.design.clamp_yaw == 0.01
    assert lateral.perturbed(P, {}) is P


@pytest.mark.slow
def test_mirrored_offsets_turn_the_other_way_and_the_files(tmp_path) -> None:
    """±10 mm: heading drift per metre and lateral drift opposite and equal (to 1e-6 relative:
    the robot is mirror-symmetric), the design straight (exactly 0); lateral.csv has a row per
    perturbation with every metric, the plot its paths."""
    assert run_lateral(cfg(), P, tmp_path) == 0
    with (tmp_path / "lateral.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    assert [r["perturbation"] for r in rows] == ["design", "head.rotor_offset_y=0.01",
                                                 "head.rotor_offset_y=-0.01"]
    assert set(METRICS) <= set(rows[0])
    k = [float(r["heading_per_metre"]) for r in rows]
    drift = [float(r["lateral_drift"]) for r in rows]
    assert k[0] == 0.0 and drift[0] == 0.0
    assert abs(k[1]) > 0.05 and k[2] == pytest.approx(-k[1], rel=1e-6)
    assert drift[2] == pytest.approx(-drift[1], rel=1e-6)
    assert all(r["fell_sideways"] == "0" for r in rows)
    assert (tmp_path / "lateral_path.png").stat().st_size > 10_000


@pytest.mark.slow
def test_robust_k_goes_through_evaluate_and_the_path_is_the_median_starts() -> None:
    res = lateral.run_lateral(P.replace(sim={"t_end": 0.3}), ROWS[:2], robust=2, workers=1)
    assert [r["n_starts"] for r in res.rows] == [2, 2]
    ev, path = lateral.run_with_path(P.replace(sim={"t_end": 0.3},
                                                    head={"rotor_offset_y": 0.01}), 2)
    assert ev.metrics["n_starts"] == 2 and path.shape[1] == 2
    assert np.array_equal(path, res.paths[1])
    assert math.isfinite(res.rows[1]["heading_per_metre"])


# ------------------------------------------------------------------------------------------------
# turning as a design variable: sweeps and searches reach every parameter group


def test_tasks_and_search_boxes_reach_every_group() -> None:
    """The task schema and the search box read the groups from params.GROUP_CLASSES: the
    spatial robot's head.rotor_offset_y and design.clamp_yaw, start.* and robot.* keys, the
    optional design.poisson_ratio (None: the material's, 0.33 for aluminium)."""
    from cbh_exu.params import GROUP_CLASSES
    from cbh_exu.studies.space import parse_space
    from cbh_exu.studies.task_spec import numeric_parameters, task_from_dict

    keys = numeric_parameters()
    assert {k.split(".")[0] for k in keys} == set(GROUP_CLASSES)
    for key in ("head.rotor_offset_y", "design.clamp_yaw", "design.poisson_ratio",
                "start.spin_up_time", "robot.initial_roll", "robot.initial_yaw", "beam.n_elements"):
        assert key in keys, key
    assert "beam.n_elements" not in numeric_parameters(floats_only=True)
    task = task_from_dict({"name": "t", "mode": "scale", "couplings": {
        "head.rotor_offset_y": 1, "start.spin_up_time": 1, "design.clamp_yaw": -1}})
    assert task.coupled == ["head.rotor_offset_y", "start.spin_up_time", "design.clamp_yaw"]
    box = parse_space({"head.rotor_offset_y": {"abs": 0.01}, "design.poisson_ratio": {"rel": 0.1},
                       "design.clamp_yaw": {"low": -0.05, "high": 0.05}}, P)
    assert [d.low for d in box.dims] == pytest.approx([-0.01, 0.297, -0.05])
    q = box.apply(P, box.from_unit([0.75, 0.5, 0.5]))
    assert q.head.rotor_offset_y == pytest.approx(0.005) and q.design.poisson_ratio == \
        pytest.approx(0.33)


def test_the_rotor_offset_task_sweeps_the_offset_itself() -> None:
    from cbh_exu.app.task_files import load_task
    from cbh_exu.studies.task_points import coupled_point, eps_values

    task = load_task("rotor_offset")
    assert task.mode == "value" and task.parameter == "head.rotor_offset_y"
    eps = eps_values(task, None, None)
    assert eps[0] == -0.01 and eps[-1] == 0.01 and len(eps) == 11
    assert np.min(np.abs(eps)) < 1e-15  # the symmetric design is a point
    q, info = coupled_point(task, P, 0.004)
    assert q.head.rotor_offset_y == 0.004 and info == {"head.rotor_offset_y": 0.004}


def test_a_spatial_study_is_confirmed_by_a_chain_model() -> None:
    """A converged-model study of the spatial robot is confirmed by the Hencky chain of 48 (its
    beam must be a chain: no ANCF); the planar robot's by ANCF-16 as before."""
    from cbh_exu.checks import problems
    from cbh_exu.params.models import apply_model, confirming_model
    from cbh_exu.studies.confirm import confirming_params

    conv = apply_model(P, "converged")
    assert confirming_model(conv) == "hencky48"
    assert confirming_model(conv.replace(robot={"kind": "planar"})) == "ancf16"
    q = confirming_params(conv)
    assert q.beam.kind == "hencky_chain" and q.beam.n_elements == 48 and problems(q) == []
    assert confirming_model(q) == "converged"
