"""The spatial robot's command lines as the README types them (issue 20, "Done when"):
``python -m cbh_exu robot=spatial`` in both models, ``task=lateral robot=spatial`` and
``task=rotor_offset robot=spatial`` — shortened runs, checked against the robot's mirror symmetry
(a symmetric robot stays in its plane; ±d turn by the same curvature the other way), not against
numbers of the code's own."""

from __future__ import annotations

import csv
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

pytestmark = pytest.mark.slow


def cbh(*args: str, cwd: Path) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "cbh_exu", *args], cwd=cwd, capture_output=True,
                          text=True, timeout=600, env={**os.environ, "CBH_PROGRESS": "0"})


@pytest.mark.parametrize("model", ["converged", "report"])
def test_robot_spatial_runs_as_typed_in_both_models_and_stays_in_its_plane(tmp_path, model):
    out = cbh("robot=spatial", f"model={model}", "sim.t_end=1", f"hydra.run.dir={tmp_path}/r",
              cwd=tmp_path)
    assert out.returncode == 0, out.stderr[-2000:]
    assert f"outputs: {tmp_path}/r" in out.stdout
    m = json.loads((tmp_path / "r" / "metrics.json").read_text())
    assert m["success"] is True
    assert abs(m["lateral_drift"]) < 1e-9 and abs(m["heading_change"]) < 1e-9  # symmetric
    assert m["max_roll"] < 1e-9 and m["fell_sideways"] is False


def test_task_lateral_writes_table_plot_and_mirrored_rows(tmp_path):
    out = cbh("task=lateral", "robot=spatial", "sim.t_end=1",
              "task.perturbations=[{},{head.rotor_offset_y:0.005},{head.rotor_offset_y:-0.005}]",
              f"hydra.run.dir={tmp_path}/lat", cwd=tmp_path)
    assert out.returncode == 0, out.stderr[-2000:]
    assert "lateral (3 perturbations): 3 simulations of 1 s (model=converged)" in out.stderr
    assert "all 3 upright" in out.stdout
    rows = list(csv.DictReader((tmp_path / "lat" / "lateral.csv").open()))
    assert (tmp_path / "lat" / "lateral_path.png").stat().st_size > 10_000
    k = [float(r["heading_per_metre"]) for r in rows]
    y = [float(r["lateral_drift"]) for r in rows]
    assert k[0] == 0.0 and y[0] == 0.0
    assert k[1] < 0 and k[2] == pytest.approx(-k[1], rel=1e-6)  # +d turns right, -d left
    assert y[2] == pytest.approx(-y[1], rel=1e-6)


def test_task_rotor_offset_sweeps_the_offset_on_the_spatial_robot(tmp_path):
    out = cbh("task=rotor_offset", "robot=spatial", "eps=[-0.005,0.0,0.005]", "sim.t_end=1",
              "confirm=false", "workers=2", f"hydra.run.dir={tmp_path}/ro", cwd=tmp_path)
    assert out.returncode == 0, out.stderr[-2000:]
    assert "task=rotor_offset: 3 simulations of 1 s (model=converged)" in out.stderr
    rows = list(csv.DictReader((tmp_path / "ro" / "results.csv").open()))
    assert [float(r["head.rotor_offset_y"]) for r in rows] == [-0.005, 0.0, 0.005]
    k = [float(r["heading_per_metre"]) for r in rows]
    assert k[1] == 0.0 and k[0] == pytest.approx(-k[2], rel=1e-6) and k[2] < 0
