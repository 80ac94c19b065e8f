"""The results store of in-process sweeps: a folder of another config refused before anything is
written, collect keeps jobs of different configs apart and reads old job folders, a robust sweep
scores its own evaluation and resumes. Without a run: tests/unit/test_store_rows.py; several
processes: tests/system/test_store_processes.py."""

from __future__ import annotations

import math

import pytest
from support.studies import BASE, make_cfg

from cbh_exu.app.collect import collect
from cbh_exu.app.runners import run_sweep as run_from_config
from cbh_exu.app.task_files import load_task
from cbh_exu.studies.store import DB_NAME, StoreError
from cbh_exu.studies.sweep import read_table, run_sweep

EPS = [0.9, 1.0, 1.1]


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
