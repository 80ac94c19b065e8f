"""Hydra configuration at the edge: typed config schema, config → :class:`HopperParams`, and back.

The schema is **generated** from the dataclasses of :mod:`cbh_exu.params` (one mutable structured
config per parameter group, same field names, same defaults, the same field metadata: the
parameters' facts), so a key that params does not know is rejected by Hydra and a value of the
wrong type ("abc" for a float) is rejected when it is merged. The YAML files under ``conf/``
repeat the defaults with their units and report symbols as documentation;
``tests/unit/test_config.py`` checks their values against params, ``tests/unit/test_facts.py`` their
units against the facts. ``--help``'s parameter table is generated from the facts
(:func:`help_table`, called by the help template through the resolver ``cbh_exu_parameters``).

Config tree (``conf/config.yaml``): groups ``design``, ``beam``, ``contact``, ``sim``, ``foot``,
``head``, ``start`` (↔ ``Design``, ``BeamModel``, ``Contact``, ``Sim``, ``Foot``, ``Head``,
``Start``), a free-form
``task`` group (``name``, ``kind`` and any task-specific keys), and the top-level keys of
:class:`TopLevel` (``eps``, ``n``, ``animate``, ``workers``, ``continuation``, ``robust``,
``model``, ``confirm``: their meanings there, read by the schema and ``--help``).

A saved design (e.g. the best one of a sweep) is a ``design`` group file; see :func:`write_design`.
"""

from __future__ import annotations

import math
import textwrap
import types
import typing
from collections.abc import Mapping
from dataclasses import MISSING, dataclass, field, fields, make_dataclass
from typing import Any, Optional, Union

import yaml
from omegaconf import DictConfig, OmegaConf

from ..checks import validate
from ..params import (
    GROUP_CLASSES,
    HopperParams,
    ParameterError,
    parameter_facts,
)
from ..params.design_files import (  # noqa: F401 -- the config's YAML side, public here
    DESIGN_UNITS,
    PACKAGE_CONF,
    field_comment,
    group_to_yaml,
    params_to_yaml,
    plain_value,
    write_design,
)

#: config group name → parameter dataclass of cbh_exu.params (the fields of HopperParams)
GROUPS: dict[str, type] = dict(GROUP_CLASSES)

#: the config directory: package data (``cbh_exu/conf``; the repository's ``conf/`` links there),
#: so that an installed wheel finds it as an editable checkout does
CONF_DIR = PACKAGE_CONF



# ------------------------------------------------------------------------------------------------
# schema generated from cbh_exu.params


def _schema_type(tp: Any) -> Any:
    """An OmegaConf-supported annotation for a parameter field type."""
    origin = typing.get_origin(tp)
    if origin in (Union, types.UnionType):
        args = [a for a in typing.get_args(tp) if a is not type(None)]
        inner = _schema_type(args[0]) if len(args) == 1 else Any
        return Optional[inner]  # noqa: UP045 -- OmegaConf wants typing.Optional
    if origin is tuple:  # design.points: tuple of (x, z) pairs → list of [x, z] lists
        return list[Any]
    return tp


def _schema_default(f: Any) -> Any:
    meta = f.metadata  # the parameter's facts travel with the schema field
    if f.default is not MISSING:
        value = f.default
    elif f.default_factory is not MISSING:
        value = f.default_factory()
    else:
        return field(default=MISSING, metadata=meta)
    if isinstance(value, tuple):
        items = [list(v) if isinstance(v, tuple) else v for v in value]
        return field(default_factory=lambda items=items: list(items), metadata=meta)
    return field(default=value, metadata=meta)


def schema_for(cls: type) -> type:
    """A mutable structured-config dataclass with the fields, defaults and facts of ``cls``
    (each schema field's ``metadata`` is the parameter's, :func:`cbh_exu.params.fact_of`)."""
    hints = typing.get_type_hints(cls)
    spec = [(f.name, _schema_type(hints[f.name]), _schema_default(f)) for f in fields(cls)]
    return make_dataclass(f"{cls.__name__}Conf", spec)


SCHEMAS: dict[str, type] = {name: schema_for(cls) for name, cls in GROUPS.items()}


def _task_default() -> dict[str, Any]:
    return {"name": "simulate", "kind": "simulate"}


def _key(default: Any = None, doc: str = "", factory: Any = None) -> Any:
    """A top-level key of the config: its default and its meaning (``--help``)."""
    if factory is not None:
        return field(default_factory=factory, metadata={"doc": doc})
    return field(default=default, metadata={"doc": doc})


