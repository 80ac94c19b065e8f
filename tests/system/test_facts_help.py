"""One source of parameter facts, the ``--help`` view (the CLI in a subprocess): every parameter
with its unit, its meaning, its range and its current value. The other views:
tests/unit/test_facts.py."""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

from cbh_exu.app.config import GROUPS
from cbh_exu.params import parameter_facts

REPO = Path(__file__).resolve().parents[2]
FACTS = parameter_facts()


# ------------------------------------------------------------------------------------------------
# --help


def _help(*overrides: str) -> str:
    env = {k: v for k, v in os.environ.items()
           if k not in ("HYDRA_FULL_ERROR", "CBH_EXU_FULL_ERROR")}
    env["PYTHONPATH"] = str(REPO) + os.pathsep + env.get("PYTHONPATH", "")
    res = subprocess.run([sys.executable, "-m", "cbh_exu", "--help", *overrides],
                         capture_output=True, text=True, timeout=300, cwd=REPO, env=env)
    assert res.returncode == 0, res.stderr
    return res.stdout


def help_rows(text: str) -> dict[str, tuple[str, str]]:
    """``group.field`` → (unit column, the rest, continuation lines joined) of the help table
    (columns: the key from 2, the unit from 27, the meaning from 37)."""
    rows: dict[str, list[str]] = {}
    last = None
    for line in text.splitlines():
        m = re.match(rf"^  ((?:{'|'.join(GROUPS)})\.\w+) +", line)
        if m:
            last = m.group(1)
            rows[last] = [line[27:37].strip(), line[37:].strip()]
        elif last and line.startswith(" " * 37) and line.strip():
            rows[last][1] += " " + line.strip()
        else:
            last = None
    return {k: (u, rest) for k, (u, rest) in rows.items()}


@pytest.mark.slow  # the CLI in a subprocess
def test_help_lists_every_parameter_with_its_unit_and_value():
    rows = help_rows(_help("design.omega=21.5", "contact.points=4"))
    assert set(rows) == set(FACTS)
    for key, (_, fact) in FACTS.items():
        unit, rest = rows[key]
        assert unit == (fact.unit or "--"), key
        assert fact.doc.split(",")[0].split(":")[0] in rest, key
        if fact.symbol:
            assert rest.startswith(fact.symbol) or fact.choices, key
        if fact.bounds:
            assert f"({fact.range_text()})" in rest, key
    assert rows["design.omega"][1].endswith("(now 21.5)")
    assert rows["contact.points"][1].endswith("(now 4)")
    assert rows["design.density"][1].endswith("(now null)")
    assert rows["beam.kind"][1].startswith("rigid_chain|hencky_chain|ancf")
