"""task=search on Optuna's own idioms, in process: constraints, a named metric, the storage as
optuna-dashboard reads it, heartbeats and retries of stale trials, a study's identity, every
trial failed, the success code, the plots, the study files' modes (issues 19 and 21).

Cheap analytic stand-ins for the simulation (``support.stubs``) where only the study machinery
is under test. Across processes: tests/system/test_search_optuna_processes.py.
"""

from __future__ import annotations

import os
import time
from dataclasses import replace
from pathlib import Path

import pytest

optuna = pytest.importorskip("optuna")

from support.stubs import expected_constraints, stub, yielding_fast  # noqa: E402
from support.studies import SEARCH_YAML, SHORT, evaluated_trials, settings  # noqa: E402

from cbh_exu.params import HopperParams  # noqa: E402
from cbh_exu.studies.constraints import PENALTY, rank_value  # noqa: E402
from cbh_exu.studies.search import SearchError, run_search, settings_from_task  # noqa: E402
from cbh_exu.studies.study import (  # noqa: E402
    METRIC_NAME,
    StudyError,
    counted,
    make_sampler,
    open_storage,
)
from cbh_exu.studies.trials import read_trials  # noqa: E402


def _pure_optuna_storage(path: Path):
    """The storage of a study file as optuna-dashboard opens it: Optuna alone."""
    if path.suffix == ".db":
        return f"sqlite:///{path}"
    from optuna.storages.journal import JournalFileBackend, JournalStorage

    return JournalStorage(JournalFileBackend(str(path)))


# ------------------------------------------------------------------------------------------------
# constraints, the metric name, the storage read by Optuna alone


@pytest.mark.parametrize("storage,name", [(None, "study.journal"), ("sqlite", "study.db")])
def test_optuna_alone_finds_the_named_metric_and_the_constraints(tmp_path, storage, name):
    s = settings(sampler="random", n_trials=16, storage=storage)
    res = run_search(SHORT, s, tmp_path, workers=1, progress=False,
                     evaluate_fn=stub(yielding_fast))
    study = optuna.load_study(study_name="search", storage=_pure_optuna_storage(tmp_path / name))
    assert study.metric_names == [METRIC_NAME] == ["speed [m/s]"]
    assert study.user_attrs["constraint_names"] == ["ran", "stress_ratio"]
    trials = [t for t in study.trials if "metrics" in t.user_attrs]
    assert len(trials) == 16
    n_infeasible = 0
    for t in trials:
        want = expected_constraints(t.params)
        assert list(t.constraints.values()) == pytest.approx(want)  # Optuna's reading
        assert t.system_attrs["constraints"] == pytest.approx(want)  # the dashboard's list
        assert t.user_attrs["constraints"] == pytest.approx(dict(zip(["ran", "stress_ratio"],
                                                                     want, strict=True)))
        n_infeasible += max(want) > 0
        if t.params["design.omega"] > 36:  # no speed: a failed trial
            assert t.state == optuna.trial.TrialState.FAIL
        else:  # the value the study holds is the speed, feasible or not
            assert t.state == optuna.trial.TrialState.COMPLETE
            assert t.value == pytest.approx(0.05 + 100.0 * t.params["design.thickness"])
    assert 0 < n_infeasible < 16
    # Optuna's best trial skips the faster infeasible ones, as the search's best does
    feasible = [t for t in trials if max(expected_constraints(t.params)) <= 0]
    top = max(feasible, key=lambda t: t.value)
    assert study.best_trial.number == top.number == res.best["number"]
    assert any(t.value > top.value for t in trials if t.value is not None)


