"""task=search, task=compare_methods, task=gait_map: constraints, resume, sharing.

Short hopper runs (sim.t_end 0.3-0.5 s, 8 elements) where the hopper runs at all; cheap analytic
stand-ins for the simulation where only the study machinery is under test.
"""

from __future__ import annotations

import math
import os
import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
import yaml

pytest.importorskip("optuna")
pytest.importorskip("SALib")

from support.stubs import stub

from cbh_exu.app.config import CONF_DIR  # noqa: E402
from cbh_exu.evaluate import evaluate  # noqa: E402
from cbh_exu.evaluate import starts as phase_starts  # noqa: E402
from cbh_exu.params import HopperParams  # noqa: E402
from cbh_exu.studies.constraints import (  # noqa: E402
    PENALTY,
    Constraints,
    canonical_mode,
    constraint_values,
    feasible,
    score,
    violation,
)
from cbh_exu.studies.search import run_search, settings_from_task  # noqa: E402
from cbh_exu.studies.space import SpaceError, parse_space  # noqa: E402
from cbh_exu.studies.trials import read_trials  # noqa: E402

REPO = Path(__file__).resolve().parents[2]
SHORT = HopperParams().replace(sim={"t_end": 0.3}, beam={"n_elements": 8})
SEARCH_YAML = yaml.safe_load((CONF_DIR / "task" / "search.yaml").read_text())


def settings(**kw):
    s = settings_from_task({**SEARCH_YAML, "plots": False}, SHORT)
    return replace(s, **kw)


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


def fake_run(p: HopperParams) -> dict:
    """A cheap stand-in for a simulation: speed peaks at thickness 1.4 mm, omega 22 rad/s."""
    d = p.design
    speed = 0.2 - 50 * (math.log(d.thickness / 1.4e-3)) ** 2 - 0.001 * (d.omega - 22) ** 2
    return {"ok": True, "success": True, "fallen": False, "yielded": False, "speed": speed,
            "stress_ratio": d.thickness / 2.2e-3, "lift_height_median": 0.02,
            "slide_share": 0.5, "gait": "hop_1to1", "wall_time": 0.0}


# ------------------------------------------------------------------------------------------------
# constraints


def test_constraints_reject_a_yielding_design():
    c = Constraints()
    ok = {"ok": True, "success": True, "fallen": False, "yielded": False, "speed": 0.1,
          "stress_ratio": 0.8, "lift_height_median": 0.004, "slide_share": 0.7}
    assert feasible(ok, c) and score(ok, c) == 0.1
    # Optuna's constraint values: <= 0 met; a stress ratio of 0.8 against 1 leaves 0.2 of slack
    assert constraint_values(ok, c) == pytest.approx({"ran": 0.0, "stress_ratio": -0.2})
    yielded = {**ok, "success": False, "yielded": True, "stress_ratio": 1.2, "speed": 0.3}
    assert violation(yielded, c) == pytest.approx(0.2)
    assert constraint_values(yielded, c) == pytest.approx({"ran": 0.0, "stress_ratio": 0.2})
    assert not feasible(yielded, c)
    assert score(yielded, c) == pytest.approx(-PENALTY * 1.2)  # CMA-ES: below any feasible speed
    # a safety factor and the gait limits, each a relative excess
    strict = Constraints(max_stress_ratio=0.5, min_hop_height=0.01, max_slide_share=0.5)
    assert violation(ok, strict) == pytest.approx(0.6 + 0.6 + 0.4)
    assert list(constraint_values(ok, strict)) == strict.names() == [
        "ran", "stress_ratio", "min_hop_height", "max_slide_share"]
    fell = {**ok, "success": False, "fallen": True, "speed": -0.05}
    assert violation(fell, c) == 1.0 and score(fell, c) == pytest.approx(-0.05 - 2 * PENALTY)
    # a run without metrics: every value finite (Optuna refuses NaN constraints)
    failed = {"ok": False, "success": False, "speed": math.nan, "stress_ratio": math.nan}
    assert constraint_values(failed, strict) == {"ran": 1.0, "stress_ratio": 0.0,
                                                 "min_hop_height": 1.0, "max_slide_share": 1.0}
    with pytest.raises(ValueError, match="max_stress_ratio"):
        Constraints(max_stress_ratio=1.5)
    # the old name of the default mode still reads; anything else is refused in one line
    assert canonical_mode("penalty") == "constraints" == canonical_mode("constraints")
    with pytest.raises(ValueError, match="constraint_mode must be one of constraints, filter"):
        canonical_mode("lagrange")


@pytest.mark.slow
def test_a_search_keeps_yielding_designs_out(tmp_path):
    """Every design yields (yield strength 1 MPa): no best design, all trials infeasible."""
    base = SHORT.replace(design={"yield_strength": 1e6})
    res = run_search(base, settings(n_trials=3, sampler="random"), tmp_path, workers=1,
                     progress=False)
    assert len(res.rows) == 3 and res.best is None
    # the study holds the speed; the trial's Optuna constraint says the beam yielded
    assert all(r["yielded"] and not r["feasible"] and r["value"] == r["speed"] for r in res.rows)
    assert all(r["violation"] > 0 for r in res.rows)
    assert not (tmp_path / "best_design.yaml").exists()
    rows = read_trials(tmp_path / "trials.csv")
    assert [r["yielded"] for r in rows] == ["1"] * 3 and rows[0]["gait"]
    assert [r["success"] for r in rows] == ["0"] * 3  # yielded: the package's code 0


