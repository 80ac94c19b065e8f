"""Sweeps through the CLI (subprocesses): bad sweeps exit non-zero without a traceback, a sweep's
best design round-trips into a run."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from cbh_exu.studies.sweep import read_table

ROOT = Path(__file__).resolve().parents[2]


@pytest.mark.slow
@pytest.mark.parametrize("args", [["task=size", "eps=abc"], ["task=size", "eps=1.2,0.8"],
                                  ["task=size", "n=0"], ["task=nope"]])
def test_cli_bad_sweeps_exit_nonzero_without_traceback(tmp_path, args):
    env = {**os.environ, "PYTHONPATH": str(ROOT), "MPLBACKEND": "Agg"}
    out = subprocess.run([sys.executable, "-m", "cbh_exu", *args, "sim.t_end=0.2",
                          f"hydra.run.dir={tmp_path}"], capture_output=True, text=True, env=env,
                         cwd=tmp_path, timeout=120)
    assert out.returncode != 0
    assert "Traceback" not in out.stderr + out.stdout


@pytest.mark.slow
def test_cli_sweep_and_best_design_round_trip(tmp_path):
    env = {**os.environ, "PYTHONPATH": str(ROOT), "MPLBACKEND": "Agg", "CBH_PROGRESS": "0"}
    run = tmp_path / "run"
    out = subprocess.run([sys.executable, "-m", "cbh_exu", "task=shape", "eps=0.8,1.2", "n=3",
                          "sim.t_end=0.3", "beam.n_elements=8", "workers=1",
                          f"hydra.run.dir={run}"], capture_output=True, text=True, env=env,
                         cwd=tmp_path, timeout=180)
    assert out.returncode == 0, out.stderr
    assert len(read_table(run / "results.csv")) == 3
    best = yaml.safe_load((run / "best_design.yaml").read_text())
    out = subprocess.run([sys.executable, "-m", "cbh_exu", "--config-dir", str(run / "conf"),
                          "design=best", "--cfg", "job"], capture_output=True, text=True,
                         env=env, cwd=tmp_path, timeout=120)
    assert out.returncode == 0, out.stderr
    job = yaml.safe_load(out.stdout)
    assert job["design"]["depth"] == pytest.approx(best["depth"])
    assert job["design"]["thickness"] == pytest.approx(best["thickness"])
