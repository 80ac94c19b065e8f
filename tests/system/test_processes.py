"""Signals, exit statuses and processes of runs and sweeps (subprocesses, bounded waits).

Ctrl-C is SIGINT to the process group (``killpg``), as a terminal sends it. Whether a process is
still alive is read from ``/proc`` (tests/support/processes.py), not asked of the pool under test.
"""

from __future__ import annotations

import csv
import os
import re
import shlex
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from support.processes import (
    HAVE_PROC,
    children,
    cmdline,
    kill_session,
    reap,
    session_members,
    start,
)
from support.processes import wait_for as wait_until

pytestmark = pytest.mark.skipif(not HAVE_PROC, reason="reads the process table in /proc (Linux)")

ROOT = Path(__file__).resolve().parents[2]
ENV = {**{k: v for k, v in os.environ.items() if k not in ("HYDRA_FULL_ERROR",
                                                           "CBH_EXU_FULL_ERROR")},
       "PYTHONPATH": str(ROOT), "MPLBACKEND": "Agg", "CBH_PROGRESS": "0"}
#: [s] bound of every wait for a child process (generous: 2 shared cores)
WAIT = 180.0


def cli(*args: str) -> list[str]:
    return [sys.executable, "-m", "cbh_exu", *args]


def rows(path: Path) -> list[dict[str, str]]:
    """The rows of a results.csv as the csv module reads them ([] before it exists)."""
    if not path.exists():
        return []
    with path.open(newline="") as fh:
        return list(csv.DictReader(fh))


def nothing_left(sid: int) -> bool:
    return not session_members(sid)


def left_over(sid: int) -> list[str]:
    return [f"{p}: {cmdline(p)[:120]}" for p in session_members(sid)]


# ------------------------------------------------------------------------------------------------
# Ctrl-C


@pytest.mark.slow
def test_ctrl_c_on_a_single_run_says_interrupted_and_writes_no_partial_output(tmp_path):
    run = tmp_path / "run"
    proc = start(cli("sim.t_end=30", f"hydra.run.dir={run}"), cwd=tmp_path, env=ENV)
    try:
        assert wait_until(lambda: (run / ".hydra" / "config.yaml").exists(), WAIT)
        time.sleep(2.0)  # into the build or the solve of a 30 s run
        assert proc.poll() is None, "the run ended before Ctrl-C"
        os.killpg(proc.pid, signal.SIGINT)
        code, out, err = reap(proc, 60)
    finally:
        kill_session(proc.pid)
    assert code == 130, err
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert lines[-1] == "interrupted", err
    assert "solver error" not in out + err and "Traceback" not in err
    for name in ("metrics.json", "trajectory.npz", "trajectory.csv", "summary.png"):
        assert not (run / name).exists(), name


@pytest.mark.slow
def test_ctrl_c_in_a_serial_sweep_does_not_store_the_running_point_as_failed(tmp_path):
    run = tmp_path / "run"
    proc = start(cli("task=size", "n=3", "sim.t_end=30", "workers=1", f"hydra.run.dir={run}"),
                 cwd=tmp_path, env=ENV)
    try:
        assert wait_until(lambda: (run / ".hydra" / "config.yaml").exists(), WAIT)
        time.sleep(2.5)
        os.killpg(proc.pid, signal.SIGINT)
        code, _, err = reap(proc, 60)
    finally:
        kill_session(proc.pid)
    assert code == 130, err
    assert not [r for r in rows(run / "results.csv") if "KeyboardInterrupt" in r["reason"]]
    assert len(rows(run / "results.csv")) < 3


@pytest.mark.slow
def test_ctrl_c_on_a_sweep_prints_the_command_that_resumes_it(tmp_path):
    # no hydra.run.dir: Hydra picks outputs/DATE/TIME, which "the same command" would not reuse
    proc = start(cli("task=size", "n=10", "sim.t_end=3", "workers=2"), cwd=tmp_path, env=ENV)
    try:
        assert wait_until(lambda: any(len(rows(f)) >= 1
                                      for f in tmp_path.glob("outputs/*/*/results.csv")), WAIT)
        os.killpg(proc.pid, signal.SIGINT)
        code, _, err = reap(proc, 120)
    finally:
        kill_session(proc.pid)
    assert code == 130, err
    said = [ln for ln in err.splitlines() if ln.startswith("resume with: ")]
    assert said, err
    cmd = shlex.split(said[-1].removeprefix("resume with: "))
    assert cmd[:3] == ["python", "-m", "cbh_exu"]
    run_dirs = [a.split("=", 1)[1] for a in cmd if a.startswith("hydra.run.dir=")]
    assert len(run_dirs) == 1
    run = Path(run_dirs[0])
    before = rows(run / "results.csv")
    assert 1 <= len(before) < 10
    res = subprocess.run([sys.executable, *cmd[1:]], cwd=tmp_path, env=ENV, capture_output=True,
                         text=True, timeout=WAIT)
    assert res.returncode == 0, res.stderr
    after = rows(run / "results.csv")
    assert len(after) == 10 and len({r["key"] for r in after}) == 10
    assert f"({10 - len(before)} computed" in res.stdout
    assert [p.resolve() for p in tmp_path.glob("outputs/*/*")] == [run.resolve()]


