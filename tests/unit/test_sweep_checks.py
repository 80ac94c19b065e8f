"""Sweep runner checks that run no sweep: bad sweeps as one-line errors, unknown task names,
optimize refusing eps, the plots' labels and their gaps at failed points. Sweeps:
tests/sim/test_sweep.py; the CLI: tests/system/test_sweep_cli.py."""

from __future__ import annotations

import numpy as np
import pytest
from support.studies import BASE, make_cfg

import cbh_exu.studies.plots as plots
from cbh_exu.app.runners import run_optimize as run_optimize_from_config
from cbh_exu.app.runners import run_sweep as run_from_config
from cbh_exu.app.task_files import load_task


@pytest.mark.parametrize(("top", "task", "match"), [
    ({"eps": "abc"}, "size", "eps must be a number"),
    ({"eps": [1.2, 0.8]}, "size", "increasing"),
    ({"n": 0}, "size", "n must be an integer >= 1"),
    ({"workers": 0}, "size", "workers"),
    ({}, {"name": "nope"}, "needs couplings"),
])
def test_bad_sweeps_raise_one_line_value_errors(tmp_path, top, task, match):
    with pytest.raises(ValueError, match=match) as err:
        run_from_config(make_cfg(task, **top), BASE, tmp_path)
    assert "\n" not in str(err.value)


def test_unknown_task_name():
    with pytest.raises(ValueError, match="unknown task"):
        load_task("nope")


def test_optimize_from_config_rejects_eps(tmp_path):
    with pytest.raises(ValueError, match="takes no eps"):
        run_optimize_from_config(make_cfg("optimize", eps=1.0), BASE, tmp_path)


# ------------------------------------------------------------------------------------------------
# labels of the plots


def legend_texts(ax) -> list[str]:
    return [t.get_text() for t in ax.get_legend().get_texts()]


def test_plot_labels_name_the_swept_value_with_its_unit_and_what_eps_1_is():
    from cbh_exu.app.outputs import figure

    rows = [{"task": "frequency", "eps": e, "speed": s, "success": "1", "key": str(e)}
            for e, s in [(18.5, 0.01), (19.0, 0.03), (20.0, 0.02)]]
    ax = figure().subplots()
    plots.plot_on(ax, load_task("frequency"), rows)
    assert ax.get_xlabel().startswith("design.omega [rad/s]")
    assert "best: design.omega=19 rad/s" in legend_texts(ax)
    ax = figure().subplots()
    plots.plot_on(ax, load_task("size"), [dict(r, eps=e) for r, e in zip(rows, [0.9, 1, 1.1],
                                                                            strict=True)],
                  base_label=plots.OPTIMIZE_BASE_LABEL)
    assert ax.get_xlabel() == "ε (scale factor, 1 = previous stage's best)"
    assert "best: eps=1" in legend_texts(ax)


def test_failed_points_are_gaps_marked_at_the_axis_not_drawn_at_zero():
    """A failed point (speed NaN) breaks the success line and is marked at the axis bottom."""
    from cbh_exu.app.outputs import figure

    rows = [{"task": "size", "eps": e, "speed": s, "success": c, "key": str(e)}
            for e, s, c in [(0.8, "0.5", "1"), (0.9, "nan", "-1"), (1.0, "0.6", "1"),
                            (1.1, "0.55", "1"), (1.2, "nan", "0")]]
    ax = figure().subplots()
    plots.plot_on(ax, load_task("size"), rows)
    labels = legend_texts(ax)
    assert "failed (-1), no speed (a gap)" in labels, labels
    assert "fell, no speed (marked at the axis)" in labels, labels
    lines = {ln.get_label(): ln for ln in ax.get_lines()}
    # no point is drawn at a speed of 0 in data coordinates (the old plot put NaN speeds there)
    for ln in ax.get_lines():
        if ln.get_transform() == ax.transData and len(ln.get_xdata()) > 0:
            ys = np.asarray(ln.get_ydata(), float)
            assert not np.any(ys[np.isfinite(ys)] == 0.0), ln.get_label()
    # the line of the successes breaks between 0.8 and 1.0 (the failed 0.9), not 1.0 to 1.1
    succ = np.asarray(lines["success"].get_ydata(), float)
    assert np.isnan(succ).tolist() == [False, True, False, False]
    # the failed mark sits on the bottom spine (x in data, y in axes fraction)
    failed = lines["failed (-1), no speed (a gap)"]
    assert list(failed.get_xdata()) == [0.9]
    assert failed.get_transform() == ax.get_xaxis_transform()
    assert float(failed.get_ydata()[0]) == 0.0 and not failed.get_clip_on()
    # the speed axis is not stretched to a made-up 0 by the marks: only the 0 reference line
    lo, hi = ax.get_ylim()
    assert lo < 0.5 and hi > 0.6
