"""task=search on Optuna's own idioms across processes: optuna-dashboard reading the storage, the
CLI refusing to resume at another step, concurrent creation of one fresh storage, a search killed
with kill -9 (issues 19 and 21). Stand-ins (``support.stubs``) where only the study machinery is
under test; short real hops through the CLI where a process is killed. In process:
tests/sim/test_search_optuna.py."""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import textwrap
import time
import urllib.request
from pathlib import Path

import pytest

optuna = pytest.importorskip("optuna")

from support.stubs import expected_constraints, stub, yielding_fast  # noqa: E402
from support.studies import SHORT, evaluated_trials, settings  # noqa: E402

from cbh_exu.studies.search import run_search  # noqa: E402
from cbh_exu.studies.study import counted, open_storage  # noqa: E402
from cbh_exu.studies.trials import read_trials  # noqa: E402

REPO = Path(__file__).resolve().parents[2]


def _env() -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if k not in ("HYDRA_FULL_ERROR",
                                                             "CBH_EXU_FULL_ERROR")}
    env.update(PYTHONPATH=f"{REPO}{os.pathsep}{REPO / 'tests'}", MPLBACKEND="Agg",
               CBH_PROGRESS="0")
    return env


# ------------------------------------------------------------------------------------------------
# optuna-dashboard on the storage (started headless on a port, its API fetched)


def _free_port() -> int:
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]


def _get(url: str, timeout: float = 30.0):
    import json

    end = time.monotonic() + timeout
    while True:
        try:
            with urllib.request.urlopen(url, timeout=5) as resp:
                return json.loads(resp.read())
        except OSError:
            if time.monotonic() > end:
                raise
            time.sleep(0.3)


@pytest.mark.slow
@pytest.mark.parametrize("storage,arg", [(None, "{run}/study.journal"),
                                         ("sqlite", "sqlite:///{run}/study.db")])
