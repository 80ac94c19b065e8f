"""Coexisting gaits through the CLI (subprocesses): task=robustness, continuation=both/up and
robust=K on a sweep, each checked against in-process runs of the same designs."""

from __future__ import annotations

import csv
import json
import math
import subprocess
import sys
from pathlib import Path

import pytest

from cbh_exu.evaluate import evaluate
from cbh_exu.params import HopperParams
from cbh_exu.params.models import DEFAULT_MODEL, apply_model

ROOT = Path(__file__).resolve().parents[2]


#: what ``python -m cbh_exu`` computes without a model key (the converged model)
CLI_DEFAULT = apply_model(HopperParams(), DEFAULT_MODEL)


def run_cli(tmp: Path, *args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "cbh_exu", *args, f"hydra.run.dir={tmp}"],
                          cwd=ROOT, capture_output=True, text=True, timeout=600)


@pytest.mark.slow
def test_task_robustness_writes_one_row_per_start(tmp_path: Path) -> None:
    r = run_cli(tmp_path, "task=robustness", "task.n_phases=2", "sim.t_end=1", "workers=2")
    assert r.returncode == 0, r.stderr
    rows = list(csv.DictReader((tmp_path / "robustness.csv").open()))
    assert len(rows) == 2 and {row["start"] for row in rows} == {"0", "1"}
    m = json.loads((tmp_path / "metrics.json").read_text())
    for key in ("speed_median", "speed_min", "speed_max", "hop_fraction"):
        assert key in m
    # independent: the two starts simulated directly
    p = CLI_DEFAULT.replace(sim={"t_end": 1.0})
    v = [evaluate(p.replace(head={"initial_angle": a})).metrics["speed"] for a in (0, math.pi)]
    assert m["speed_min"] == pytest.approx(min(v), rel=1e-9)
    assert m["speed_max"] == pytest.approx(max(v), rel=1e-9)
    assert (tmp_path / "robustness.png").stat().st_size > 0


@pytest.mark.slow
def test_continuation_both_branches(tmp_path: Path) -> None:
    r = run_cli(tmp_path, "task=frequency", "continuation=both", "n=2", "sim.t_end=1",
                "sim.speed_window=0.5")
    assert r.returncode == 0, r.stderr
    rows = list(csv.DictReader((tmp_path / "continuation.csv").open()))
    assert [(row["branch"], float(row["omega"])) for row in rows] == [
        ("up", 18.5), ("up", 20.0), ("down", 20.0), ("down", 18.5)]
    # the first point of each branch starts from rest: it is the single run of 1 s
    for row, omega in ((rows[0], 18.5), (rows[2], 20.0)):
        p = CLI_DEFAULT.replace(design={"omega": omega},
                                sim={"t_end": 1.0, "speed_window": 0.5})
        assert float(row["speed"]) == pytest.approx(evaluate(p).metrics["speed"], rel=1e-6)
    assert (tmp_path / "continuation.png").stat().st_size > 0


@pytest.mark.slow
def test_continuation_refuses_a_structural_task(tmp_path: Path) -> None:
    r = run_cli(tmp_path, "task=size", "continuation=up", "n=2", "sim.t_end=1")
    assert r.returncode == 2 and "design.omega alone" in r.stderr


@pytest.mark.slow
def test_sweep_robust_scores_by_the_median_over_phases(tmp_path: Path) -> None:
    r = run_cli(tmp_path, "task=frequency", "eps=[19.45]", "robust=3", "sim.t_end=1",
                "workers=1")
    assert r.returncode == 0, r.stderr
    row = next(csv.DictReader((tmp_path / "results.csv").open()))
    p = CLI_DEFAULT.replace(sim={"t_end": 1.0})
    v = sorted(evaluate(p.replace(head={"initial_angle": 2 * math.pi * j / 3})).metrics["speed"]
               for j in range(3))
    assert float(row["speed"]) == pytest.approx(v[1], rel=1e-9)
    assert float(row["speed_min"]) == pytest.approx(v[0], rel=1e-9)
    assert row["n_starts"] == "3"