def test_cmaes_ranks_infeasible_trials_below_every_feasible_one():
    """Optuna 5.1's CMA-ES ignores constraints; ConstrainedCmaEs hands it the penalty rank."""
    from optuna.distributions import FloatDistribution
    from optuna.trial import TrialState, create_trial

    dist = {"x": FloatDistribution(0.0, 1.0)}

    def trial(x, value, cons, state=TrialState.COMPLETE, void=False):
        attrs = {"metrics": {}} | ({"void": "interrupted"} if void else {})
        return create_trial(params={"x": x}, distributions=dist, value=value, state=state,
                            user_attrs=attrs, system_attrs={"constraints": cons})

    study = optuna.create_study(direction="maximize")
    study.add_trials([trial(0.1, 0.10, [0.0, -0.5]), trial(0.2, 0.30, [0.0, 0.2]),
                      trial(0.3, None, [1.0, 0.0], TrialState.FAIL),
                      trial(0.4, None, [1.0, 0.0], TrialState.FAIL, void=True)])
    seen = {t.number: t.value for t in make_sampler("cmaes", 0)._get_trials(study)}
    # feasible: its speed; yielded (0.30 m/s, miss 0.2): below 0; failed: lower still; void: out
    assert seen == pytest.approx({0: 0.10, 1: -PENALTY * 1.2, 2: -PENALTY * 2.0})
    assert seen[1] == rank_value(0.30, 0.2)
    # the stored trials are untouched; in filter mode CMA-ES sees the study as it is
    assert study.trials[1].value == 0.30 and study.trials[2].state == TrialState.FAIL
    plain = make_sampler("cmaes", 0, constraint_mode="filter")._get_trials(study)
    assert [(t.number, t.value) for t in plain] == [(0, 0.10), (1, 0.30)]
    # Optuna's CMA-ES still reads its trials through _get_trials (else the rank is not used)
    calls = []
    sampler = make_sampler("cmaes", 0)
    original = sampler._get_trials
    sampler._get_trials = lambda st: calls.append(1) or original(st)
    study.sampler = sampler
    study.ask(dist)
    assert calls


# ------------------------------------------------------------------------------------------------
# optuna-dashboard on the storage (started headless on a port, its API fetched)


def test_dashboard_needs_the_sqlite_url_for_a_db_file(tmp_path):
    """The documented command lines: a journal file by its path, SQLite by its URL (a bare
    .db path is refused by optuna-dashboard's storage guess)."""
    dash = pytest.importorskip("optuna_dashboard._storage_url")
    run_search(SHORT, settings(sampler="random", n_trials=2, storage="sqlite"), tmp_path,
               workers=1, progress=False, evaluate_fn=stub(yielding_fast))
    with pytest.raises(ValueError, match="sqlite:///"):
        dash.guess_storage_from_url(str(tmp_path / "study.db"))
    assert dash.guess_storage_from_url(f"sqlite:///{tmp_path / 'study.db'}") is not None
    run_search(SHORT, settings(sampler="random", n_trials=2), tmp_path / "j", workers=1,
               progress=False, evaluate_fn=stub(yielding_fast))
    journal = dash.guess_storage_from_url(str(tmp_path / "j" / "study.journal"))
    assert optuna.load_study(study_name="search", storage=journal).metric_names == [METRIC_NAME]


# ------------------------------------------------------------------------------------------------
# a study's identity (issue 19, case 0)


def test_a_resumed_search_refuses_other_settings_before_writing(tmp_path):
    fast = SHORT.replace(sim={"dt": 2.5e-3})
    s = settings(sampler="random", n_trials=3)
    run_search(fast, s, tmp_path, workers=1, progress=False, config_text="dt: 0.0025\n",
               evaluate_fn=stub(yielding_fast))
    before = {p.name: p.read_bytes() for p in tmp_path.iterdir() if p.is_file()}
    for other, key in [(SHORT.replace(sim={"dt": 1e-3}), "sim.dt"),
                       (fast.replace(contact={"k_z": 150.0}), "contact.k_z"),
                       (fast.replace(beam={"n_elements": 16}), "beam.n_elements"),
                       (fast.replace(design={"yield_strength": 2e8}), "design.yield_strength")]:
        with pytest.raises(StudyError, match=key) as err:
            run_search(other, replace(s, n_trials=5), tmp_path, workers=1, progress=False,
                       config_text="dt: 0.001\n", evaluate_fn=stub(yielding_fast))
        assert "\n" not in str(err.value) and "made with other settings" in str(err.value)
        after = {p.name: p.read_bytes() for p in tmp_path.iterdir() if p.is_file()}
        assert after == before  # config.yaml, trials.csv, the study: untouched
    # what the box moves, the budget, the seed and the window may change on a resume
    moved = fast.replace(design={"omega": 25.0, "thickness": 1.2e-3})
    res = run_search(moved, replace(s, n_trials=5, seed=3, window=2), tmp_path, workers=1,
                     progress=False, config_text="dt: 0.0025\n",
                     evaluate_fn=stub(yielding_fast))
    assert res.computed == 2 and len(res.rows) == 5


