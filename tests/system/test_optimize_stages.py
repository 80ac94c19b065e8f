"""task=optimize's stages are composed by Hydra: the run's search path and overrides reach them."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from cbh_exu.studies.sweep import read_table

REPO = Path(__file__).resolve().parents[2]
QUICK = ("sim.t_end=0.05", "beam.n_elements=8", "workers=1", "n=2")

#: a value task on design.omega that lives only in a --config-dir folder; its range starts at
#: the run's design.omega (an interpolation: the run's override must reach the stage file)
STAGE_FILE = """\
name: my_omega
kind: sweep
mode: value
parameter: design.omega
eps_range: ["${design.omega}", 21.0]
n_points: 3
"""


def run_cli(*args: str, cwd: Path) -> subprocess.CompletedProcess:
    env = {k: v for k, v in os.environ.items()
           if k not in ("HYDRA_FULL_ERROR", "CBH_EXU_FULL_ERROR")}
    env["PYTHONPATH"] = os.pathsep.join([str(REPO), env.get("PYTHONPATH", "")])
    env.update(MPLBACKEND="Agg", CBH_PROGRESS="0")
    return subprocess.run([sys.executable, "-m", "cbh_exu", *args], cwd=cwd, env=env,
                          capture_output=True, text=True, timeout=600)


@pytest.fixture
def extra_conf(tmp_path: Path) -> Path:
    folder = tmp_path / "extra"
    (folder / "task").mkdir(parents=True)
    (folder / "task" / "my_omega.yaml").write_text(STAGE_FILE)
    return folder


def stage_eps(run: Path) -> list[float]:
    return [float(r["eps"]) for r in read_table(run / "01_my_omega" / "results.csv")]


@pytest.mark.slow  # the CLI in a subprocess
def test_a_stage_file_in_a_config_dir_is_found_and_the_run_overrides_reach_it(tmp_path,
                                                                              extra_conf):
    run = tmp_path / "run"
    res = run_cli("-cd", str(extra_conf), "task=optimize", "task.stages=[my_omega]",
                  "design.omega=19.5", *QUICK, f"hydra.run.dir={run}", cwd=tmp_path)
    assert res.returncode == 0, res.stderr
    # range [design.omega of this run, 21] with n=2 points: the interpolation saw 19.5
    assert stage_eps(run) == [19.5, 21.0]
    stages = read_table(run / "optimize_stages.csv")
    assert [r["task"] for r in stages] == ["initial", "my_omega"]
    # the job log has the progress (the stage sweep, the stage line) and the result, which the
    # console shows once
    log = (run / "cbh_exu.log").read_text()
    assert "[cbh_exu.studies.sweep][INFO] - sweep my_omega: 2 point(s) into" in log
    assert "[cbh_exu.studies.optimize][INFO] - optimize stage 1/1 my_omega: " in log
    # the result line (its confirmation in the converged model's check first or after)
    assert any("optimize: speed " in line for line in log.splitlines()
               if "[cbh_exu.result][INFO] - " in line), log
    assert res.stdout.count("optimize: speed ") == 1, res.stdout


@pytest.mark.slow  # the CLI in a subprocess
def test_a_stage_override_reaches_the_stage(tmp_path, extra_conf):
    run = tmp_path / "run"
    stage = "{task: my_omega, overrides: ['task.eps_range=[19.2,19.8]']}"
    res = run_cli("-cd", str(extra_conf), "task=optimize", f"task.stages=[{stage}]", *QUICK,
                  f"hydra.run.dir={run}", cwd=tmp_path)
    assert res.returncode == 0, res.stderr
    assert stage_eps(run) == [19.2, 19.8]


@pytest.mark.slow  # the CLI in a subprocess
def test_without_the_config_dir_the_stage_is_an_unknown_task(tmp_path):
    res = run_cli("task=optimize", "task.stages=[my_omega]", *QUICK,
                  f"hydra.run.dir={tmp_path / 'run'}", cwd=tmp_path)
    assert res.returncode == 2, res.stderr
    lines = [ln for ln in res.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith("error: "), res.stderr
    assert "unknown task 'my_omega'" in lines[0] and "frequency" in lines[0], lines[0]
    assert not (tmp_path / "run" / "00_initial").exists()


@pytest.mark.slow  # a joblib multirun: two worker processes
def test_joblib_multirun_jobs_compose_their_stages_with_the_config_dir(tmp_path, extra_conf):
    """Hydra's joblib launcher runs each job in another process: the stage still comes from the
    --config-dir folder, and each job's own design.omega reaches it."""
    sweep = tmp_path / "multi"
    res = run_cli("-cd", str(extra_conf), "-m", "hydra/launcher=local", "hydra.launcher.n_jobs=2",
                  "task=optimize", "task.stages=[my_omega]", "design.omega=19.5,20.0", *QUICK,
                  f"hydra.sweep.dir={sweep}", cwd=tmp_path)
    assert res.returncode == 0, res.stderr
    assert stage_eps(sweep / "0") == [19.5, 21.0]
    assert stage_eps(sweep / "1") == [20.0, 21.0]
