"""Confirmation of a recommended design (issue 17.3): which model confirms, the agreement rule, the
file and the summary sentence, with stubbed evaluations whose answer is known. The real
confirmation against an independent run: tests/sim/test_confirm_run.py."""

from __future__ import annotations

import json
import math
from dataclasses import dataclass

import pytest

from cbh_exu.evaluate import Evaluation
from cbh_exu.params import HopperParams, Sim
from cbh_exu.params.models import MODELS, apply_model, model_of
from cbh_exu.studies import confirm as cf


@dataclass(frozen=True)
class Answer:
    """An evaluation hook that answers ``speed`` and ``gait`` whatever the design (pickles)."""

    speed: float
    gait: str = "hop_1to1"

    def __call__(self, p: HopperParams, robust: int | None = None) -> Evaluation:
        return Evaluation.from_metrics(p, {"speed": self.speed, "gait": self.gait,
                                           "success": True})


def _report() -> HopperParams:
    return apply_model(HopperParams(sim=Sim(t_end=2.0, dt=2e-3)), "report")


def test_confirming_model_and_numerics():
    p = _report()
    q = cf.confirming_params(p)
    assert model_of(p) == "report" and model_of(q) == "converged"
    assert q.sim == Sim()  # the default numerics, whatever the study used
    assert q.design == p.design and q.head == p.head and q.foot == p.foot
    r = cf.confirming_params(apply_model(p, "converged"))
    assert model_of(r) == "ancf16"
    assert r.beam.kind == MODELS["ancf16"]["beam"]["kind"]


@pytest.mark.parametrize(("study", "confirmed", "gaits", "agrees"), [
    (0.100, 0.100, ("hop_1to1", "hop_1to1"), True),
    (0.104, 0.100, ("hop_1to1", "hop_1to1"), True),     # 4 % < 5 %
    (0.106, 0.100, ("hop_1to1", "hop_1to1"), False),    # 6 % > 5 %
    (0.094, 0.100, ("hop_1to1", "hop_1to1"), False),
    (0.100, 0.100, ("hop_1to1", "hop_2to1"), False),    # same speed, another gait
    (0.0015, 0.0001, ("shuffle", "shuffle"), True),     # both barely move: within 2 mm/s
    (0.0035, 0.0001, ("shuffle", "shuffle"), False),
    (math.nan, 0.1, ("hop_1to1", "hop_1to1"), False),
])
def test_agreement_rule(tmp_path, study, confirmed, gaits, agrees):
    rec = cf.confirm(_report(), {"speed": study, "gait": gaits[0]}, tmp_path,
                     evaluate_fn=Answer(confirmed, gaits[1]))
    assert rec["agrees"] is agrees
    on_disk = json.loads((tmp_path / cf.FILE_NAME).read_text())
    assert on_disk["agrees"] is agrees and on_disk["model"] == "converged"
    assert on_disk["study_model"] == "report"
    if math.isfinite(study):
        assert on_disk["relative_difference"] == pytest.approx((study - confirmed) / confirmed)
    else:
        assert on_disk["speed_study"] is None  # NaN is written as null (strict JSON)
    line = cf.note(rec)
    assert line.startswith("confirmed" if agrees else "NOT CONFIRMED")
    assert "model=converged" in line


def test_disagreement_leads_the_summary(tmp_path):
    rec = cf.confirm(_report(), {"speed": 0.08, "gait": "hop_1to1"}, tmp_path,
                     evaluate_fn=Answer(0.0002, "shuffle"))
    line = cf.note(rec)
    assert line.startswith("NOT CONFIRMED in model=converged")
    assert "0.0002 m/s, shuffle" in line and "0.08 m/s, hop_1to1" in line


def test_rank_correlation_of_the_top(tmp_path):
    designs = [_report().replace(design={"omega": w}) for w in (18.0, 19.0, 20.0, 21.0)]
    # the confirming model reverses the ranking: ρ = -1
    studies = [{"speed": v, "gait": "hop_1to1"} for v in (0.10, 0.09, 0.08, 0.07)]

    @dataclass(frozen=True)
    class ByHeight:
        def __call__(self, p, robust=None):
            return Evaluation.from_metrics(p, {"speed": p.design.omega / 100, "gait": "hop_1to1",
                                               "success": True})

    rec = cf.confirm_many(designs, studies, tmp_path, workers=1, evaluate_fn=ByHeight())
    assert rec["rank_correlation"] == pytest.approx(-1.0)
    assert len(rec["top"]) == 4 and rec["speed"] == pytest.approx(0.18)
    assert "rank correlation of the top 4 -1" in cf.note(rec)
