"""task=search's constraints and search space, without a study: feasibility, scores, Optuna's
constraint values, the space's one-line errors. The studies: tests/sim/test_search.py."""

from __future__ import annotations

import math

import pytest

pytest.importorskip("optuna")
pytest.importorskip("SALib")


from support.studies import SHORT  # noqa: E402

from cbh_exu.studies.constraints import (  # noqa: E402
    PENALTY,
    Constraints,
    canonical_mode,
    constraint_values,
    feasible,
    score,
    violation,
)
from cbh_exu.studies.space import SpaceError, parse_space  # noqa: E402

# ------------------------------------------------------------------------------------------------
# constraints


def test_constraints_reject_a_yielding_design():
    c = Constraints()
    ok = {"ok": True, "success": True, "fallen": False, "yielded": False, "speed": 0.1,
          "stress_ratio": 0.8, "lift_height_median": 0.004, "slide_share": 0.7}
    assert feasible(ok, c) and score(ok, c) == 0.1
    # Optuna's constraint values: <= 0 met; a stress ratio of 0.8 against 1 leaves 0.2 of slack
    assert constraint_values(ok, c) == pytest.approx({"ran": 0.0, "stress_ratio": -0.2})
    yielded = {**ok, "success": False, "yielded": True, "stress_ratio": 1.2, "speed": 0.3}
    assert violation(yielded, c) == pytest.approx(0.2)
    assert constraint_values(yielded, c) == pytest.approx({"ran": 0.0, "stress_ratio": 0.2})
    assert not feasible(yielded, c)
    assert score(yielded, c) == pytest.approx(-PENALTY * 1.2)  # CMA-ES: below any feasible speed
    # a safety factor and the gait limits, each a relative excess
    strict = Constraints(max_stress_ratio=0.5, min_hop_height=0.01, max_slide_share=0.5)
    assert violation(ok, strict) == pytest.approx(0.6 + 0.6 + 0.4)
    assert list(constraint_values(ok, strict)) == strict.names() == [
        "ran", "stress_ratio", "min_hop_height", "max_slide_share"]
    fell = {**ok, "success": False, "fallen": True, "speed": -0.05}
    assert violation(fell, c) == 1.0 and score(fell, c) == pytest.approx(-0.05 - 2 * PENALTY)
    # a run without metrics: every value finite (Optuna refuses NaN constraints)
    failed = {"ok": False, "success": False, "speed": math.nan, "stress_ratio": math.nan}
    assert constraint_values(failed, strict) == {"ran": 1.0, "stress_ratio": 0.0,
                                                 "min_hop_height": 1.0, "max_slide_share": 1.0}
    with pytest.raises(ValueError, match="max_stress_ratio"):
        Constraints(max_stress_ratio=1.5)
    # the old name of the default mode still reads; anything else is refused in one line
    assert canonical_mode("penalty") == "constraints" == canonical_mode("constraints")
    with pytest.raises(ValueError, match="constraint_mode must be one of constraints, filter"):
        canonical_mode("lagrange")


def test_space_errors_are_one_line():
    for spec, msg in [({"design.typo": {"low": 1, "high": 2}}, "not a float parameter"),
                      ({"design.width": {"low": 2, "high": 1}}, "low must be < high"),
                      ({"design.offset_angle": {"low": -1, "high": 1, "log": True}}, "log"),
                      ({"design.width": {"rel": 0.1, "abs": 1}}, "either"),
                      ({"beam.n_elements": {"low": 4, "high": 8}}, "not a float")]:
        with pytest.raises(SpaceError, match=msg) as err:
            parse_space(spec, SHORT)
        assert "\n" not in str(err.value)
    box = parse_space({"design.omega": {"rel": 0.1}, "design.offset_angle": {"abs": 0.05}},
                      SHORT)
    assert [(d.low, d.high) for d in box.dims] == [pytest.approx((17.505, 21.395)),
                                                  (-0.05, 0.05)]
    assert box.at_bounds({"design.omega": 21.39, "design.offset_angle": 0.0}) == {
        "design.omega": "high"}
