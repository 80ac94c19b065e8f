"""Nothing lost, round two (issue 19), the parts without a run: the resume command's quoting of
plain values, the size limits and their environment switch. The CLI in subprocesses:
tests/system/test_reliability.py; summaries of studies that failed:
tests/sim/test_reliability_summaries.py."""

from __future__ import annotations

from cbh_exu.app import cli

# ------------------------------------------------------------------------------------------------
# the resume command's quoting (case 8)


def test_hydra_quote_leaves_plain_values_plain():
    assert cli.hydra_quote("/tmp/outputs/2026-12-19/10-00-00") == "/tmp/outputs/2026-12-19/10-00-00"
    assert cli.hydra_quote("1.5") == "'1.5'" and cli.hydra_quote("null") == "'null'"
    assert cli.hydra_quote("a b") == "'a b'" and cli.hydra_quote("it's") == '"it\'s"'


# ------------------------------------------------------------------------------------------------
# the size of a run or study (case 6)


def test_the_size_limits_are_lifted_by_the_environment(monkeypatch):
    from cbh_exu.checks import (
        ALLOW_LARGE_ENV,
        MAX_ELEMENTS,
        MAX_RUNS,
        problems,
        runs_problem,
        size_problems,
    )
    from cbh_exu.params import HopperParams

    big = HopperParams().replace(beam={"n_elements": MAX_ELEMENTS + 2})
    long = HopperParams().replace(sim={"dt": 1e-9, "t_end": 1.0})
    monkeypatch.delenv(ALLOW_LARGE_ENV, raising=False)
    assert len(problems(big)) == 1 and "beam.n_elements" in problems(big)[0]
    assert len(problems(long)) == 1 and "1e+09 time steps" in problems(long)[0]
    assert runs_problem(MAX_RUNS + 1, "n") and not runs_problem(MAX_RUNS, "n")
    monkeypatch.setenv(ALLOW_LARGE_ENV, "1")
    assert size_problems(big) == [] and problems(long) == []
    assert not runs_problem(10 * MAX_RUNS, "n")