@dataclass
class TopLevel:
    """The config's top-level keys (besides the parameter groups): the one list of them that the
    schema, ``--help`` (:func:`keys_help`) and the CLI's "allowed keys" message read."""

    eps: Any = _key(None, "sweeps: the coupling factor epsilon [-] (stiffness, size, shape,"
                    " leg_weight: a scale, 1 = the design) or, for frequency and offset_angle,"
                    " the value itself [rad/s, rad]. TWO values are a RANGE of n points"
                    " (eps=0.8,1.2 n=5: 0.8, 0.9, ..., 1.2); three or more are exactly those"
                    " points; just the two ends: eps=0.8,1.2 n=2")
    n: Optional[int] = _key(None, "sweeps: number of points of an eps range [-]"  # noqa: UP045
                            " (null: the task's n_points)")
    animate: bool = _key(False, "task=simulate also writes animation.gif and view.html (an"
                        " interactive animation in the browser)")
    workers: Optional[int] = _key(None, "studies: parallel worker processes [-]"  # noqa: UP045
                                  " (null: all cores)")
    continuation: Optional[str] = _key(  # noqa: UP045
        None, "up|down|both: task=frequency as one run, the state carried from point to point"
        " (the gait's hysteresis)")
    robust: Optional[int] = _key(  # noqa: UP045
        None, "K [-]: sweeps, optimize and the confirmation score each design by the median"
        " speed over K initial rotor phases (null: one run, as the report)")
    model: str = _key("converged", "how the robot is computed: converged (the default: Hencky"
                      " chain of 24, physical start) | report (the report's rigid chain of 16,"
                      " stress-free start); conf/model/, params/models.py")
    confirm: bool = _key(True, "studies re-run their recommended design in the confirming"
                         " model (confirmation.json); false skips it")
    task: Any = _key(doc="what to do: a file of conf/task/ (its name, kind and keys)",
                     factory=_task_default)


#: the top-level keys of the config, in the order of --help
TOP_LEVEL_KEYS: tuple[str, ...] = tuple(f.name for f in fields(TopLevel))


def keys_help(cfg: Any = None) -> str:
    """``--help``'s rows of the top-level keys (:class:`TopLevel`): name, meaning, value now."""
    rows: list[str] = []
    indent = 2 + 24 + 1
    for f in fields(TopLevel):
        value = f.default if f.default is not MISSING else f.default_factory()  # type: ignore[misc]
        if cfg is not None and f.name in cfg:
            value = cfg.get(f.name)
        if f.name == "task" and hasattr(value, "get"):
            value = value.get("name")
        now = f"(now {_now_text(value)})".replace(" ", "\0")
        body = [line.replace("\0", " ") for line in textwrap.wrap(
            f"{f.metadata['doc']} {now}", HELP_WIDTH - indent, break_on_hyphens=False)]
        rows.append(f"  {f.name:<24} {body[0]}")
        rows += [" " * indent + line for line in body[1:]]
    return "\n".join(rows)


# ------------------------------------------------------------------------------------------------


#: the whole typed config (registered as ``base_config``; conf/config.yaml lists it first)
ConfigSchema = make_dataclass(
    "ConfigSchema",
    [(name, schema, field(default_factory=schema)) for name, schema in SCHEMAS.items()],
    bases=(TopLevel,),
)


def register_configs() -> None:
    """Register the schema in Hydra's ConfigStore and the help table's resolver (idempotent;
    call before composing)."""
    from hydra.core.config_store import ConfigStore

    ConfigStore.instance().store(name="base_config", node=ConfigSchema)
    _register_help_resolver()


# ------------------------------------------------------------------------------------------------
# --help: the parameter table, from the facts

#: the OmegaConf resolver the help template (conf/config.yaml) calls: ``${cbh_exu_parameters:}``
HELP_RESOLVER = "cbh_exu_parameters"
#: the resolvers of the top-level keys' rows and of the tasks' rows (``${cbh_exu_keys:}``,
#: ``${cbh_exu_tasks:}``)
KEYS_RESOLVER = "cbh_exu_keys"
TASKS_RESOLVER = "cbh_exu_tasks"
#: width of the help text
HELP_WIDTH = 100


def _now_text(value: Any) -> str:
    """A value as the help shows it: YAML's spelling (``null``, ``true``, ``[[0, 0], ...]``)."""
    if OmegaConf.is_config(value):
        value = OmegaConf.to_container(value, resolve=True)
    if value is None or isinstance(value, (bool, list, tuple)):
        return yaml.safe_dump(plain_value(value), default_flow_style=True, width=1000).strip() \
            .removesuffix("...").strip()
    return str(value)


