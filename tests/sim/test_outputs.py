"""The pictures of a single run name the design, the quantity with its unit and every mark."""

from __future__ import annotations

import functools

import numpy as np
import pytest

from cbh_exu.app.outputs import animation_figure, design_label, summary_figure
from cbh_exu.params import HopperParams
from cbh_exu.simulation import Result, simulate

FOOT_HALF = 0.5 * 0.275  # Table 2.2: L_foot = 0.275 m, the beam clamped at its middle


@functools.cache
def run(points: int = 2) -> Result:
    return simulate(HopperParams().replace(design={"omega": 20.0}, contact={"points": points},
                                           sim={"t_end": 0.3}))


def test_design_label_names_the_design_in_si_units() -> None:
    label = design_label(HopperParams().replace(design={"depth": 0.15, "height": 0.3}))
    for word in ("ellipse a/2 = 0.15 m", "b = 0.3 m", "t = 1.1 mm", "w = 30 mm", "aluminium",
                 "ω = 19.45 rad/s", "rigid_chain N = 16"):
        assert word in label, (word, label)
    assert "\n" not in label
    circle = design_label(HopperParams().replace(design={"shape": "circle", "radius": 0.2,
                                                         "offset_angle": 0.05}))
    assert "circle R = 0.2 m" in circle and "offset 0.05 rad" in circle


@pytest.mark.parametrize("points,rows", [
    (2, ["back edge", "front edge"]),
    (4, ["back edge corner 1", "back edge corner 2", "front edge corner 1",
         "front edge corner 2"]),
])
def test_summary_contact_rows_name_the_foot_edge(points: int, rows: list[str]) -> None:
    res = run(points)
    # the recorded contact points: back (x < 0 on the foot) first
    assert [np.sign(pt.local_x) for pt in res.robot.points] == [-1] * (points // 2) + [1] * (
        points // 2)
    fig = summary_figure(res)
    ax = fig.axes[2]
    ticks = [t.get_text() for t in ax.get_yticklabels()]
    assert ticks == [f"{r}: {s}" for r in rows for s in ("air", "stick", "slide")]
    assert f"back edge x = {-FOOT_HALF:.3g} m" in ax.get_ylabel()
    assert f"front edge x = {FOOT_HALF:.3g} m" in ax.get_ylabel()


def test_summary_title_names_the_design_and_the_speed_window() -> None:
    res = run()
    title = summary_figure(res).get_suptitle()
    assert design_label(res.params) in title
    assert "m/s" in title and "t = 0.06 to 0.3 s" in title  # the last 80 % of a 0.3 s run
    for ax in summary_figure(res).axes:
        assert "[" in ax.get_ylabel() or "contact state" in ax.get_ylabel()


def test_animation_has_a_title_and_a_legend_for_every_mark() -> None:
    res = run()
    fig, draw, frames = animation_figure(res)
    assert len(frames) >= 4
    draw(frames[-1])
    title = fig.axes[0].get_title().replace("\n", " ")
    assert design_label(res.params) in title
    legend = [t.get_text() for t in fig.legends[0].get_texts()]
    for mark in ("head", "rotor mass", "beam", "foot plate", "ground"):
        assert any(mark in entry for entry in legend), (mark, legend)
    assert fig.axes[0].get_xlabel() == "x [m]" and fig.axes[0].get_ylabel() == "z [m]"


def test_view_html_is_the_run_frame_by_frame(tmp_path) -> None:
    """view.html (animate=true): one frame per 1/25 s of the run, each frame's foot plate at the
    recorded foot position (the plate's ends ± L/2 about its middle, Table 2.2), units on the
    axes, a legend entry for every mark, plotly.js from the CDN (no 4.8 MB copy)."""
    pytest.importorskip("plotly")
    import json
    import re

    from cbh_exu.app.outputs import series, write_view

    res = run()
    path = write_view(res, tmp_path / "view.html")
    html = path.read_text()
    assert "cdn.plot.ly" in html and len(html) < 1_000_000
    spec = json.loads(re.search(r"Plotly\.newPlot\(\s*\"[^\"]+\",\s*(\[.*?\]),\s*(\{.*?\}),"
                                r"\s*(\{.*?\})\s*\)", html, re.S).group(1))
    names = [tr["name"] for tr in spec]
    for mark in ("ground", "beam", "foot plate", "head", "rotor mass"):
        assert any(mark in n for n in names), (mark, names)
    frames = json.loads(re.search(
        r"\.then\(function\(\)\{\s*Plotly\.addFrames\([^,]+,\s*(\[.*?\])\);", html,
        re.S).group(1))
    t = res.trajectory.t
    step = round(1.0 / (25 * float(np.median(np.diff(t)))))
    assert len(frames) == len(range(0, len(t), step))
    k = len(frames) - 1
    foot_x = series(res)["foot_x"][k * step]  # the recorded signal (trajectory.csv's column)
    xs = frames[k]["data"][1]["x"]  # trace 1 of a frame: the foot plate
    assert 0.5 * (xs[0] + xs[1]) == pytest.approx(float(foot_x), abs=2e-5)
    assert abs(xs[1] - xs[0]) == pytest.approx(2 * FOOT_HALF, abs=0.02)
    assert float(frames[k]["name"]) == pytest.approx(t[k * step], abs=0.006)
    assert "x [m]" in html and "z [m]" in html
