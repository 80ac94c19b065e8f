"""Parameters as config files: a group as YAML with its facts as comments, a design file.

The files a study leaves for a later run (``best_design.yaml``, ``conf/design/best.yaml``) and
the run record (``config.yaml``'s parameter part) are YAML of the parameter groups, each key
commented with its unit, report symbol and meaning from its facts (:func:`field_comment`). Pure
YAML: no Hydra here (``python -m cbh_exu --config-dir DIR design=best`` reads them back through
Hydra at the edge, :mod:`cbh_exu.app.config`).
"""

from __future__ import annotations

from dataclasses import fields, is_dataclass
from pathlib import Path
from typing import Any

import yaml

from ..files import atomic_write
from .facts import fact_of
from .groups import GROUP_CLASSES, Design, HopperParams, ParameterError

__all__ = ["DESIGN_UNITS", "PACKAGE_CONF", "field_comment", "group_to_yaml", "params_to_yaml",
           "plain_value", "write_design"]

#: the package's config directory (package data, ``cbh_exu/conf``): Hydra searches it first,
#: so a written design must not take one of its names
PACKAGE_CONF = Path(__file__).resolve().parents[1] / "conf"


def field_comment(f: Any) -> str:
    """The comment of a parameter field in a group file, from its facts: ``[m] a/2, depth ...``.

    Numbers carry their unit in brackets (``[-]`` when dimensionless), text fields their choices.
    """
    fact = fact_of(f)
    text = isinstance(f.default, str)
    tag = fact.unit_tag
    what = f"{fact.symbol}, {fact.doc}" if fact.symbol else fact.doc
    if text and fact.choices:
        what = f"{' | '.join(fact.choices)}: {what}"
    return " ".join(x for x in (tag, what) if x)

#: design key → its comment in a written design file (``[unit] symbol, meaning``), from the facts

DESIGN_UNITS: dict[str, str] = {f.name: field_comment(f) for f in fields(Design)}


def plain_value(value: Any) -> Any:
    """A parameter value as YAML writes it (tuples as lists, dataclasses as dicts)."""
    if isinstance(value, tuple):
        return [plain_value(v) for v in value]
    if is_dataclass(value):
        return {f.name: plain_value(getattr(value, f.name)) for f in fields(value)}
    return value


def params_to_yaml(p: HopperParams) -> str:
    """All parameters as YAML with the config's group names (``design:``, ``beam:``, ...)."""
    return yaml.safe_dump({name: plain_value(getattr(p, name)) for name in GROUP_CLASSES},
                          sort_keys=False, default_flow_style=False)


def group_to_yaml(p: HopperParams | Any, group: str = "design", header: str = "") -> str:
    """One group of ``p`` (or a group dataclass itself) as a config-group file's YAML text."""
    if group not in GROUP_CLASSES:
        raise ParameterError(f"unknown group '{group}' (allowed: {', '.join(GROUP_CLASSES)})")
    node = getattr(p, group) if isinstance(p, HopperParams) else p
    if not isinstance(node, GROUP_CLASSES[group]):
        raise TypeError(f"expected HopperParams or {GROUP_CLASSES[group].__name__},"
                        f" got {type(node)}")
    lines = [f"# {line}".rstrip() for line in header.splitlines()] if header else []
    for f in fields(node):
        value = yaml.safe_dump({f.name: plain_value(getattr(node, f.name))},
                               default_flow_style=True, width=1000).strip()[1:-1]
        comment = field_comment(f)
        lines.append(f"{value}  # {comment}" if comment else value)
    return "\n".join(lines) + "\n"


def write_design(p: HopperParams | Design, config_dir: str | Path, name: str = "best",
                 header: str = "") -> Path:
    """Write ``<config_dir>/design/<name>.yaml``, a design group file a later run selects.

    The later run takes it with one override plus Hydra's extra config directory::

        python -m cbh_exu --config-dir <config_dir> design=<name> [other overrides]

    (``--config-dir``/``-cd`` adds ``config_dir`` to the search path after the project's
    ``conf/``; ``design=<name>`` picks the file; overrides such as ``design.omega=20`` still apply
    on top.) Because the project's ``conf/`` is searched first, ``name`` must not be one of its
    design options (``table4_1``): that one would win. Returns the written file's path.
    """
    config_dir = Path(config_dir)
    if not name or "/" in name or name.endswith(".yaml"):
        raise ValueError(f"design name must be a plain file stem like 'best' (got {name!r})")
    if (PACKAGE_CONF / "design" / f"{name}.yaml").exists():
        raise ValueError(f"design name '{name}' is taken by {PACKAGE_CONF / 'design'}, which"
                         " Hydra searches first; choose another name")
    design = p.design if isinstance(p, HopperParams) else p
    text = group_to_yaml(design, "design", header or
                         f"design written by cbh_exu; run it with:\n"
                         f"  python -m cbh_exu --config-dir {config_dir.resolve()} design={name}")
    path = config_dir / "design" / f"{name}.yaml"
    path.parent.mkdir(parents=True, exist_ok=True)
    return atomic_write(path, text)