def help_table(cfg: Any = None) -> str:
    """Every parameter ``group.field`` with its unit, report symbol and meaning, one row each;
    ``(now V)`` is its value in ``cfg`` (a composed config; without one, the default).

    The rows come from the fields' facts (:func:`cbh_exu.params.parameter_facts`); choices of a
    text field are listed, the beam kinds from the registry.
    """
    from ..beams.registry import beam_kinds

    rows: list[str] = []
    indent = 2 + 24 + 1 + 9 + 1
    for key, (f, fact) in parameter_facts().items():
        group, name = key.split(".")
        unit = fact.unit or "--"
        what = f"{fact.symbol}, {fact.doc}" if fact.symbol else fact.doc
        choices = beam_kinds() if key == "beam.kind" else fact.choices
        if choices:
            what = f"{'|'.join(str(c) for c in choices)}: {what}"
        elif fact.bounds is not None:
            what = f"{what} " + f"({fact.range_text()})".replace(" ", "\0")
        node = cfg.get(group) if cfg is not None else None
        value = node.get(name) if node is not None else (
            f.default if f.default is not MISSING else f.default_factory())
        now = f"(now {_now_text(value)})".replace(" ", "\0")  # kept on one line
        body = [line.replace("\0", " ") for line in textwrap.wrap(
            f"{what} {now}", HELP_WIDTH - indent, break_on_hyphens=False)]
        rows.append(f"  {key:<24} {unit:<9} {body[0]}")
        rows += [" " * indent + line for line in body[1:]]
    return "\n".join(rows)


def _help_resolver(*, _root_: Any) -> str:
    return help_table(_root_)


def _keys_resolver(*, _root_: Any) -> str:
    return keys_help(_root_)


def _tasks_resolver() -> str:
    from .tasks import help_text

    return help_text(HELP_WIDTH)


def _register_help_resolver() -> None:
    OmegaConf.register_new_resolver(HELP_RESOLVER, _help_resolver, replace=True)
    OmegaConf.register_new_resolver(KEYS_RESOLVER, _keys_resolver, replace=True)
    OmegaConf.register_new_resolver(TASKS_RESOLVER, _tasks_resolver, replace=True)


_register_help_resolver()  # a help template resolved anywhere (--cfg all --resolve) finds it


# ------------------------------------------------------------------------------------------------
# config → parameters


def to_plain(value: Any) -> Any:
    """``value`` with OmegaConf nodes as plain dicts and lists (interpolations resolved)."""
    return OmegaConf.to_container(value, resolve=True) if OmegaConf.is_config(value) else value


def to_params(cfg: DictConfig | Mapping[str, Any]) -> HopperParams:
    """The validated parameters of a composed config (its groups design, beam, ... sim).

    Groups missing from ``cfg`` take the parameters' defaults. Raises :class:`ParameterError` (one
    line, naming every bad key and its allowed values) for unknown keys or invalid values.
    """
    if isinstance(cfg, DictConfig):
        data = OmegaConf.to_container(cfg, resolve=True)
    else:
        data = dict(cfg)
    groups: dict[str, Any] = {}
    for name in GROUPS:
        node = data.get(name)
        if node is None:
            continue
        if not isinstance(node, Mapping):
            raise ParameterError(f"'{name}' must be a group of keys (got {node!r})")
        groups[name] = dict(node)
    if "design" in groups and groups["design"].get("points") is not None:
        groups["design"]["points"] = _points(groups["design"]["points"])
    try:
        p = HopperParams.from_dict(groups)
    except TypeError as exc:  # a non-keyword value slipped through an untyped config
        raise ParameterError(str(exc)) from exc
    except ParameterError as exc:
        raise ParameterError("; ".join(str(exc).splitlines())) from exc
    return validate(p)


def _points(raw: Any) -> list[list[float]]:
    """``design.points`` checked: a list of [x, z] pairs of finite numbers [m]."""
    def bad() -> ParameterError:
        return ParameterError(f"design.points must be a list of [x, z] pairs of numbers in m,"
                              f" e.g. [[0,0],[-0.1,0.15],[0,0.3]] (got {raw!r})")

    if not isinstance(raw, (list, tuple)):
        raise bad()
    out = []
    for pt in raw:
        if not isinstance(pt, (list, tuple)) or len(pt) != 2 or not all(
                isinstance(c, (int, float)) and not isinstance(c, bool) and math.isfinite(c)
                for c in pt):
            raise bad()
        out.append([float(pt[0]), float(pt[1])])
    return out
