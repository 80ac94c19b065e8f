"""task=search, task=compare_methods, task=gait_map through the CLI (subprocesses): shared
storage, bad settings, Ctrl-C and the resume command, Ray jobs on one study."""

from __future__ import annotations

import math
import os
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

pytest.importorskip("optuna")
pytest.importorskip("SALib")


from support.studies import settings  # noqa: E402

from cbh_exu.studies.trials import read_trials  # noqa: E402

REPO = Path(__file__).resolve().parents[2]


def _env() -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if k not in ("HYDRA_FULL_ERROR",
                                                             "CBH_EXU_FULL_ERROR")}
    env.update(PYTHONPATH=str(REPO), MPLBACKEND="Agg", CBH_PROGRESS="0")
    return env


def run_cli(*args: str, cwd: Path, timeout: float = 400) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "cbh_exu", *args], cwd=cwd, env=_env(),
                          capture_output=True, text=True, timeout=timeout)


def start_cli(*args: str, cwd: Path) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "cbh_exu", *args], cwd=cwd, env=_env(),
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


# ------------------------------------------------------------------------------------------------
# the study: resume, interruption, stale trials, determinism, sharing


@pytest.mark.slow
def test_search_cli_shared_storage_and_best_design(tmp_path):
    """Two processes fill one journal-file study (task.storage); the best design loads."""
    journal = tmp_path / "shared.journal"
    common = ["task=search", "task.n_trials=6", "task.window=2", "task.sampler=random",
              f"task.storage={journal}", "task.plots=false", "sim.t_end=0.3",
              "beam.n_elements=8", "workers=1"]
    procs = [start_cli(*common, f"task.worker={k}", f"hydra.run.dir={tmp_path / f'w{k}'}",
                       cwd=tmp_path) for k in (0, 1)]
    outs = [p.communicate(timeout=400) for p in procs]
    assert [p.returncode for p in procs] == [0, 0], outs[0][1][-2000:] + outs[1][1][-2000:]
    import optuna

    from cbh_exu.studies.study import counted, open_storage
    from cbh_exu.studies.trials import trial_rows

    study = optuna.load_study(study_name="search", storage=open_storage(str(journal), tmp_path))
    space = settings().space
    rows = trial_rows(study, space)
    assert counted(study) == 6 and [r["number"] for r in rows] == list(range(6))
    # the processes' samplers are seeded apart: no design is evaluated twice
    assert len({r["design.thickness"] for r in rows}) == 6
    # each process wrote the study as it saw it at its end; the last one saw every trial
    last = max((tmp_path / f"w{k}" for k in (0, 1)), key=lambda d: len(read_trials(
        d / "trials.csv")))
    assert len(read_trials(last / "trials.csv")) == 6
    ok = [r for r in rows if r["feasible"]]
    if ok:
        top = max(ok, key=lambda r: r["value"])
        out = run_cli("-cd", str(last / "conf"), "design=best", "--cfg", "job", cwd=tmp_path)
        assert out.returncode == 0, out.stderr
        job = yaml.safe_load(out.stdout)
        for path in space.names:
            assert job["design"][path.split(".")[1]] == pytest.approx(top[path])


@pytest.mark.slow
def test_search_cli_refuses_bad_settings(tmp_path):
    out = run_cli("task=search", "task.sampler=annealing", cwd=tmp_path)
    assert out.returncode == 2 and "task.sampler must be one of" in out.stderr
    out = run_cli("task=search", "+task.typo=1", cwd=tmp_path)
    assert out.returncode == 2 and "unknown key(s) typo" in out.stderr
    out = run_cli("task=search", "eps=1.0", cwd=tmp_path)
    assert out.returncode == 2 and "takes no eps" in out.stderr


# ------------------------------------------------------------------------------------------------
# sensitivity and the comparison


@pytest.mark.slow
def test_gait_map_and_compare_cli(tmp_path):
    short = ["sim.t_end=0.3", "beam.n_elements=8", "workers=1"]
    out = run_cli("task=gait_map", "task.n_omega=2", "task.n_eps=2", *short,
                  f"hydra.run.dir={tmp_path / 'map'}", cwd=tmp_path)
    assert out.returncode == 0, out.stderr[-2000:]
    modes = [line.split(",") for line in
             (tmp_path / "map" / "gait_map_modes.csv").read_text().splitlines()[1:]]
    # a stiffer (wider) beam under the same head: every clamped mode goes up
    assert all(float(b) > float(a) for a, b in zip(modes[0][1:], modes[1][1:], strict=True))
    assert (tmp_path / "map" / "gait_map.png").exists()

    out = run_cli("task=compare_methods", "task.samplers=[random]", "task.seeds=[0]",
                  "task.budgets=[3,5]", "task.n_points=2", *short,
                  f"hydra.run.dir={tmp_path / 'cmp'}", cwd=tmp_path)
    assert out.returncode == 0, out.stderr[-2000:]
    table = {(r["method"], r["budget"]): r for r in read_trials(tmp_path / "cmp" /
                                                                 "compare_table.csv")}
    assert set(table) == {("report procedure", "3"), ("report procedure", "5"),
                          ("random", "3"), ("random", "5")}
    for method in ("report procedure", "random"):  # best so far never decreases
        a, b = float(table[(method, "3")]["median"]), float(table[(method, "5")]["median"])
        assert b >= a or (math.isnan(a) and math.isnan(b))
    assert (tmp_path / "cmp" / "compare.png").exists()
    assert "| report procedure |" in (tmp_path / "cmp" / "compare_table.md").read_text()


