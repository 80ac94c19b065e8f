"""One source of parameter facts: the fields' metadata (unit, symbol, doc, bounds) and its views.

The views are checked against the facts, not against copies: the Hydra schema, the validation's
refusals at the bounds, the YAML files under ``conf/`` (their comments state the units), the
design files written by ``write_design`` and the FMU's variables; ``--help`` in
tests/system/test_facts_help.py, the metric table in tests/sim/test_facts_metrics.py.
"""

from __future__ import annotations

import math
import re
from dataclasses import MISSING, fields
from pathlib import Path

import pytest
import yaml

from cbh_exu.app.config import CONF_DIR, DESIGN_UNITS, GROUPS, SCHEMAS, group_to_yaml
from cbh_exu.checks import problems
from cbh_exu.params import FACT_KEY, GROUP_CLASSES, Fact, HopperParams, fmi_unit, parameter_facts

FACTS = parameter_facts()
#: SI units a parameter may have (base units and the products the parameters use), "-" for a
#: dimensionless number; written independently of the package
SI_UNITS = {"-", "m", "s", "kg", "rad", "rad/s", "m/s^2", "N", "N/m", "N s/m", "N m s/rad", "Pa",
            "kg/m^3"}


def _default(f):
    return f.default if f.default is not MISSING else f.default_factory()


def _is_text(f) -> bool:
    return isinstance(_default(f), str)


# ------------------------------------------------------------------------------------------------
# completeness


def test_every_field_has_its_facts():
    assert set(FACTS) == {f"{g}.{f.name}" for g, cls in GROUP_CLASSES.items()
                          for f in fields(cls)}
    assert len(FACTS) > 40
    for key, (f, fact) in FACTS.items():
        assert isinstance(f.metadata.get(FACT_KEY), Fact), key
        assert fact.doc and fact.doc == fact.doc.strip() and "\n" not in fact.doc, key
        if _is_text(f):
            assert fact.unit == "" and fact.bounds is None, key
            assert fact.choices or key == "beam.kind", key  # the kinds: beams/registry.py
        else:
            assert fact.unit in SI_UNITS, (key, fact.unit)


def test_bounds_are_ordered_and_hold_the_defaults():
    for key, (f, fact) in FACTS.items():
        value = _default(f)
        if fact.choices:
            assert value in fact.choices, key
        if fact.bounds is None or value is None:
            continue
        lo, hi = fact.bounds
        if lo is not None and hi is not None:
            assert lo < hi, key
        if lo is not None:
            assert value > lo if fact.above else value >= lo, key
        if hi is not None:
            assert value <= hi, key


def test_schema_fields_carry_the_facts():
    for group, cls in GROUPS.items():
        schema = {f.name: f for f in fields(SCHEMAS[group])}
        for f in fields(cls):
            assert schema[f.name].metadata[FACT_KEY] is f.metadata[FACT_KEY], (group, f.name)


# ------------------------------------------------------------------------------------------------
# validation: the bounds are what problems() refuses

#: groups to change so that a key is validated alone (its shape; rho_inf = 1 needs the tree;
#: mu_stick >= mu_slide)
CONTEXT = {"design.radius": {"design": {"shape": "circle"}},
           "design.total_length": {"design": {"shape": "triangle"}},
           "design.end_x": {"design": {"shape": "triangle"}},
           "design.end_z": {"design": {"shape": "triangle"}},
           "sim.spectral_radius": {"beam": {"formulation": "tree"}},
           "contact.mu_stick": {"contact": {"mu_slide": 0.0}},
           # lateral perturbations: only the spatial robot takes them (the planar one refuses)
           "design.clamp_yaw": {"robot": {"kind": "spatial"}},
           "robot.initial_roll": {"robot": {"kind": "spatial"}}}


def _refused(key: str, value) -> list[str]:
    group, name = key.split(".")
    p = HopperParams().replace(**CONTEXT.get(key, {}))
    return [m for m in problems(p.replace(**{group: {name: value}})) if key in m]


