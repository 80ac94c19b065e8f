"""The fidelity comparison: rows, CSV and plots from compare() / run_from_config()."""

from __future__ import annotations

import csv
import math
from pathlib import Path

import pytest
from omegaconf import OmegaConf

from cbh_exu.app.runners import run_fidelity as run_from_config
from cbh_exu.params import HopperParams
from cbh_exu.studies.fidelity import FIELDS, compare, figures


def test_compare_rows_structure_only() -> None:
    rows = compare(HopperParams(), (8, 16), (8, 16), (4, 8), simulate_runs=False)
    assert [(r["model"], r["n_elements"]) for r in rows] == [
        ("rigid_chain", 8), ("rigid_chain", 16), ("hencky_chain", 8), ("hencky_chain", 16),
        ("ancf", 4), ("ancf", 8)]
    by = {(r["model"], r["n_elements"]): r for r in rows}
    for r in rows:
        assert set(FIELDS) <= set(r)
        assert r["k_zz"] > 0 and 0 < r["f1_hz"] < r["f2_hz"] < r["f3_hz"]
    # the convergent models agree with each other far better than with the report's chain
    f_h, f_a, f_r = (by[("hencky_chain", 16)]["f1_hz"], by[("ancf", 8)]["f1_hz"],
                     by[("rigid_chain", 16)]["f1_hz"])
    assert abs(f_h / f_a - 1) < 0.05
    assert abs(f_r / f_a - 1) > abs(f_h / f_a - 1)


@pytest.mark.slow
def test_run_from_config_writes_csv_and_plots(tmp_path: Path) -> None:
    cfg = OmegaConf.create({"task": {"name": "fidelity", "kind": "fidelity", "rigid_n": [4],
                                     "hencky_n": [4], "ancf_n": [4], "t_end": 0.2,
                                     "simulate": True}})
    assert run_from_config(cfg, HopperParams(), tmp_path) == 0
    with open(tmp_path / "fidelity.csv") as fh:
        rows = list(csv.DictReader(fh))
    assert [r["model"] for r in rows] == ["rigid_chain", "hencky_chain", "ancf"]
    for r in rows:
        assert r["ok"] == "1" and math.isfinite(float(r["speed"]))
        assert float(r["wall_time"]) > 0
    for name in ("stiffness", "frequencies", "speed", "hop_height", "success", "wall_time"):
        assert (tmp_path / f"fidelity_{name}.png").stat().st_size > 1000


# ------------------------------------------------------------------------------------------------
# fidelity settings


@pytest.mark.parametrize("kw,words", [
    ({"rigid_n": [7]}, ["task.rigid_n", "even"]),
    ({"ancf_n": [0]}, ["task.ancf_n", ">= 1"]),
    ({"t_end": -1}, ["task.t_end", "> 0"]),
    ({"hencky_n": 8}, ["task.hencky_n", "list"]),
    ({"rigid_n": [], "hencky_n": [], "ancf_n": []}, ["empty"]),
    ({"t_end": 1000.0}, ["task.rigid_n", "record_every"]),
])
def test_bad_fidelity_settings_are_refused(kw, words) -> None:
    from cbh_exu.studies.fidelity import check_settings

    args = {"rigid_n": [8], "hencky_n": [8], "ancf_n": [4], "t_end": None, **kw}
    with pytest.raises(ValueError) as info:
        check_settings(HopperParams(), args["rigid_n"], args["hencky_n"], args["ancf_n"],
                       args["t_end"])
    msg = str(info.value)
    assert "\n" not in msg
    for w in words:
        assert w in msg, (w, msg)


def test_fidelity_refuses_before_any_work(tmp_path, monkeypatch) -> None:
    from cbh_exu.studies import fidelity

    def boom(*a, **k):
        raise AssertionError("a model was evaluated")

    monkeypatch.setattr(fidelity, "model_row", boom)
    cfg = OmegaConf.create({"task": {"name": "fidelity", "kind": "fidelity", "rigid_n": [7],
                                     "hencky_n": [8], "ancf_n": [4], "t_end": 0.1}})
    with pytest.raises(ValueError, match="task.rigid_n"):
        run_from_config(cfg, HopperParams(), tmp_path / "out")
    assert not (tmp_path / "out").exists()