# ------------------------------------------------------------------------------------------------
# stale trials: a process killed with kill -9, a machine without heartbeats


def test_a_stale_trial_of_another_machine_is_retried_after_its_heartbeats_stop(tmp_path):
    import sqlite3

    from optuna.distributions import FloatDistribution

    s = settings(sampler="random", n_trials=3, storage="sqlite")
    run_search(SHORT, s, tmp_path, workers=1, progress=False, evaluate_fn=stub(yielding_fast))
    storage = open_storage("sqlite", tmp_path)
    study = optuna.load_study(study_name="search", storage=storage)
    with pytest.warns(UserWarning, match="Heartbeat"):
        t = study.ask({d.path: FloatDistribution(d.low, d.high, log=d.log)
                       for d in s.space.dims})
    t.set_user_attr("worker", "another-machine:4242")
    storage.record_heartbeat(t._trial_id)
    stale = dict(t.params)
    # its heartbeat is fresh: it is in flight elsewhere and counts against the budget
    res = run_search(SHORT, replace(s, n_trials=5), tmp_path, workers=1, progress=False,
                     evaluate_fn=stub(yielding_fast))
    assert len(res.rows) == 4 and stale not in [{k: r[k] for k in s.space.names}
                                                for r in res.rows]
    # an hour without a heartbeat (that machine died): failed, queued again once, evaluated
    with sqlite3.connect(tmp_path / "study.db") as con:
        con.execute("UPDATE trial_heartbeats SET heartbeat = '2000-01-01 00:00:00'")
    res = run_search(SHORT, replace(s, n_trials=5), tmp_path, workers=1, progress=False,
                     evaluate_fn=stub(yielding_fast))
    assert res.computed == 1 and len(res.rows) == 5
    study = optuna.load_study(study_name="search", storage=open_storage("sqlite", tmp_path))
    assert study.trials[t.number].state == optuna.trial.TrialState.FAIL
    retry = [x for x in evaluated_trials(study) if x.params == stale]
    assert len(retry) == 1 and retry[0].system_attrs["failed_trial"] == t.number
    assert counted(study) == 5


# ------------------------------------------------------------------------------------------------
# every trial failed (issue 19, case 9); the success code


def _cfg(**task):
    from omegaconf import OmegaConf

    return OmegaConf.create({"task": {**SEARCH_YAML, "plots": False, **task}, "workers": 1})


def test_a_search_whose_every_trial_failed_exits_1_saying_so(tmp_path, monkeypatch, capsys):
    from cbh_exu.app import runners
    from cbh_exu.evaluate import Evaluation, failed_metrics
    from cbh_exu.studies import search

    def broken(p, robust=None):
        return Evaluation(p, failed_metrics("solver failed at t = 0.1 s"))

    monkeypatch.setattr(search, "evaluate", broken)
    monkeypatch.setenv("CBH_PROGRESS", "0")
    code = runners.run_search(_cfg(n_trials=3, sampler="random"), SHORT, tmp_path / "a")
    out = capsys.readouterr().out.strip().splitlines()
    assert code == 1
    assert len(out) == 1 and "FAILED: every one of its 3 trials failed to run" in out[0]
    assert "solver failed at t = 0.1 s" in out[0]

    calls = []

    def sometimes(p, robust=None):
        calls.append(p)
        return broken(p) if len(calls) == 2 else Evaluation.from_metrics(p, yielding_fast(p))

    monkeypatch.setattr(search, "evaluate", sometimes)
    code = runners.run_search(_cfg(n_trials=3, sampler="random"), SHORT, tmp_path / "b")
    line = capsys.readouterr().out.strip()
    assert code == 0 and "1 failed to run" in line


def test_trials_csv_success_is_the_report_code(tmp_path):
    """1 succeeded, 0 fell or yielded, -1 failed to run (as results.csv of a sweep)."""
    def mixed(p):
        m = yielding_fast(p)
        k = round(p.design.offset_angle * 1e6) % 4
        if k == 1:
            m.update(success=False, fallen=True)
        return m

    s = settings(sampler="random", n_trials=24)
    res = run_search(SHORT, s, tmp_path, workers=1, progress=False, evaluate_fn=stub(mixed))
    rows = read_trials(tmp_path / "trials.csv")
    for r, row in zip(res.rows, rows, strict=True):
        params = {k: r[k] for k in s.space.names}
        m = mixed(s.space.apply(SHORT, params))
        want = -1 if not m["ok"] else (1 if m["success"] else 0)
        assert row["success"] == str(want)
    assert {row["success"] for row in rows} == {"-1", "0", "1"}


