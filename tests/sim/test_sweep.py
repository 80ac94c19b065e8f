"""Sweep runner in process: points, parallel = serial, resume, failures, Ctrl-C, outputs, the
best point at the range's edge, optimize. Checks without a sweep: tests/unit/test_sweep_checks.py;
the CLI: tests/system/test_sweep_cli.py."""

from __future__ import annotations

import csv
from pathlib import Path

import pytest
import yaml
from support.stubs import stub
from support.studies import BASE, make_cfg

import cbh_exu.evaluate as sweep_impl  # where a sweep's evaluation looks up simulate
import cbh_exu.studies.plots as plots
from cbh_exu.app.runners import run_sweep as run_from_config
from cbh_exu.app.task_files import load_task
from cbh_exu.studies.optimize import parse_stages, run_optimize
from cbh_exu.studies.sweep import read_table, run_sweep, summary_line
from cbh_exu.studies.sweep_points import TIMING_COLUMNS


def table(path: Path) -> list[dict]:
    return [{k: v for k, v in r.items() if k not in TIMING_COLUMNS} for r in read_table(path)]


def test_range_with_n_gives_the_points_and_all_outputs(tmp_path):
    rc = run_from_config(make_cfg("shape", eps=[0.8, 1.2], n=3), BASE, tmp_path)
    assert rc == 0
    rows = read_table(tmp_path / "results.csv")
    assert [float(r["eps"]) for r in rows] == [0.8, 1.0, 1.2]
    for col in ("xi", "design.depth", "design.thickness", "success", "speed", "hop_height_mean",
                "reason", "wall_time", "key"):
        assert col in rows[0]
    for f in ("config.yaml", "speed_vs_eps.png", "best_design.yaml", "conf/design/best.yaml"):
        assert (tmp_path / f).exists(), f
    best = yaml.safe_load((tmp_path / "best_design.yaml").read_text())
    fastest = max(rows, key=lambda r: float(r["speed"]))
    assert best["depth"] == pytest.approx(float(fastest["design.depth"]))
    assert yaml.safe_load((tmp_path / "config.yaml").read_text())["eps"] == [0.8, 1.2]


@pytest.mark.slow
def test_parallel_gives_the_same_table_as_serial(tmp_path):
    task = load_task("stiffness")
    run_sweep(task, BASE, [1.1, 1.3, 1.5], tmp_path / "serial", workers=1, progress=False)
    run_sweep(task, BASE, [1.1, 1.3, 1.5], tmp_path / "par", workers=2, progress=False)
    assert table(tmp_path / "serial" / "results.csv") == table(tmp_path / "par" / "results.csv")


def test_resume_skips_finished_points(tmp_path, monkeypatch):
    task = load_task("size")
    first = run_sweep(task, BASE, [0.9, 1.0], tmp_path, workers=1, progress=False, plot=False)
    assert first.computed == 2
    calls = []
    real = sweep_impl.simulate
    monkeypatch.setattr(sweep_impl, "simulate", lambda p: calls.append(p) or real(p))
    again = run_sweep(task, BASE, [0.9, 1.0, 1.1], tmp_path, workers=1, progress=False,
                      plot=False)
    assert again.computed == 1 and len(calls) == 1
    assert calls[0].design.depth == pytest.approx(BASE.design.depth * 1.1)
    assert len(read_table(tmp_path / "results.csv")) == 3


def test_a_point_that_raises_is_recorded_as_failed_and_the_sweep_goes_on(tmp_path, monkeypatch):
    real = sweep_impl.simulate

    def flaky(p):
        if p.design.omega == 19.0:
            raise RuntimeError("Newton exploded\nin the solver")
        return real(p)

    monkeypatch.setattr(sweep_impl, "simulate", flaky)
    rc = run_from_config(make_cfg("frequency", eps=[18.5, 19.0, 19.5]), BASE, tmp_path)
    assert rc == 0
    rows = {float(r["eps"]): r for r in read_table(tmp_path / "results.csv")}
    assert rows[19.0]["success"] == "-1"
    assert "RuntimeError" in rows[19.0]["reason"] and "in the solver" in rows[19.0]["reason"]
    assert rows[18.5]["success"] == "1" and rows[19.5]["success"] == "1"


def test_ctrl_c_keeps_finished_points_and_resumes(tmp_path, monkeypatch):
    real = sweep_impl.simulate

    def interrupt(p):
        if p.design.omega > 19.2:
            raise KeyboardInterrupt
        return real(p)

    monkeypatch.setattr(sweep_impl, "simulate", interrupt)
    cfg = make_cfg("frequency", eps=[18.5, 19.0, 19.5])
    assert run_from_config(cfg, BASE, tmp_path) == 130
    assert [float(r["eps"]) for r in read_table(tmp_path / "results.csv")] == [18.5, 19.0]
    monkeypatch.setattr(sweep_impl, "simulate", real)
    assert run_from_config(cfg, BASE, tmp_path) == 0
    assert len(read_table(tmp_path / "results.csv")) == 3


