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
    ev, path = lateral.evaluate_with_path(P.replace(sim={"t_end": 0.3},
                                                    head={"rotor_offset_y": 0.01}), 2)
    assert ev.metrics["n_starts"] == 2 and path.shape[1] == 2
    assert np.array_equal(path, res.paths[1])
    assert math.isfinite(res.rows[1]["heading_per_metre"])