# ------------------------------------------------------------------------------------------------
# plots and files


@pytest.mark.slow
def test_plots_are_optunas_with_units_in_one_html_file(tmp_path):
    s = settings(sampler="tpe", n_trials=24, plots=True)
    res = run_search(SHORT, s, tmp_path, workers=1, progress=False,
                     evaluate_fn=stub(yielding_fast))
    names = {p.name for p in tmp_path.iterdir()}
    assert {"search_history.png", "search_parallel.png", "search_importance.png",
            "search_plots.html"} <= names
    assert not [n for n in names if n.endswith(".js")]  # no plotly.min.js beside it
    page = (tmp_path / "search_plots.html").read_text().replace("\\u002f", "/")  # JSON: /
    assert len(page) < 1_000_000 and "cdn.plot.ly" in page
    for label in ("speed [m/s]", "design.thickness [m]", "design.omega [rad/s]",
                  "lift height [mm]", "stress ratio [-]", "peak bending stress [MPa]"):
        assert label in page, label
    assert page.count("Plotly.newPlot") == 3 and set(res.files) >= {"html", "parallel"}


def test_study_files_have_the_mode_of_a_plain_open(tmp_path):
    old = os.umask(0o027)
    try:
        s = settings(sampler="random", n_trials=4)
        run_search(SHORT, s, tmp_path, workers=1, progress=False, config_text="a: 1\n",
                   evaluate_fn=stub(yielding_fast))
    finally:
        os.umask(old)
    for name in ("trials.csv", "config.yaml", "best_design.yaml", "search_summary.json",
                 "conf/design/best.yaml"):
        assert (tmp_path / name).stat().st_mode & 0o777 == 0o640, name


def test_search_settings_refuse_a_bad_mode_in_one_line():
    with pytest.raises(SearchError, match="constraint_mode must be one of constraints, filter"):
        settings_from_task({**SEARCH_YAML, "constraint_mode": "lagrange"}, SHORT)
    assert settings_from_task({**SEARCH_YAML, "constraint_mode": "penalty"},
                              SHORT).constraint_mode == "constraints"


# ------------------------------------------------------------------------------------------------
# determinism: parallel equals serial when results come back out of order


def slow_when_odd(p: HopperParams) -> dict:
    """:func:`yielding_fast` after a pause of 0.3 s for half the designs (by the parity of the
    thickness's nanometres, a pseudo-random choice): on two workers a later trial often
    finishes before an earlier one."""
    if int(p.design.thickness * 1e12) % 2:
        time.sleep(0.3)
    return yielding_fast(p)


@pytest.mark.slow
def test_parallel_equals_serial_when_trials_finish_out_of_order(tmp_path):
    """Each ask must see exactly the trials told before it in a serial run: the pool takes the
    next item after each delivery, not after a batch of buffered ones (TPE, past its 10
    random start-up trials, reads every told trial)."""
    s = settings(sampler="cmaes", n_trials=30, window=3)
    runs = [run_search(SHORT, s, tmp_path / str(w), workers=w, progress=False,
                       evaluate_fn=stub(slow_when_odd)) for w in (1, 2)]
    keys = ["number", "value", *s.space.names]
    assert [[r[k] for k in keys] for r in runs[0].rows] == \
        [[r[k] for k in keys] for r in runs[1].rows]


def test_a_run_folder_with_an_sqlite_study_keeps_it(tmp_path):
    """A folder made when SQLite was the default (study.db, no study.journal) resumes there."""
    s = settings(sampler="random", n_trials=2)
    run_search(SHORT, replace(s, storage="sqlite"), tmp_path, workers=1, progress=False,
               evaluate_fn=stub(yielding_fast))
    res = run_search(SHORT, replace(s, n_trials=3), tmp_path, workers=1, progress=False,
                     evaluate_fn=stub(yielding_fast))
    assert res.computed == 1 and len(res.rows) == 3
    assert not (tmp_path / "study.journal").exists()
