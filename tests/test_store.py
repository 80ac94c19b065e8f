"""The results store: nothing lost with several writers, nothing mixed, damaged input named.

The expected rows come from the sweep's ε values (written here) and from an old-style
``results.csv`` damaged by hand; concurrent writers are separate processes.
"""

from __future__ import annotations

import csv
import logging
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
from processes import reap, start

from cbh_exu.hydra_collect import collect
from cbh_exu.params import HopperParams
from cbh_exu.studies.store import DB_NAME, ResultsStore, StoreError
from cbh_exu.studies.sweep import read_table, run_from_config, run_sweep
from cbh_exu.studies.task_files import load_task

ROOT = Path(__file__).resolve().parent.parent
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
# a results.csv from before the store, damaged by hand


@pytest.fixture(scope="module")
def old_csv(tmp_path_factory) -> bytes:
    """A results.csv as the sweep wrote it before the store (same columns and format)."""
    d = tmp_path_factory.mktemp("old")
    run_sweep(load_task("size"), BASE, EPS, d, workers=1, progress=False, plot=False)
    return (d / "results.csv").read_bytes()


def legacy_folder(tmp_path: Path, data: bytes) -> Path:
    folder = tmp_path / "legacy"
    folder.mkdir()
    (folder / "results.csv").write_bytes(data)
    return folder


def resume(folder: Path):
    return run_sweep(load_task("size"), BASE, EPS, folder, workers=1, progress=False, plot=False)


def damaged_warnings(caplog) -> list[str]:
    return [r.getMessage() for r in caplog.records
            if r.name == "cbh_exu.studies.store" and r.levelno >= logging.WARNING]


def test_an_intact_old_results_csv_is_imported(tmp_path, old_csv):
    folder = legacy_folder(tmp_path, old_csv)
    res = resume(folder)
    assert res.computed == 0 and len(res.rows) == 3
    assert (folder / DB_NAME).exists()


@pytest.mark.parametrize("cut", ["at the end", "then a new line"])
def test_a_row_cut_inside_its_key_is_left_out_with_a_warning(tmp_path, old_csv, cut, caplog):
    data = old_csv.rstrip(b"\r\n")[:-8] + (b"\r\n" if cut == "then a new line" else b"")
    folder = legacy_folder(tmp_path, data)
    res = resume(folder)
    assert res.computed == 1  # that point again, not a fourth row
    rows = read_table(folder / "results.csv")
    assert len(rows) == 3 and len({r["key"] for r in rows}) == 3
    warned = damaged_warnings(caplog)
    assert any("results.csv line 4" in w and "computed again" in w for w in warned), warned
    assert (folder / "results.csv.damaged").read_bytes() == data


def test_a_lost_header_is_restored_and_no_row_is_dropped(tmp_path, old_csv, caplog):
    folder = legacy_folder(tmp_path, old_csv.split(b"\n", 1)[1])
    res = resume(folder)
    assert res.computed == 0 and len(res.rows) == 3
    assert any("header line is lost" in w for w in damaged_warnings(caplog))


def test_invalid_utf8_names_the_file_and_line(tmp_path, old_csv, caplog):
    lines = old_csv.split(b"\n")
    lines[2] = lines[2].replace(b",", b"\xff,", 1)
    folder = legacy_folder(tmp_path, b"\n".join(lines))
    res = resume(folder)
    assert res.computed == 1
    warned = damaged_warnings(caplog)
    assert any(str(folder / "results.csv") in w and "line 3" in w and "UTF-8" in w
               for w in warned), warned


def test_an_old_row_of_another_config_is_refused(tmp_path, old_csv):
    other = tmp_path / "other"
    run_sweep(load_task("size"), BASE.replace(sim={"t_end": 0.4}), [0.95], other, workers=1,
              progress=False, plot=False)
    extra = (other / "results.csv").read_bytes().split(b"\n")[1]
    folder = legacy_folder(tmp_path, old_csv + extra + b"\n")
    with pytest.raises(StoreError, match=r"results\.csv line 5: the row for eps=0\.95 was"
                                         " computed with another config"):
        resume(folder)
    (folder / "results.csv").write_bytes(old_csv)  # the way out: that line removed
    assert resume(folder).computed == 0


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
    assert "differ in sim.t_end" in caplog.text  # a warning of cbh_exu.hydra_collect
    assert (tmp_path / "speed_vs_eps.png").exists()


def test_collect_reads_old_job_folders_without_a_store(tmp_path):
    for job, e in enumerate([0.9, 1.1]):
        assert run_from_config(make_cfg(eps=e), BASE, tmp_path / str(job)) == 0
        (tmp_path / str(job) / DB_NAME).unlink()
    rows = read_table(collect(tmp_path)["results"])
    assert [(r["eps"], r["job"]) for r in rows] == [("0.9", "0"), ("1.1", "1")]
    assert "sim.t_end" not in rows[0]


def phase_dependent_run(p):
    """A stand-in run whose speed is depth ± 1 m/s for rotor phases 0 and π."""
    return {"ok": True, "success": True, "wall_time": 0.0,
            "speed": p.design.depth + math.cos(p.head.initial_angle)}


def test_a_robust_sweep_scores_its_own_evaluation_and_resumes_from_an_old_csv(tmp_path):
    task = load_task("size")
    first = run_sweep(task, BASE, EPS, tmp_path / "a", workers=1, progress=False, plot=False,
                      evaluate_fn=phase_dependent_run, robust=2)
    # the median of depth + 1 and depth - 1 is the depth of each point
    assert [float(r["speed"]) for r in first.rows] == pytest.approx(
        [BASE.design.depth * e for e in EPS], abs=1e-12)
    folder = legacy_folder(tmp_path, (tmp_path / "a" / "results.csv").read_bytes())
    again = run_sweep(task, BASE, EPS, folder, workers=1, progress=False, plot=False,
                      evaluate_fn=phase_dependent_run, robust=2)
    assert again.computed == 0 and len(again.rows) == 3
    with pytest.raises(StoreError, match="robust"):
        run_sweep(task, BASE, EPS, folder, workers=1, progress=False, plot=False,
                  evaluate_fn=phase_dependent_run, robust=3)