@pytest.mark.parametrize("key", [k for k, (_, fact) in FACTS.items() if fact.bounds])
def test_values_beyond_the_bounds_are_refused_naming_the_key(key):
    f, fact = FACTS[key]
    integer = isinstance(_default(f), int)
    lo, hi = fact.bounds
    for bound, side in ((lo, -1), (hi, +1)):
        if bound is None:
            continue
        step = 1 if integer else max(abs(bound), 1.0) * 1e-6
        outside = bound + side * step
        msg = [m for m in _refused(key, int(outside) if integer else float(outside))
               if m.startswith(f"{key} must be")]
        assert len(msg) == 1, (key, outside, msg)
        if fact.unit not in ("-", "") and key not in ("contact.k_z", "sim.gravity_g"):
            assert f"[{fact.unit}]" in msg[0], msg  # the message states the unit
        at_bound = int(bound) if integer else float(bound)
        if side < 0 and fact.above:  # k_z and g are refused by the physical check, with reasons
            assert _refused(key, at_bound), (key, "bound itself")
        else:
            assert not _refused(key, at_bound), (key, "bound itself")
    if not integer:
        assert _refused(key, math.nan) and _refused(key, "abc"), key


@pytest.mark.parametrize("key", [k for k, (f, fact) in FACTS.items()
                                 if not _is_text(f) and fact.choices])
def test_numeric_choices_are_the_only_values(key):
    _, fact = FACTS[key]
    for value in fact.choices:
        assert not _refused(key, value), (key, value)
    others = {v for c in fact.choices for v in (c - 1, c + 1)} - set(fact.choices)
    for value in others:
        assert _refused(key, value), (key, value)


def test_integers_are_integers():
    for key in ("beam.n_elements", "design.head_n_chords", "sim.newton_max_iter",
                "sim.record_every"):
        assert FACTS[key][1].bounds is not None
        assert _refused(key, float(_default(FACTS[key][0]))), key
        assert _refused(key, True), key


# ------------------------------------------------------------------------------------------------
# YAML files: every key is a field, its comment states the field's unit

UNIT_GROUPS = ("design", "beam", "contact", "sim", "foot", "head", "start", "robot")
KEY_LINE = re.compile(r"^([A-Za-z_]\w*):\s*(.*?)\s*(?:#\s*(.*))?$")


def unit_problems(text: str, group: str, where: str) -> list[str]:
    """Keys of a group file's ``text`` that are no field of ``group`` or whose comment does not
    start with the field's unit in brackets (numbers; text fields may say ``[-]`` or nothing)."""
    cls = GROUPS[group]
    names = {f.name: f for f in fields(cls)}
    out = []
    keys = set(yaml.safe_load(text) or {})
    for line in text.splitlines():
        m = KEY_LINE.match(line)
        if not m or m.group(1) == "defaults":
            continue
        key, comment = m.group(1), (m.group(3) or "").strip()
        if key not in names:
            out.append(f"{where}: {key} is not a field of {cls.__name__}")
            continue
        fact = names[key].metadata[FACT_KEY]
        stated = re.match(r"\[([^\]]*)\]", comment)
        if _is_text(names[key]):
            if stated and stated.group(1) != "-":
                out.append(f"{where}: {key} is text, its comment states [{stated.group(1)}]")
        elif not stated:
            out.append(f"{where}: {key} has no [unit] comment (the facts: [{fact.unit}])")
        elif stated.group(1) != fact.unit:
            out.append(f"{where}: {key} comment [{stated.group(1)}] != facts [{fact.unit}]")
    missing = keys - {"defaults"} - {m.group(1) for ln in text.splitlines()
                                     if (m := KEY_LINE.match(ln))}
    out += [f"{where}: {k} not on a line of its own" for k in sorted(missing)]
    return out


def _group_files() -> list[tuple[str, Path]]:
    return [(g, p) for g in UNIT_GROUPS for p in sorted((CONF_DIR / g).glob("*.yaml"))]