@pytest.mark.slow
def test_ctrl_c_on_a_search_keeps_the_study_and_the_resume_command_finishes_it(tmp_path):
    """Ctrl-C (SIGINT to the process group): exit 130, no worker left, the printed command
    continues the same study to its budget."""
    import shlex
    import signal
    import time

    from support.processes import HAVE_PROC, kill_session, reap, session_members, start, wait_for

    if not HAVE_PROC:
        pytest.skip("reads the process table in /proc (Linux)")
    run = tmp_path / "run"
    args = ["task=search", "task.n_trials=24", "task.sampler=random", "task.plots=false",
            "sim=fast", "sim.t_end=1", "workers=2", f"hydra.run.dir={run}"]

    def complete() -> int:
        import optuna

        from cbh_exu.studies.study import open_storage

        if not (run / "study.journal").exists():
            return 0
        try:
            study = optuna.load_study(study_name="search", storage=open_storage(None, run))
        except KeyError:  # not created yet
            return 0
        from cbh_exu.studies.study import METRICS_ATTR

        # evaluated trials: told a speed, or failed to run with their metrics (a robot without a
        # static equilibrium: a random design of the box may have none); not those failed by
        # the interruption, which the resume evaluates again
        return sum(t.state == optuna.trial.TrialState.COMPLETE or METRICS_ATTR in t.user_attrs
                   for t in study.get_trials(deepcopy=False, states=(
                       optuna.trial.TrialState.COMPLETE, optuna.trial.TrialState.FAIL)))

    proc = start([sys.executable, "-m", "cbh_exu", *args], cwd=tmp_path, env=_env())
    try:
        assert wait_for(lambda: complete() >= 2 or proc.poll() is not None, 180)
        assert proc.poll() is None, "the search ended before Ctrl-C"
        os.killpg(proc.pid, signal.SIGINT)
        code, out, err = reap(proc, 120)
        assert wait_for(lambda: not session_members(proc.pid), 30), session_members(proc.pid)
    finally:
        kill_session(proc.pid)
    assert code == 130, err[-2000:]
    assert "Traceback" not in err
    resume = next(ln for ln in err.splitlines() if ln.startswith("resume with: "))
    done = complete()
    assert 2 <= done < 24
    cmd = shlex.split(resume[len("resume with: "):])
    assert cmd[:3] == ["python", "-m", "cbh_exu"]
    t0 = time.perf_counter()
    out = subprocess.run([sys.executable, *cmd[1:]], cwd=tmp_path, env=_env(),
                         capture_output=True, text=True, timeout=400)
    assert out.returncode == 0, out.stderr[-2000:]
    assert f"({24 - done} computed" in out.stdout, (out.stdout, time.perf_counter() - t0)
    assert len(read_trials(run / "trials.csv")) == 24


@pytest.mark.slow
def test_ray_jobs_share_one_study(tmp_path):
    """Two Hydra jobs on a local Ray instance (hydra/launcher=ray_local), one journal study."""
    pytest.importorskip("ray")
    pytest.importorskip("hydra_plugins.hydra_ray_launcher")
    import tempfile

    import optuna

    from cbh_exu.studies.study import counted, open_storage

    # Ray's socket paths must stay below ~107 characters
    ray_tmp = Path(tempfile.mkdtemp(prefix="ray", dir=tmp_path.parent if len(str(tmp_path)) > 40
                                    else tmp_path))
    journal = tmp_path / "study.journal"
    env = {**_env(), "RAY_USAGE_STATS_ENABLED": "0", "RAY_TMPDIR": str(ray_tmp),
           "RAY_ENABLE_UV_RUN_RUNTIME_ENV": "0"}
    args = [sys.executable, "-m", "cbh_exu", "-m", "hydra/launcher=ray_local", "task=search",
            f"task.storage={journal}", "task.worker=0,1", "task.n_trials=5", "task.window=2",
            "task.plots=false", "workers=1", "sim.t_end=0.3", "beam.n_elements=8",
            f"hydra.sweep.dir={tmp_path / 'sweep'}",
            f"+hydra.launcher.ray.init._temp_dir={ray_tmp}",
            "+hydra.launcher.ray.init._node_ip_address=127.0.0.1",
            "+hydra.launcher.ray.init.num_cpus=2"]
    out = subprocess.run(args, capture_output=True, text=True, env=env, cwd=tmp_path,
                         timeout=300)
    assert out.returncode == 0, out.stderr[-3000:]
    study = optuna.load_study(study_name="search", storage=open_storage(str(journal), tmp_path))
    assert counted(study) == 5
    assert {p.name for p in (tmp_path / "sweep").iterdir() if p.is_dir()} >= {"0", "1"}
