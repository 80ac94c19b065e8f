"""The results store: nothing lost with several writers, nothing mixed, damaged input named.

The expected rows come from the sweep's ε values (written here) and from an old-style
``results.csv`` damaged by hand; concurrent writers are separate processes.
"""

from __future__ import annotations

import csv
import math
import os
import re
import sqlite3
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml
from omegaconf import OmegaConf
from support.processes import reap, start

from cbh_exu.app.collect import collect
from cbh_exu.app.runners import run_sweep as run_from_config
from cbh_exu.app.task_files import load_task
from cbh_exu.params import HopperParams
from cbh_exu.studies.store import DB_NAME, ResultsStore, StoreError
from cbh_exu.studies.sweep import read_table, run_sweep

ROOT = Path(__file__).resolve().parents[2]
QUICK = {"sim": {"t_end": 0.3}, "beam": {"n_elements": 8}}
BASE = HopperParams().replace(**QUICK)
EPS = [0.9, 1.0, 1.1]
ENV = {**{k: v for k, v in os.environ.items() if k not in ("HYDRA_FULL_ERROR",
                                                           "CBH_EXU_FULL_ERROR")},
       "PYTHONPATH": str(ROOT), "MPLBACKEND": "Agg", "CBH_PROGRESS": "0"}


def make_cfg(task: str = "size", **top) -> OmegaConf:
    data = {"task": yaml.safe_load((ROOT / "conf" / "task" / f"{task}.yaml").read_text()),
            "eps": None, "n": None, "workers": 1, "animate": False, **QUICK}
    data.update(top)
    return OmegaConf.create(data)


def csv_rows(path: Path) -> list[dict[str, str]]:
    with path.open(newline="") as fh:
        return list(csv.DictReader(fh))


# ------------------------------------------------------------------------------------------------
# several writers


WRITER = """
import sys
from cbh_exu.studies.store import ResultsStore
folder, lo, hi, name = sys.argv[1], int(sys.argv[2]), int(sys.argv[3]), sys.argv[4]
with ResultsStore(folder, {"kind": "test"}, ["key", "eps", "writer"]) as st:
    for i in range(lo, hi):
        st.add({"key": f"{i:020x}", "eps": i, "writer": name}, "h")
        st.export_csv()
"""


@pytest.mark.slow
def test_two_processes_writing_one_store_keep_every_row_exactly_once(tmp_path):
    procs = [subprocess.Popen([sys.executable, "-c", WRITER, str(tmp_path), lo, hi, name],
                              env=ENV, stderr=subprocess.PIPE, text=True)
             for lo, hi, name in (("0", "120", "a"), ("60", "180", "b"))]
    for p in procs:
        _, err = p.communicate(timeout=300)
        assert p.returncode == 0, err
    rows = csv_rows(tmp_path / "results.csv")
    assert sorted(int(r["eps"]) for r in rows) == list(range(180))
    with sqlite3.connect(tmp_path / DB_NAME) as con:
        assert con.execute("SELECT count(*), count(DISTINCT key) FROM points").fetchone() == (
            180, 180)
    assert not list(tmp_path.glob(".results.csv.*"))  # no temporary export left


@pytest.mark.slow
def test_two_sweeps_into_one_folder_at_once_store_every_point_once(tmp_path):
    run = tmp_path / "run"
    args = [sys.executable, "-m", "cbh_exu", "task=size", "n=11", "workers=1", "sim.t_end=0.5",
            "beam.n_elements=8", f"hydra.run.dir={run}"]
    procs = [start(args, cwd=tmp_path, env=ENV) for _ in range(2)]
    outs = [reap(p, 600) for p in procs]
    assert [o[0] for o in outs] == [0, 0], [o[2][-2000:] for o in outs]
    rows = csv_rows(run / "results.csv")
    np.testing.assert_allclose(sorted(float(r["eps"]) for r in rows), np.linspace(0.8, 1.2, 11))
    assert len({r["key"] for r in rows}) == 11
    computed = [int(re.search(r"\((\d+) computed", o[1]).group(1)) for o in outs]
    assert sum(computed) == 11, computed  # each finished point stored by one of them