def test_there_are_group_files():
    assert {g for g, _ in _group_files()} == set(UNIT_GROUPS)


@pytest.mark.parametrize("group,path", _group_files(), ids=lambda x: getattr(x, "name", x))
def test_yaml_keys_are_fields_and_comments_state_their_units(group, path):
    assert unit_problems(path.read_text(), group, str(path)) == []


def test_a_wrong_unit_in_a_yaml_comment_is_found():
    text = (CONF_DIR / "design" / "table4_1.yaml").read_text()
    bad = text.replace("depth: 0.1516         # [m]", "depth: 0.1516         # [mm]")
    assert bad != text
    assert unit_problems(bad, "design", "x") == ["x: depth comment [mm] != facts [m]"]
    assert unit_problems("typo: 1  # [m]\n", "design", "x") == [
        "x: typo is not a field of Design"]
    assert unit_problems("depth: 0.1\n", "design", "x") == [
        "x: depth has no [unit] comment (the facts: [m])"]


@pytest.mark.parametrize("group", UNIT_GROUPS)
def test_written_group_files_state_the_units(group):
    text = group_to_yaml(HopperParams(), group)
    assert unit_problems(text, group, "written") == []
    assert yaml.safe_load(text) == {f.name: _plain(getattr(getattr(HopperParams(), group),
                                                           f.name))
                                    for f in fields(GROUPS[group])}


def _plain(v):
    return [list(x) for x in v] if isinstance(v, tuple) else v


def test_design_units_come_from_the_facts():
    assert set(DESIGN_UNITS) == {f.name for f in fields(GROUPS["design"])}
    assert DESIGN_UNITS["omega"].startswith("[rad/s] omega_rot")
    assert DESIGN_UNITS["density"].startswith("[kg/m^3] rho")
    assert "ellipse | circle" in DESIGN_UNITS["shape"]
    from cbh_exu.studies.plots import param_unit

    assert param_unit("design.omega") == "rad/s" and param_unit("design.depth") == "m"


# ------------------------------------------------------------------------------------------------
# FMU variables (the model description's own check, on a built FMU, is in tests/system/test_fmu.py)


def test_fmu_parameter_info_is_the_facts():
    from cbh_exu.fmu.build import (
        PARAMETER_BOUNDS,
        PARAMETER_INFO,
        STRICT_MIN,
        UNIT_DEFINITIONS,
    )

    scalar = {k for k, (f, _) in FACTS.items() if not isinstance(_default(f), tuple)}
    assert set(PARAMETER_INFO) == scalar and "design.points" not in PARAMETER_INFO
    for key, (unit, desc) in PARAMETER_INFO.items():
        fact = FACTS[key][1]
        assert unit == fmi_unit(fact.unit), key
        assert unit == "" or unit in UNIT_DEFINITIONS, key
        assert desc.startswith(fact.doc.split(", null")[0]), key
    assert PARAMETER_INFO["head.gain_k_ctrl"][0] == "N.m.s/rad"
    assert PARAMETER_INFO["design.density"][0] == "kg/m3"
    assert PARAMETER_INFO["sim.spectral_radius"][0] == ""
    assert "0 in the FMU" in PARAMETER_INFO["design.youngs_modulus"][1]
    # the beam kinds are the registry's, named in the FMU's description as in --help
    from cbh_exu.beams.registry import beam_kinds

    assert all(kind in PARAMETER_INFO["beam.kind"][1] for kind in beam_kinds())
    for key in PARAMETER_INFO:
        fact = FACTS[key][1]
        if fact.lower is None and fact.upper is None:
            assert key not in PARAMETER_BOUNDS, key
        else:
            assert PARAMETER_BOUNDS[key] == (fact.lower, fact.upper), key
        assert (key in STRICT_MIN) == fact.above, key
    assert PARAMETER_BOUNDS["contact.points"] == (2, 4)
    assert PARAMETER_BOUNDS["head.direction"] == (-1, 1)
    assert PARAMETER_BOUNDS["sim.spectral_radius"] == (0.0, 1.0)