# ------------------------------------------------------------------------------------------------
# SIGTERM, SIGKILL: finished points kept, no worker or resource tracker left


def _sweep_with_workers(tmp_path: Path) -> tuple[subprocess.Popen, Path, list[int]]:
    run = tmp_path / "run"
    proc = start(cli("task=size", "n=8", "sim.t_end=4", "workers=2", f"hydra.run.dir={run}"),
                 cwd=tmp_path, env=ENV)
    ok = wait_until(lambda: len(rows(run / "results.csv")) >= 1 and len(children(proc.pid)) >= 2,
                    WAIT)
    if not ok:
        kill_session(proc.pid)
        pytest.fail(f"the sweep did not start its workers: {reap(proc, 10)}")
    return proc, run, children(proc.pid)


@pytest.mark.slow
def test_sigterm_ends_a_sweep_like_ctrl_c_and_leaves_no_process(tmp_path):
    proc, run, workers = _sweep_with_workers(tmp_path)
    try:
        os.kill(proc.pid, signal.SIGTERM)
        code, _, err = reap(proc, 60)
        gone = wait_until(lambda: nothing_left(proc.pid), 30)
        left = left_over(proc.pid)
    finally:
        kill_session(proc.pid)
    assert code == 143, err
    assert "sweep interrupted" in err and "resume with: " in err
    assert gone, left
    kept = rows(run / "results.csv")
    assert 1 <= len(kept) < 8 and len({r["key"] for r in kept}) == len(kept)


@pytest.mark.slow
def test_workers_end_when_the_sweep_parent_is_killed(tmp_path):
    proc, _, workers = _sweep_with_workers(tmp_path)
    try:
        os.kill(proc.pid, signal.SIGKILL)
        code, _, _ = reap(proc, 30)
        gone = wait_until(lambda: nothing_left(proc.pid), 30)
        left = left_over(proc.pid)
    finally:
        kill_session(proc.pid)
    assert code == -signal.SIGKILL
    assert gone, left


@pytest.mark.slow
def test_a_pytest_run_leaves_no_process_behind(tmp_path):
    test = "tests/sim/test_sweep.py::test_parallel_gives_the_same_table_as_serial"
    proc = start([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider",
                  f"--basetemp={tmp_path / 'bt'}", test], cwd=ROOT, env=ENV)
    try:
        code, out, err = reap(proc, 600)
        gone = wait_until(lambda: nothing_left(proc.pid), 30)
        left = left_over(proc.pid)
    finally:
        kill_session(proc.pid)
    assert gone, left
    assert code == 0, out + err
    assert re.search(r"\b1 passed\b", out), out


# ------------------------------------------------------------------------------------------------
# exit status of a multirun


@pytest.mark.slow
@pytest.mark.parametrize(("launcher", "eps", "status"), [
    ([], "-1,0.9", 2),
    (["hydra/launcher=local", "hydra.launcher.n_jobs=2"], "-1,0.9", 2),
    (["hydra/launcher=local", "hydra.launcher.n_jobs=2"], "0.9,1.0", 0),
])
def test_a_multirun_has_one_exit_status_per_outcome_whatever_the_launcher(tmp_path, launcher, eps,
                                                                           status):
    res = subprocess.run(cli("-m", *launcher, "task=size", f"eps={eps}", "sim.t_end=0.3",
                             "beam.n_elements=8", "workers=1",
                             f"hydra.sweep.dir={tmp_path / 'multi'}"),
                         cwd=tmp_path, env=ENV, capture_output=True, text=True, timeout=WAIT)
    assert res.returncode == status, res.stderr
    if status:
        assert "error: eps of the scale task 'size' must be > 0" in res.stderr
    assert rows(tmp_path / "multi" / "results.csv"), res.stderr  # the good job was collected