# ------------------------------------------------------------------------------------------------
# the pictures


def fake_rows() -> list[dict]:
    """Rows with values chosen here (f3 ten times f1; one fallen, one failed run)."""
    rows = []
    for model, ns in (("rigid_chain", (8, 16)), ("hencky_chain", (8, 16)), ("ancf", (4, 8))):
        for i, n in enumerate(ns):
            rows.append({"model": model, "n_elements": n, "k_zz": 100.0 + i, "f1_hz": 1.4 + i,
                         "f2_hz": 4.0 + i, "f3_hz": 28.0 + i, "speed": 0.05 + 0.01 * i,
                         "hop_height_mean": 0.01, "wall_time": 0.1, "success": True,
                         "ok": True})
    for r in rows:
        r["gait"] = "hop_1to1"
    rows[1].update(success=False)  # rigid 16 fell
    rows[2].update(gait="shuffle", speed=0.0002)  # hencky 8 stands nearly still
    rows[4].update(success=False, ok=False, speed=math.nan, gait="undefined")  # ancf 4 failed
    return rows


def texts(fig) -> str:
    out = [fig.get_suptitle()]
    for ax in fig.axes:
        out += [ax.get_title(), ax.get_xlabel(), ax.get_ylabel()]
        out += [t.get_text() for t in ax.get_yticklabels()]
        leg = ax.get_legend()
        if leg:
            out += [t.get_text() for t in leg.get_texts()]
    return "\n".join(out)


def test_every_fidelity_plot_names_the_design_and_its_quantity() -> None:
    figs = figures(fake_rows(), HopperParams().replace(design={"depth": 0.15, "height": 0.3}),
                   t_end=2.0)
    assert set(figs) == {"stiffness", "frequencies", "speed", "hop_height", "success",
                         "wall_time"}
    for name, fig in figs.items():
        text = texts(fig)
        assert "ellipse a/2 = 0.15 m, b = 0.3 m" in text and "19.45 rad/s" in text, name
        assert fig.get_suptitle().split("\n")[0], name  # the quantity as the title
        assert "number of beam elements N" in text, name
    assert "[N/m]" in texts(figs["stiffness"]) and "[m/s]" in texts(figs["speed"])


def test_eigenfrequencies_get_one_labelled_panel_each() -> None:
    fig = figures(fake_rows(), HopperParams())["frequencies"]
    assert [ax.get_ylabel() for ax in fig.axes] == [
        "f1, first [Hz]", "f2, second [Hz]", "f3, third [Hz]"]
    for ax, col in zip(fig.axes, ("f1_hz", "f2_hz", "f3_hz"), strict=True):
        lo, hi = ax.get_ylim()
        values = [r[col] for r in fake_rows()]
        assert lo <= min(values) and max(values) <= hi and hi - lo < 3  # not squashed by f3


def test_success_plot_shows_each_run_as_a_mark_in_its_model_row() -> None:
    fig = figures(fake_rows(), HopperParams())["success"]
    ax = fig.axes[0]
    rows = [t.get_text() for t in ax.get_yticklabels()]
    assert rows == ["rigid chain (the report's)", "Hencky chain", "ANCF cable"]
    marks = [(line.get_xdata()[0], line.get_ydata()[0], line.get_marker(), line.get_mfc())
             for line in ax.get_lines() if len(line.get_xdata())]
    assert len(marks) == 6 and len({(x, y) for x, y, _, _ in marks}) == 6  # none on another
    by = {(x, y): (mk, mfc) for x, y, mk, mfc in marks}
    assert by[(16, 0)][1] == "none" and by[(16, 0)][0] == "v"  # fell: open triangle
    assert by[(4, 2)][0] == "x"  # failed: x
    assert by[(16, 1)][1] not in ("none",)  # a 1:1 hop: filled
    assert by[(8, 1)][1] == "none" and by[(8, 1)][0] == "o"  # a shuffle: open, not a "success"
    legend = texts(fig)
    assert "1:1 hop" in legend and "shuffle" in legend and "fell" in legend
    assert "failed" in legend