def test_space_errors_are_one_line():
    for spec, msg in [({"design.typo": {"low": 1, "high": 2}}, "not a float parameter"),
                      ({"design.width": {"low": 2, "high": 1}}, "low must be < high"),
                      ({"design.offset_angle": {"low": -1, "high": 1, "log": True}}, "log"),
                      ({"design.width": {"rel": 0.1, "abs": 1}}, "either"),
                      ({"beam.n_elements": {"low": 4, "high": 8}}, "not a float")]:
        with pytest.raises(SpaceError, match=msg) as err:
            parse_space(spec, SHORT)
        assert "\n" not in str(err.value)
    box = parse_space({"design.omega": {"rel": 0.1}, "design.offset_angle": {"abs": 0.05}},
                      SHORT)
    assert [(d.low, d.high) for d in box.dims] == [pytest.approx((17.505, 21.395)),
                                                  (-0.05, 0.05)]
    assert box.at_bounds({"design.omega": 21.39, "design.offset_angle": 0.0}) == {
        "design.omega": "high"}


# ------------------------------------------------------------------------------------------------
# the study: resume, interruption, stale trials, determinism, sharing


def test_resume_continues_the_same_study(tmp_path):
    s = settings(sampler="cmaes", window=3)
    first = run_search(SHORT, replace(s, n_trials=4), tmp_path, workers=1, progress=False,
                       evaluate_fn=stub(fake_run))
    again = run_search(SHORT, replace(s, n_trials=7), tmp_path, workers=1, progress=False,
                       evaluate_fn=stub(fake_run))
    assert first.computed == 4 and again.computed == 3 and len(again.rows) == 7
    for a, b in zip(first.rows, again.rows[:4], strict=True):
        assert a["number"] == b["number"] and a["value"] == b["value"]
        assert all(a[k] == b[k] for k in s.space.names)
    # trial 0 is the composed design, the report's start
    assert all(again.rows[0][d.path] == pytest.approx(v) for d, v in
               zip(s.space.dims, s.space.values_of(SHORT).values(), strict=True))
    # the same again: nothing to compute
    assert run_search(SHORT, replace(s, n_trials=7), tmp_path, workers=1, progress=False,
                      evaluate_fn=stub(fake_run)).computed == 0
    with pytest.raises(ValueError, match="made with other settings.*sampler"):
        run_search(SHORT, replace(s, sampler="tpe"), tmp_path, workers=1, progress=False)


def test_interrupted_and_stale_trials_are_evaluated_again(tmp_path):
    import optuna

    calls = []

    def interrupting(p):
        calls.append(p)
        if len(calls) == 3:
            raise KeyboardInterrupt
        return fake_run(p)

    s = settings(sampler="random", window=2, n_trials=5)
    res = run_search(SHORT, s, tmp_path, workers=1, progress=False, evaluate_fn=stub(interrupting))
    assert res.interrupted and len(res.rows) == 2
    lost = calls[2].design
    # a trial left running by a process that died (a pid that no longer exists)
    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"],
                          capture_output=True, text=True).stdout.strip()
    from cbh_exu.studies.study import open_storage, owner

    study = optuna.load_study(study_name="search", storage=open_storage(None, tmp_path))
    t = study.ask({d.path: optuna.distributions.FloatDistribution(d.low, d.high, log=d.log)
                   for d in s.space.dims})
    t.set_user_attr("worker", owner().rsplit(":", 1)[0] + ":" + dead)
    stale = dict(t.params)
    res = run_search(SHORT, s, tmp_path, workers=1, progress=False, evaluate_fn=stub(fake_run))
    assert not res.interrupted and len(res.rows) == 5
    done = [{k: r[k] for k in s.space.names} for r in res.rows]
    assert stale in done  # the dead process's trial, evaluated again
    assert lost.thickness in [r["design.thickness"] for r in res.rows]  # the interrupted one


@pytest.mark.slow
def test_parallel_equals_serial_and_outputs(tmp_path):
    """Real short hops: 2 worker processes give the trials of 1 (a fixed ask/tell order)."""
    s = settings(sampler="tpe", n_trials=5, window=3, plots=True)
    serial = run_search(SHORT, s, tmp_path / "serial", workers=1, progress=False)
    parallel = run_search(SHORT, replace(s, plots=False), tmp_path / "parallel", workers=2,
                          progress=False)
    keys = ["number", "value", "speed", "max_bending_stress", "gait", *s.space.names]
    assert [[r.get(k) for k in keys] for r in serial.rows] == \
        [[r.get(k) for k in keys] for r in parallel.rows]
    out = tmp_path / "serial"
    for name in ("trials.csv", "search_summary.json", "search_history.png",
                 "search_parallel.png", "search_importance.png", "search_plots.html",
                 "study.journal"):
        assert (out / name).exists(), name
    header = (out / "trials.csv").read_text().splitlines()[0].split(",")
    for col in ("gait", "lift_height_median", "flight_share", "slide_share",
                "max_bending_stress", "stress_ratio", "design.thickness", "value"):
        assert col in header
    if serial.best is not None:
        assert (out / "best_design.yaml").exists() and (out / "conf/design/best.yaml").exists()


def test_robust_objective_takes_the_worst_stress_of_all_starts():
    m = evaluate(SHORT, robust=2).metrics
    singles = [evaluate(q).metrics for q in phase_starts(SHORT, 2)]
    assert m["n_starts"] == 2
    assert m["speed"] == pytest.approx(float(np.median([r["speed"] for r in singles])))
    assert m["max_bending_stress"] == max(r["max_bending_stress"] for r in singles)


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
        return len(study.get_trials(deepcopy=False, states=(optuna.trial.TrialState.COMPLETE,)))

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
