"""One source of parameter facts, the metric table's view: every metric of a run (and of a failed
one) is in ``METRICS``, whose units feed the printed table. The other
views: tests/unit/test_facts.py."""

from __future__ import annotations

import re

from cbh_exu.analysis.metrics import compute_metrics
from cbh_exu.params import HopperParams

# ------------------------------------------------------------------------------------------------
# metrics


def test_metric_table_covers_every_metric_and_feeds_the_units():
    from cbh_exu.analysis.metrics import METRICS
    from cbh_exu.app.outputs import METRIC_UNITS, format_metrics
    from cbh_exu.simulation import simulate

    p = HopperParams().replace(sim={"t_end": 0.2}, beam={"n_elements": 4})
    res = simulate(p)
    assert res.ok
    assert set(compute_metrics(res)) <= set(METRICS), set(compute_metrics(res)) - set(METRICS)
    failed = simulate(p.replace(sim={"newton_max_iter": 1, "dt": 0.05}))
    assert set(compute_metrics(failed)) <= set(METRICS)
    for key, (unit, meaning) in METRICS.items():
        assert meaning, key
        assert METRIC_UNITS.get(key, "") == unit
    assert METRIC_UNITS["speed"] == "m/s" and METRIC_UNITS["hop_frequency"] == "Hz"
    table = format_metrics(compute_metrics(res))
    assert re.search(r"speed\s+\S+ m/s", table) and re.search(r"wall_time\s+\S+ s", table)
