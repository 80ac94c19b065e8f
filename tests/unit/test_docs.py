"""Measured figures live in one place, ``bench/RESULTS.md`` (issue 11).

Docstrings, comments and string texts of ``cbh_exu/**/*.py`` and the text of the configs
``cbh_exu/conf/**/*.yaml`` (their comments and the ``--help`` template) state no percentage and no
speed-up ("1.5x faster"): a measured figure there goes stale the day it is re-measured, so they
point to ``bench/RESULTS.md`` instead. A percentage that is a rule the code enforces or a
definition is allowed only by a named entry of :data:`RULES`.
"""

from __future__ import annotations

import ast
import io
import re
import tokenize
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[2] / "cbh_exu"

#: a percentage: "2.2 %", "-0.08%", "±10 %" (not a format spec like ``{x:.0%}``)
PERCENT = re.compile(r"(?<![\w.%{:])\d+(?:\.\d+)?\s?%")
#: a speed-up or slow-down factor: "~1.5x faster", "5x slower", "1.3× faster"
FACTOR = re.compile(r"\d+(?:\.\d+)?\s?[x×]\s+(?:faster|slower)", re.IGNORECASE)

#: The percentages that are rules or definitions, not measurements: name -> a pattern whose match
#: must cover the percentage. Keep this short; a measured figure goes to bench/RESULTS.md.
RULES: dict[str, re.Pattern[str]] = {
    # issue 6: a speed is accurate when within 1 % of a converged reference (bench/, presets)
    "the 1 % accuracy rule": re.compile(r"\b1 % rule|\bwithin (?:the )?1 %"),
    # the yield strength's definition (params.Design.yield_strength)
    "the 0.2 % offset yield strength": re.compile(r"0\.2 % offset"),
    # metrics.window_start: a run shorter than the speed window is measured over its last 80 %
    "the speed window's last 80 %": re.compile(r"last 80 %"),
    # metrics.gait_metrics: a 1:1 hop lifts once per rotor turn within ±10 %
    "the 1:1 hop's ±10 % per rotor turn": re.compile(r"once per rotor turn \(\+-10 %\)"),
    # conf/task/sensitivity.yaml: the sampled box is ±10 % around the design
    "the sensitivity box ±10 %": re.compile(r"\+-10 % around the design"),
    # params.models: the converged model's rule (issue 17): a median within 3 % of ANCF-32's
    "the converged model's 3 % rule": re.compile(r"within 3 % of ANCF-32"),
    # studies.confirm: a confirmation agrees within 5 % of the confirmed speed (issue 17)
    "a confirmation's 5 %": re.compile(r"5 % of \|confirmed\||\b5 % of the confirmed"),
    # params.validation.MAX_SINKAGE_FRACTION: the bound, and the default's closed-form sinkage
    "the sinkage bound 5 % of the head height": re.compile(
        r"the bound 5 %|1\.4 % of its head height"),
}


def unruled(text: str) -> list[str]:
    """The percentages and speed-up factors in ``text`` that no entry of :data:`RULES` covers."""
    allowed = [m.span() for rule in RULES.values() for m in rule.finditer(text)]
    found = [m for pat in (PERCENT, FACTOR) for m in pat.finditer(text)]
    return [m.group(0) for m in found
            if not any(a <= m.start() and m.end() <= b for a, b in allowed)]


def _format_specs(tree: ast.AST) -> set[int]:
    """ids of the string constants that are f-string format specs (``{x:.0%}``)."""
    return {id(node) for f in ast.walk(tree) if isinstance(f, ast.FormattedValue)
            and f.format_spec is not None for node in ast.walk(f.format_spec)}


def python_texts(path: Path) -> list[tuple[int, str]]:
    """(line, text) of every comment and every string constant (docstrings included) of a module;
    the literal parts of an f-string count, its format specs do not."""
    source = path.read_text(encoding="utf-8")
    tree = ast.parse(source)
    specs = _format_specs(tree)
    out = [(node.lineno, node.value) for node in ast.walk(tree)
           if isinstance(node, ast.Constant) and isinstance(node.value, str)
           and id(node) not in specs]
    out += [(tok.start[0], tok.string)
            for tok in tokenize.generate_tokens(io.StringIO(source).readline)
            if tok.type == tokenize.COMMENT]
    return out


def yaml_texts(path: Path) -> list[tuple[int, str]]:
    """(line, text) of every line of a config (comments, the ``--help`` template)."""
    return list(enumerate(path.read_text(encoding="utf-8").splitlines(), start=1))


def figures_in(paths: list[Path]) -> list[str]:
    """``file:line: figure`` for every unruled percentage or factor in the files' texts."""
    out = []
    for path in paths:
        texts = python_texts(path) if path.suffix == ".py" else yaml_texts(path)
        for line, text in texts:
            out += [f"{path.relative_to(PACKAGE.parent)}:{line}: {fig!r}" for fig in unruled(text)]
    return out


def package_files() -> list[Path]:
    return sorted([*PACKAGE.rglob("*.py"), *(PACKAGE / "conf").rglob("*.yaml")])


def test_the_package_and_its_configs_are_scanned() -> None:
    names = {p.relative_to(PACKAGE).as_posix() for p in package_files()}
    assert {"simulation/run.py", "evaluate.py", "params/groups.py", "conf/config.yaml",
            "conf/sim/fast.yaml"} <= names


def test_no_measured_figure_outside_bench_results() -> None:
    found = figures_in(package_files())
    assert not found, ("measured figures belong in bench/RESULTS.md (with date, commit, machine,"
                       " command); point there instead, or name the rule in RULES:\n"
                       + "\n".join(found))


@pytest.mark.parametrize("text, figures", [
    ("dense LU measured ~35 % slower", ["35 %"]),
    ("the step update is -2.2 % off at 1 ms, event -0.08%", ["2.2 %", "0.08%"]),
    ("bodies (rigid bodies + joints, ~1.5x faster)", ["1.5x faster"]),
    ("sparse LU: 1.3× faster at 16 elements", ["1.3× faster"]),
    ("within 0.24-0.95 % of a reference", ["0.95 %"]),
    ("within 1.5 % of the reference; within 10 %", ["1.5 %", "10 %"]),
    ("fails the 1 % rule; within 1 % of the converged value", []),
    ("0.2 % offset tensile yield strength", []),
    ("runs shorter than 8 s use their last 80 % (window_start)", []),
    ("lifts once per rotor turn (+-10 %) by a median apex", []),
    ("within 2 % of the reference", ["2 %"]),
])
def test_figures_are_found_and_rules_pass(text: str, figures: list[str]) -> None:
    assert unruled(text) == figures


def test_comments_docstrings_and_fstrings_are_read_but_not_format_specs(tmp_path: Path) -> None:
    src = tmp_path / "m.py"
    src.write_text('"""Module: 3 % faster."""\n'
                   "x = 1  # measured 4 % less\n"
                   "def f(a: float) -> str:\n"
                   '    """5x faster."""\n'
                   '    return f"{a:.0%} of 6 % and {a:5.1%}"\n', encoding="utf-8")
    texts = [t for _, t in python_texts(src)]
    found = [fig for t in texts for fig in unruled(t)]
    assert sorted(found) == ["3 %", "4 %", "5x faster", "6 %"]