def test_optuna_dashboard_shows_the_metric_name_and_the_infeasible_trials(tmp_path, storage,
                                                                          arg):
    pytest.importorskip("optuna_dashboard")
    exe = Path(sys.executable).parent / "optuna-dashboard"
    if not exe.exists():
        pytest.skip("no optuna-dashboard command next to this Python")
    run = tmp_path / "run"
    run_search(SHORT, settings(sampler="random", n_trials=10, storage=storage), run, workers=1,
               progress=False, evaluate_fn=stub(yielding_fast))
    port = _free_port()
    proc = subprocess.Popen([str(exe), arg.format(run=run), "--host", "127.0.0.1", "--port",
                             str(port), "--quiet"], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    try:
        studies = _get(f"http://127.0.0.1:{port}/api/studies")["study_summaries"]
        assert [s["study_name"] for s in studies] == ["search"]
        detail = _get(f"http://127.0.0.1:{port}/api/studies/{studies[0]['study_id']}")
    finally:
        proc.terminate()
        proc.communicate(timeout=30)
    assert detail["objective_names"] == ["speed [m/s]"]
    trials = [t for t in detail["trials"] if t["state"] in ("Complete", "Fail")]
    assert len(trials) == 10
    for t in trials:
        params = {p["name"]: float(p["param_external_value"]) for p in t["params"]}
        assert t["constraints"] == pytest.approx(expected_constraints(params))
    assert any(max(t["constraints"]) > 0 for t in trials)  # shown as infeasible


# ------------------------------------------------------------------------------------------------
# a study's identity (issue 19, case 0)


@pytest.mark.slow
def test_search_cli_refuses_to_resume_a_sim_fast_study_at_another_step(tmp_path):
    run = tmp_path / "run"
    common = ["task=search", "task.n_trials=2", "task.sampler=random", "task.plots=false",
              "sim.t_end=0.3", "beam.n_elements=8", "workers=1", f"hydra.run.dir={run}"]
    out = subprocess.run([sys.executable, "-m", "cbh_exu", *common, "sim=fast"], cwd=tmp_path,
                         env=_env(), capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr[-2000:]
    config = (run / "config.yaml").read_text()
    out = subprocess.run([sys.executable, "-m", "cbh_exu", *common], cwd=tmp_path, env=_env(),
                         capture_output=True, text=True, timeout=300)
    assert out.returncode == 2, out.stderr[-2000:]
    line = next(ln for ln in out.stderr.splitlines() if ln.startswith("error:"))
    assert "sim.dt" in line and "0.0025" in line and "0.001" in line
    assert (run / "config.yaml").read_text() == config


# ------------------------------------------------------------------------------------------------
# several processes on one fresh storage (issue 19, case 4)

WORKER = textwrap.dedent("""
    import sys, time
    from dataclasses import replace
    import yaml
    from support.stubs import stub, yielding_fast
    from cbh_exu.app.config import CONF_DIR
    from cbh_exu.params import HopperParams
    from cbh_exu.studies.search import run_search, settings_from_task

    storage, worker, n, go = sys.argv[1], int(sys.argv[2]), int(sys.argv[3]), float(sys.argv[4])
    spec = yaml.safe_load((CONF_DIR / "task" / "search.yaml").read_text())
    base = HopperParams()
    s = replace(settings_from_task({**spec, "plots": False}, base), sampler="random",
                n_trials=n, window=2, storage=storage, worker=worker)
    while time.time() < go:  # every process opens the fresh storage at the same moment
        time.sleep(0.001)
    res = run_search(base, s, sys.argv[5], workers=1, progress=False,
                     evaluate_fn=stub(yielding_fast))
    print(res.computed)
""")


@pytest.mark.slow
@pytest.mark.parametrize("kind", ["study.db", "study.journal"])
def test_four_processes_create_one_fresh_storage_together(tmp_path, kind):
    script = tmp_path / "worker.py"
    script.write_text(WORKER)
    for rnd in range(3):
        path = tmp_path / f"round{rnd}" / kind
        path.parent.mkdir()
        go = time.time() + 6.0  # after every interpreter has imported Optuna
        procs = [subprocess.Popen([sys.executable, str(script), str(path), str(k), "12",
                                   str(go), str(path.parent / f"w{k}")], env=_env(),
                                  stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
                 for k in range(4)]
        outs = [p.communicate(timeout=300) for p in procs]
        assert [p.returncode for p in procs] == [0] * 4, [o[1][-1500:] for o in outs]
        study = optuna.load_study(study_name="search", storage=open_storage(str(path), tmp_path))
        assert counted(study) == 12
        done = [t for t in study.trials if "metrics" in t.user_attrs]
        assert sorted(t.number for t in done) == list(range(12))
        assert sum(int(o[0].split()[-1]) for o in outs) == 12  # each trial computed once
        assert len(study.get_trials(states=(optuna.trial.TrialState.RUNNING,))) == 0


# ------------------------------------------------------------------------------------------------
# stale trials: a process killed with kill -9, a machine without heartbeats


@pytest.mark.slow
@pytest.mark.parametrize("storage", ["journal", "sqlite"])
def test_a_search_killed_with_kill_9_is_retried_once_and_counted_once(tmp_path, storage):
    run = tmp_path / "run"
    args = [sys.executable, "-m", "cbh_exu", "task=search", "task.n_trials=8", "task.window=3",
            "task.sampler=random", "task.plots=false", f"task.storage={storage}",
            "sim.t_end=1", "beam.n_elements=8", "workers=1", f"hydra.run.dir={run}"]
    path = run / ("study.journal" if storage == "journal" else "study.db")

    def between_trials() -> int:
        """Trials evaluated, when the process is inside a trial's simulation: every trial
        asked has its owner and its parameters and the window is full (the next ask comes
        after the next result); else -1. A kill then lands mid-trial, not in a storage write
        (a process killed between a trial's creation and its owner's record leaves a trial
        that counts as running for a minute: module study's orphans)."""
        if not path.exists():
            return -1
        try:
            st = optuna.load_study(study_name="search", storage=open_storage(str(path), run))
        except Exception:  # noqa: BLE001 -- not created yet
            return -1
        running = st.get_trials(states=(optuna.trial.TrialState.RUNNING,))
        if len(running) < 3 or any("worker" not in t.user_attrs or len(t.params) < 6
                                   for t in running):
            return -1
        return len(evaluated_trials(st))

    proc = subprocess.Popen(args, cwd=tmp_path, env=_env(), stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL, start_new_session=True)
    try:
        end = time.monotonic() + 240
        while between_trials() < 2 and proc.poll() is None and time.monotonic() < end:
            time.sleep(0.05)
        assert proc.poll() is None, "the search ended before it was killed"
        os.killpg(proc.pid, signal.SIGKILL)  # mid-trial: nothing is told, nothing cleaned
        proc.wait(timeout=30)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
    study = optuna.load_study(study_name="search", storage=open_storage(str(path), run))
    running = {t.number: t.params for t in study.get_trials(
        states=(optuna.trial.TrialState.RUNNING,))}
    n_before = len(evaluated_trials(study))
    assert running and n_before < 8
    out = subprocess.run(args, cwd=tmp_path, env=_env(), capture_output=True, text=True,
                         timeout=400)
    assert out.returncode == 0, out.stderr[-2000:]
    assert f"({8 - n_before} computed" in out.stdout
    study = optuna.load_study(study_name="search", storage=open_storage(str(path), run))
    done = evaluated_trials(study)
    assert len(done) == 8 == counted(study) == len(read_trials(run / "trials.csv"))
    for number, params in running.items():  # each killed trial: failed, evaluated once again
        assert study.trials[number].state == optuna.trial.TrialState.FAIL
        again = [t for t in done if t.system_attrs.get("failed_trial") == number]
        # with the parameters it had (all of them, unless it was killed while they were drawn)
        assert len(again) == 1 and params.items() <= again[0].params.items()
