"""One real confirmation of a recommended design (issue 17.3): the confirmed speed is that of an
independent run of the same design in the confirming model. The rules on stubbed evaluations:
tests/unit/test_confirm.py."""

from __future__ import annotations

import pytest

from cbh_exu.evaluate import evaluate
from cbh_exu.params import HopperParams, Sim
from cbh_exu.params.models import apply_model
from cbh_exu.studies import confirm as cf


def _report() -> HopperParams:
    return apply_model(HopperParams(sim=Sim(t_end=2.0, dt=2e-3)), "report")


@pytest.mark.slow
def test_confirmation_is_an_independent_run(tmp_path):
    """The confirmed speed is the speed of the design run on its own in the confirming model
    (the converged model: Hencky-24, physical start, default numerics)."""
    p = _report()
    rec = cf.confirm(p, {"speed": 0.0, "gait": "shuffle"}, tmp_path)
    own = evaluate(HopperParams().replace(
        beam={"kind": "hencky_chain", "n_elements": 24},
        start={"kind": "static", "spin_up_time": 0.5}))
    assert rec["speed"] == pytest.approx(own["speed"], rel=1e-12, abs=1e-12)
    assert rec["gait"] == own["gait"]