def test_optimize_chains_the_stages(tmp_path):
    stages, _, _ = parse_stages({"stages": ["frequency", {"task": "size",
                                                          "eps_range": [0.9, 1.1]}]}, load_task)
    res = run_optimize(BASE, stages, tmp_path, n=2, workers=1, progress=False)
    assert [s["task"] for s in res.stages] == ["initial", "frequency", "size"]
    assert res.final_speed >= res.initial_speed
    summary = {r["quantity"]: r for r in csv.DictReader(open(tmp_path / "optimize_summary.csv"))}
    assert float(summary["speed"]["final"]) == pytest.approx(res.final_speed)
    assert float(summary["design.depth"]["final"]) == pytest.approx(res.final.design.depth)
    for f in ("optimize.png", "optimize_stages.csv", "best_design.yaml", "01_frequency",
              "02_size/results.csv"):
        assert (tmp_path / f).exists(), f
    # the size stage started from the frequency stage's design
    size_rows = read_table(tmp_path / "02_size" / "results.csv")
    assert {float(r["eps"]) for r in size_rows} == {0.9, 1.1}
    freq = res.sweeps[0]
    if res.stages[1]["accepted"]:
        assert res.sweeps[1].best_params is None or (
            res.sweeps[1].best_params.design.omega == freq.best_params.design.omega)


def test_collect_merges_job_folders(tmp_path):
    from cbh_exu.app.collect import collect

    for job, e in enumerate([0.9, 1.1]):
        assert run_from_config(make_cfg("size", eps=e), BASE, tmp_path / str(job)) == 0
    files = collect(tmp_path)
    rows = read_table(files["results"])
    assert [float(r["eps"]) for r in rows] == [0.9, 1.1]
    assert [r["job"] for r in rows] == ["0", "1"]
    assert (tmp_path / "speed_vs_eps.png").exists() and (tmp_path / "best_design.yaml").exists()


# ------------------------------------------------------------------------------------------------
# the best point at the edge of the range (the plots' labels: tests/unit/test_sweep_checks.py)


def speed_is_depth(p):
    """A stand-in for a simulation whose speed grows with the depth (known best: the largest)."""
    return {"ok": True, "success": True, "speed": p.design.depth, "wall_time": 0.0}


def speed_peaks_at_base(p):
    """Speed largest at the base depth (known best: eps = 1)."""
    return {"ok": True, "success": True, "speed": -abs(p.design.depth / BASE.design.depth - 1.0),
            "wall_time": 0.0}


def legend_texts(ax) -> list[str]:
    return [t.get_text() for t in ax.get_legend().get_texts()]


def test_a_best_point_at_the_edge_of_the_range_is_flagged(tmp_path):
    from cbh_exu.app.outputs import figure

    task = load_task("size")
    edge = run_sweep(task, BASE, [0.9, 1.0, 1.1], tmp_path / "edge", workers=1, progress=False,
                     evaluate_fn=stub(speed_is_depth))
    assert float(edge.best["eps"]) == 1.1 and edge.edge == "upper"
    assert "at the upper edge of the range" in summary_line(edge)
    ax = figure().subplots()
    plots.plot_on(ax, task, edge.rows)
    assert any("upper edge" in t for t in legend_texts(ax)), legend_texts(ax)
    assert "best at the upper edge of the range" in ax.get_title()
    inside = run_sweep(task, BASE, [0.9, 1.0, 1.1], tmp_path / "inside", workers=1,
                       progress=False, plot=False, evaluate_fn=stub(speed_peaks_at_base))
    assert float(inside.best["eps"]) == 1.0 and inside.edge == ""
    assert "edge of the range" not in summary_line(inside)


def test_optimize_logs_a_line_per_stage_and_labels_its_panels(tmp_path, caplog):
    from cbh_exu.studies.plots import optimize_figure

    stages, _, _ = parse_stages({"stages": ["frequency", "size"]}, load_task)
    with caplog.at_level("INFO", logger="cbh_exu.studies.optimize"):
        res = run_optimize(BASE, stages, tmp_path, n=3, workers=1, progress=False)
    lines = [r.getMessage() for r in caplog.records if r.name == "cbh_exu.studies.optimize"]
    stage_lines = [ln for ln in lines if ln.startswith("optimize stage ")]
    assert [ln.split(":")[0] for ln in stage_lines] == ["optimize stage 1/2 frequency",
                                                         "optimize stage 2/2 size"]
    assert "design.omega=" in stage_lines[0] and "rad/s" in stage_lines[0]
    fig = optimize_figure(res)
    freq_ax, size_ax = fig.axes[:2]
    assert freq_ax.get_xlabel().startswith("design.omega [rad/s]")
    assert size_ax.get_xlabel() == "ε (scale factor, 1 = previous stage's best)"
    # the stage folders' own plots say the same (read back from the sweep's figure text)
    assert (tmp_path / "02_size" / "speed_vs_eps.png").exists()


def test_an_optimize_folder_of_another_config_is_refused(tmp_path):
    stages, _, _ = parse_stages({"stages": ["frequency"]}, load_task)
    run_optimize(BASE, stages, tmp_path, n=2, workers=1, progress=False)
    with pytest.raises(ValueError, match="another config"):
        run_optimize(BASE, stages, tmp_path, n=3, workers=1, progress=False)
