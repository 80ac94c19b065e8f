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