# ------------------------------------------------------------------------------------------------
# another config


def test_a_folder_of_another_config_is_refused_before_anything_is_written(tmp_path):
    three = [0.9, 0.95, 1.0]
    assert run_from_config(make_cfg(eps=three), BASE, tmp_path) == 0
    files = ("config.yaml", "results.csv", "best_design.yaml", "conf/design/best.yaml")
    before = {f: (tmp_path / f).read_bytes() for f in files}
    longer = BASE.replace(sim={"t_end": 0.4})
    with pytest.raises(ValueError) as err:
        run_from_config(make_cfg(eps=three, sim={"t_end": 0.4}), longer, tmp_path)
    msg = str(err.value)
    assert "sim.t_end: 0.3 there, 0.4 here" in msg and "hydra.run.dir" in msg, msg
    assert "\n" not in msg
    with pytest.raises(ValueError, match="task.name: 'size' there, 'shape' here"):
        run_from_config(make_cfg("shape", eps=three), BASE, tmp_path)
    assert {f: (tmp_path / f).read_bytes() for f in files} == before
    # the same config with more points resumes
    assert run_from_config(make_cfg(eps=[*three, 1.1]), BASE, tmp_path) == 0
    assert len(read_table(tmp_path / "results.csv")) == 4


@pytest.mark.slow
def test_cli_refuses_to_resume_a_folder_of_another_config(tmp_path):
    run = tmp_path / "run"
    common = [sys.executable, "-m", "cbh_exu", "task=size", "eps=0.9", "beam.n_elements=8",
              f"hydra.run.dir={run}"]
    first = subprocess.run([*common, "sim.t_end=0.3"], env=ENV, cwd=tmp_path,
                           capture_output=True, text=True, timeout=300)
    assert first.returncode == 0, first.stderr
    again = subprocess.run([*common, "sim.t_end=0.4"], env=ENV, cwd=tmp_path,
                           capture_output=True, text=True, timeout=300)
    assert again.returncode == 2
    lines = [ln for ln in again.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith("error: ") and "sim.t_end" in lines[0], lines
    assert yaml.safe_load((run / "config.yaml").read_text())["sim"]["t_end"] == 0.3


# ------------------------------------------------------------------------------------------------
# a folder of an older store


def test_a_store_of_an_older_schema_is_refused_with_its_csv_kept(tmp_path):
    import json
    import sqlite3

    with ResultsStore(tmp_path, {"kind": "test"}, ["key"]) as st:
        st.add({"key": "a", "success": 1, "speed": 0.1}, "h")
        st.export_csv()
    con = sqlite3.connect(tmp_path / DB_NAME)
    con.execute("UPDATE study SET schema = 1")
    con.commit()
    con.close()
    with pytest.raises(StoreError, match="older cbh_exu.*schema 1.*results.csv stays readable"):
        ResultsStore(tmp_path, {"kind": "test"}, ["key"])
    assert read_table(tmp_path / "results.csv")[0]["speed"] == "0.1"
    assert json.loads(json.dumps(read_table(tmp_path / "results.csv")))  # still a plain table


# ------------------------------------------------------------------------------------------------
# the store alone


def test_store_keeps_a_point_once_and_replaces_a_lost_worker_marker(tmp_path):
    with ResultsStore(tmp_path, {"kind": "test"}, ["key", "eps", "reason"]) as st:
        assert st.add({"key": "a", "eps": 1.0, "reason": "worker error X"}, "h", final=False)
        assert st.finished() == {}
        assert st.add({"key": "a", "eps": 1.0, "reason": ""}, "h")
        assert not st.add({"key": "a", "eps": 1.0, "reason": "again"}, "h")
        assert st.finished()["a"]["reason"] == ""
        with pytest.raises(StoreError, match="another config"):
            st.finished({"a": "other hash"})
        st.export_csv()
    assert [r["key"] for r in csv_rows(tmp_path / "results.csv")] == ["a"]
    with pytest.raises(StoreError, match=r"kind: 'test' there, 'other' here"):
        ResultsStore(tmp_path, {"kind": "other"}, ["key"])


def test_a_file_that_is_not_a_database_is_named(tmp_path):
    (tmp_path / DB_NAME).write_bytes(b"not sqlite at all" * 100)
    with pytest.raises(StoreError, match=re.escape(str(tmp_path / DB_NAME))):
        ResultsStore(tmp_path, {"kind": "test"}, ["key"])


# ------------------------------------------------------------------------------------------------
# multirun collection


def test_collect_keeps_jobs_of_different_configs_apart(tmp_path, capsys, caplog):
    for job, t_end in enumerate([0.3, 0.4]):
        p = BASE.replace(sim={"t_end": t_end})
        cfg = make_cfg(eps=0.9, sim={"t_end": t_end})
        assert run_from_config(cfg, p, tmp_path / str(job)) == 0
    capsys.readouterr()
    files = collect(tmp_path)
    rows = read_table(files["results"])
    assert sorted((r["eps"], r["sim.t_end"], r["job"]) for r in rows) == [
        ("0.9", "0.3", "0"), ("0.9", "0.4", "1")]
    assert "differ in sim.t_end" in caplog.text  # a warning of cbh_exu.app.collect
    assert (tmp_path / "speed_vs_eps.png").exists()


def test_collect_reads_old_job_folders_without_a_store(tmp_path):
    for job, e in enumerate([0.9, 1.1]):
        assert run_from_config(make_cfg(eps=e), BASE, tmp_path / str(job)) == 0
        (tmp_path / str(job) / DB_NAME).unlink()
    rows = read_table(collect(tmp_path)["results"])
    assert [(r["eps"], r["job"]) for r in rows] == [("0.9", "0"), ("1.1", "1")]
    assert "sim.t_end" not in rows[0]


def phase_dependent(monkeypatch) -> None:
    """Every start's metrics without physics: speed = depth + cos(rotor phase)."""
    import cbh_exu.evaluate as ev

    def metrics(p, window=None):
        return {"ok": True, "success": True, "wall_time": 0.0, "stress_ratio": 0.1,
                "speed": p.design.depth + math.cos(p.head.initial_angle)}

    monkeypatch.setattr(ev, "simulate", lambda p, **_kw: p)
    monkeypatch.setattr(ev, "compute_metrics", metrics)


def test_a_robust_sweep_scores_its_own_evaluation_and_resumes(tmp_path, monkeypatch):
    phase_dependent(monkeypatch)
    task = load_task("size")
    first = run_sweep(task, BASE, EPS, tmp_path / "a", workers=1, progress=False, plot=False,
                      robust=2)
    # the median of depth + 1 and depth - 1 is the depth of each point
    assert [float(r["speed"]) for r in first.rows] == pytest.approx(
        [BASE.design.depth * e for e in EPS], abs=1e-12)
    assert [r["n_starts"] for r in first.rows] == [2, 2, 2]
    again = run_sweep(task, BASE, EPS, tmp_path / "a", workers=1, progress=False, plot=False,
                      robust=2)
    assert again.computed == 0 and len(again.rows) == 3
    with pytest.raises(StoreError, match="robust"):
        run_sweep(task, BASE, EPS, tmp_path / "a", workers=1, progress=False, plot=False,
                  robust=3)


def test_every_table_codes_success_as_1_0_minus_1(tmp_path):
    """The one CSV writer writes a metrics row's success flag as the tables' one code (issue 21:
    1/0/-1 in results and trials, True/False in the other tables before)."""
    from cbh_exu.evaluate import failed_metrics
    from cbh_exu.studies.store import read_csv, write_csv

    rows = [{"name": "hop", "ok": True, "success": True},
            {"name": "fell", "ok": True, "success": False, "fallen": True},
            {"name": "failed", **failed_metrics("solver diverged")},
            {"name": "coded", "success": -1}]  # already a code: unchanged
    path = write_csv(tmp_path / "t.csv", rows, ["name", "success"])
    assert [r["success"] for r in read_csv(path)] == ["1", "0", "-1", "-1"]
    assert [r["ok"] for r in read_csv(path)] == ["1", "1", "0", ""]
