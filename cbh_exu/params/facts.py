"""The facts of a parameter, written once: unit, report symbol, description and bounds.

Each field of the parameter groups (:mod:`cbh_exu.params.groups`) is declared with :func:`param`,
which keeps its default and puts a :class:`Fact` into the dataclass field's ``metadata``. Everything
that shows or checks a parameter reads it from there:

- the validation (:func:`cbh_exu.params.problems`: the ranges and their units in the messages),
- the Hydra schema (:func:`cbh_exu.app.config.schema_for`: the schema fields carry the same
metadata),
- ``python -m cbh_exu --help`` (its parameter table, :func:`help_table`),
- the comments of a written design file and the sweeps' axis labels (``config.DESIGN_UNITS``),
- the FMU's variables (``fmu.build.PARAMETER_INFO``: unit and description; min/max from the
  bounds), in FMI's unit syntax (:func:`fmi_unit`).

Units are written as in the config files and messages: SI, a space between factors
(``N m s/rad``), ``^`` for powers (``kg/m^3``); ``-`` is a dimensionless number, ``""`` a field
that is not a number (a name such as ``design.shape``).
``tests/unit/test_facts.py`` checks that the YAML files under ``conf/`` state the same units.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Iterator
from dataclasses import MISSING, dataclass
from typing import Any

#: the key of a field's metadata that holds its :class:`Fact`
FACT_KEY = "cbh_exu"


@dataclass(frozen=True)
class Fact:
    """What a reader, a check and an importer need to know about one parameter.

    ``bounds`` = (lo, hi) are inclusive (None: that side is open), as FMI's min/max; ``above``
    makes ``lo`` itself invalid (the value must be > lo). ``choices`` lists the allowed values of
    a field that takes a few (strings, or integers such as ``contact.points``).
    """

    unit: str = ""  # SI; "-": a dimensionless number; "": not a number
    symbol: str = ""
    doc: str = ""
    bounds: tuple[float | None, float | None] | None = None
    above: bool = False
    choices: tuple[Any, ...] = ()

    @property
    def unit_tag(self) -> str:
        """The unit as a message or a file comment shows it: ``[m]``, or ``""`` without one."""
        return f"[{self.unit}]" if self.unit else ""

    @property
    def lower(self) -> float | None:
        """The lower bound (of ``bounds``, else of numeric ``choices``), None when open."""
        if self.bounds is not None:
            return self.bounds[0]
        return min(self.choices) if _numeric_choices(self.choices) else None

    @property
    def upper(self) -> float | None:
        """The upper bound (of ``bounds``, else of numeric ``choices``), None when open."""
        if self.bounds is not None:
            return self.bounds[1]
        return max(self.choices) if _numeric_choices(self.choices) else None

    def range_text(self) -> str:
        """The bounds in words: ``> 0``, ``>= 0``, ``in [0, 1]``, ``2 or 4``; "" when unbounded."""
        if self.choices:
            return " or ".join(_num(c) if isinstance(c, (int, float)) else str(c)
                               for c in self.choices)
        lo, hi = self.bounds or (None, None)
        if lo is not None and hi is not None:
            return f"in {'(' if self.above else '['}{_num(lo)}, {_num(hi)}]"
        if lo is not None:
            return f"{'>' if self.above else '>='} {_num(lo)}"
        if hi is not None:
            return f"<= {_num(hi)}"
        return ""


def _numeric_choices(choices: tuple[Any, ...]) -> bool:
    return bool(choices) and all(isinstance(c, (int, float)) and not isinstance(c, bool)
                                 for c in choices)


def _num(value: float) -> str:
    return f"{value:g}"


def param(default: Any = MISSING, *, default_factory: Any = MISSING, unit: str = "",
          symbol: str = "", doc: str = "", bounds: tuple[float | None, float | None] | None = None,
          above: bool = False, choices: tuple[Any, ...] = ()) -> Any:
    """A dataclass field with ``default`` (or ``default_factory``) and its :class:`Fact`."""
    meta = {FACT_KEY: Fact(unit=unit, symbol=symbol, doc=doc, bounds=bounds, above=above,
                           choices=tuple(choices))}
    if default_factory is not MISSING:
        return dataclasses.field(default_factory=default_factory, metadata=meta)
    return dataclasses.field(default=default, metadata=meta)


def fact_of(field: dataclasses.Field) -> Fact:
    """The :class:`Fact` of a dataclass field (an empty one when it has none)."""
    return field.metadata.get(FACT_KEY, Fact())


def field_facts(cls: type) -> Iterator[tuple[dataclasses.Field, Fact]]:
    """``(field, fact)`` of every field of the dataclass ``cls`` (or an instance), in order."""
    for f in dataclasses.fields(cls):
        yield f, fact_of(f)


def fact(cls: type, name: str) -> Fact:
    """The :class:`Fact` of field ``name`` of the dataclass ``cls`` (KeyError when none)."""
    return fact_of(cls.__dataclass_fields__[name])


def fmi_unit(unit: str) -> str:
    """A unit in FMI's syntax (factors joined by ``.``, powers without ``^``): ``N.m.s/rad``;
    ``""`` for a dimensionless number (FMI has no unit for it)."""
    return "" if unit == "-" else unit.replace(" ", ".").replace("^", "")


def range_problem(key: str, value: Any, f: Fact, *, integer: bool = False, lo_ok: bool = False,
                  why: str = "") -> str:
    """The problem of ``value`` for parameter ``key`` with fact ``f``; "" when it is fine.

    Numbers must be finite (and within ``f.bounds``); ``integer`` demands an ``int`` (not a
    bool). ``lo_ok`` accepts the lower bound itself although ``f.above`` excludes it (for a bound
    that :func:`cbh_exu.checks.physical_problems` refuses with its reason). ``why`` is appended
    to the message (after a colon).
    """
    lo, hi = f.bounds or (None, None)
    above = f.above and not lo_ok
    tag = f" {f.unit_tag}" if f.unit not in ("", "-") else ""
    if integer:
        bad = not isinstance(value, int) or isinstance(value, bool) or (
            lo is not None and value < lo) or (hi is not None and value > hi)
        words = "an integer" + (f" {f.range_text()}" if f.bounds else "")
    elif lo is not None and hi is not None:
        bad = not _is_number(value) or not (lo < value if above else lo <= value) or value > hi
        words = f"in [{_num(lo)}, {_num(hi)}]"
    else:
        bad = not _is_number(value) or not math.isfinite(value) or (
            lo is not None and (value <= lo if above else value < lo)) or (
            hi is not None and value > hi)
        rng = (">" if above else ">=") + f" {_num(lo)}" if lo is not None else (
            f"<= {_num(hi)}" if hi is not None else "")
        words = "a finite number" + (f" {rng}" if rng else "")
    if not bad:
        return ""
    return f"{key} must be {words}{tag} (got {value!r})" + (f": {why}" if why else "")


def _is_number(value: Any) -> bool:
    return isinstance(value, (int, float))
