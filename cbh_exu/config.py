"""Hydra configuration at the edge: typed config schema, config → :class:`HopperParams`, and back.

The schema is **generated** from the dataclasses of :mod:`cbh_exu.params` (one mutable structured
config per parameter group, same field names, same defaults), so a key that params.py does not
know is rejected by Hydra and a value of the wrong type ("abc" for a float) is rejected when it is
merged. The YAML files under ``conf/`` repeat the defaults with their units and report symbols as
documentation; ``tests/test_config.py`` checks that they agree with params.py.

Config tree (``conf/config.yaml``): groups ``design``, ``beam``, ``contact``, ``sim``, ``foot``,
``head`` (↔ ``Design``, ``BeamModel``, ``Contact``, ``Sim``, ``Foot``, ``Head``), a free-form
``task`` group (``name``, ``kind`` and any task-specific keys), and the top-level keys ``eps``
(float or list of floats), ``n`` (int), ``animate`` (bool) and ``workers`` (int, null = all cores).

A saved design (e.g. the best one of a sweep) is a ``design`` group file; see :func:`write_design`.
"""

from __future__ import annotations

import math
import types
import typing
from collections.abc import Mapping
from dataclasses import MISSING, dataclass, field, fields, is_dataclass, make_dataclass
from pathlib import Path
from typing import Any, Optional, Union

import yaml
from omegaconf import DictConfig, OmegaConf

from .params import (
    BeamModel,
    Contact,
    Design,
    Foot,
    Head,
    HopperParams,
    ParameterError,
    Sim,
    validate,
)

#: config group name → parameter dataclass of params.py
GROUPS: dict[str, type] = {"design": Design, "beam": BeamModel, "contact": Contact, "sim": Sim,
                           "foot": Foot, "head": Head}

#: the config directory: package data (``cbh_exu/conf``; the repository's ``conf/`` links there),
#: so that an installed wheel finds it as an editable checkout does
CONF_DIR = Path(__file__).resolve().parent / "conf"

#: units of the design keys (the comments of a written design file)
DESIGN_UNITS: dict[str, str] = {
    "shape": "ellipse | circle | ellipse_trim | triangle | polyline",
    "depth": "[m] a/2, horizontal semi-axis of the ellipse",
    "height": "[m] b, full height of the beam shape",
    "thickness": "[m] t, beam thickness",
    "width": "[m] w, beam width (out of plane)",
    "omega": "[rad/s] omega_rot, commanded rotor speed",
    "offset_angle": "[rad] Alpha_offs, beam angle at the foot, + = CCW",
    "material": "aluminium | steel (or set youngs_modulus and density)",
    "youngs_modulus": "[Pa] E, null = the material's",
    "density": "[kg/m^3] rho, null = the material's",
    "yield_strength": "[Pa] sigma_y, null = the material's (stress_ratio, yield check)",
    "radius": "[m] R, shape circle",
    "total_length": "[m] N*l_elem, shapes ellipse_trim / triangle",
    "end_x": "[m] x_trim, shapes ellipse_trim / triangle",
    "end_z": "[m] y_trim, shapes ellipse_trim / triangle",
    "points": "[m] [[x, z], ...], shape polyline",
}


# ------------------------------------------------------------------------------------------------
# schema generated from params.py


def _schema_type(tp: Any) -> Any:
    """An OmegaConf-supported annotation for a params.py field type."""
    origin = typing.get_origin(tp)
    if origin in (Union, types.UnionType):
        args = [a for a in typing.get_args(tp) if a is not type(None)]
        inner = _schema_type(args[0]) if len(args) == 1 else Any
        return Optional[inner]  # noqa: UP045 -- OmegaConf wants typing.Optional
    if origin is tuple:  # design.points: tuple of (x, z) pairs → list of [x, z] lists
        return list[Any]
    return tp


def _schema_default(f: Any) -> Any:
    if f.default is not MISSING:
        value = f.default
    elif f.default_factory is not MISSING:
        value = f.default_factory()
    else:
        return field(default=MISSING)
    if isinstance(value, tuple):
        items = [list(v) if isinstance(v, tuple) else v for v in value]
        return field(default_factory=lambda items=items: list(items))
    return field(default=value)


def schema_for(cls: type) -> type:
    """A mutable structured-config dataclass with the fields and defaults of ``cls``."""
    hints = typing.get_type_hints(cls)
    spec = [(f.name, _schema_type(hints[f.name]), _schema_default(f)) for f in fields(cls)]
    return make_dataclass(f"{cls.__name__}Conf", spec)


SCHEMAS: dict[str, type] = {name: schema_for(cls) for name, cls in GROUPS.items()}


def _task_default() -> dict[str, Any]:
    return {"name": "simulate", "kind": "simulate"}


@dataclass
class _Top:
    eps: Any = None  # float or list of floats (coupling factor ε of sweep tasks)
    n: Optional[int] = None  # noqa: UP045 -- number of points of sweep tasks
    animate: bool = False  # task=simulate also writes animation.gif
    workers: Optional[int] = None  # noqa: UP045 -- parallel workers for sweeps, None = all cores
    # up|down|both: a frequency sweep in one run, the state carried between points
    continuation: Optional[str] = None  # noqa: UP045
    # K: sweeps/optimize score each point by the median speed over K initial rotor phases
    robust: Optional[int] = None  # noqa: UP045
    task: Any = field(default_factory=_task_default)  # free-form: name, kind, task keys


#: the whole typed config (registered as ``base_config``; conf/config.yaml lists it first)
ConfigSchema = make_dataclass(
    "ConfigSchema",
    [(name, schema, field(default_factory=schema)) for name, schema in SCHEMAS.items()],
    bases=(_Top,),
)


def register_configs() -> None:
    """Register the schema in Hydra's ConfigStore (idempotent; call before composing)."""
    from hydra.core.config_store import ConfigStore

    ConfigStore.instance().store(name="base_config", node=ConfigSchema)


# ------------------------------------------------------------------------------------------------
# config → parameters


def to_params(cfg: DictConfig | Mapping[str, Any]) -> HopperParams:
    """The validated parameters of a composed config (its groups design, beam, ... sim).

    Groups missing from ``cfg`` take params.py's defaults. Raises :class:`ParameterError` (one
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


def eps_values(cfg: DictConfig | Mapping[str, Any]) -> list[float] | None:
    """The top-level ``eps`` as a list of floats (None when unset); ValueError naming ``eps``."""
    raw = cfg.get("eps")
    if raw is None:
        return None
    items = list(raw) if isinstance(raw, (list, tuple)) or OmegaConf.is_list(raw) else [raw]
    out = []
    for v in items:
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            raise ParameterError(f"eps must be a number or a list of numbers, e.g. eps=0.8 or"
                                 f" eps=[0.8,1.2] (got {v!r})")
        out.append(float(v))
    return out


# ------------------------------------------------------------------------------------------------
# parameters → YAML


def _plain(value: Any) -> Any:
    if isinstance(value, tuple):
        return [_plain(v) for v in value]
    if is_dataclass(value):
        return {f.name: _plain(getattr(value, f.name)) for f in fields(value)}
    return value


def params_to_yaml(p: HopperParams) -> str:
    """All parameters as YAML with the config's group names (``design:``, ``beam:``, ...)."""
    return yaml.safe_dump({name: _plain(getattr(p, name)) for name in GROUPS},
                          sort_keys=False, default_flow_style=False)


def group_to_yaml(p: HopperParams | Any, group: str = "design", header: str = "") -> str:
    """One group of ``p`` (or a group dataclass itself) as a config-group file's YAML text."""
    if group not in GROUPS:
        raise ParameterError(f"unknown group '{group}' (allowed: {', '.join(GROUPS)})")
    node = getattr(p, group) if isinstance(p, HopperParams) else p
    if not isinstance(node, GROUPS[group]):
        raise TypeError(f"expected HopperParams or {GROUPS[group].__name__}, got {type(node)}")
    lines = [f"# {line}".rstrip() for line in header.splitlines()] if header else []
    units = DESIGN_UNITS if group == "design" else {}
    for f in fields(node):
        value = yaml.safe_dump({f.name: _plain(getattr(node, f.name))},
                               default_flow_style=True, width=1000).strip()[1:-1]
        comment = f"  # {units[f.name]}" if f.name in units else ""
        lines.append(f"{value}{comment}")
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
    if (CONF_DIR / "design" / f"{name}.yaml").exists():
        raise ValueError(f"design name '{name}' is taken by {CONF_DIR / 'design'}, which Hydra"
                         " searches first; choose another name")
    design = p.design if isinstance(p, HopperParams) else p
    text = group_to_yaml(design, "design", header or
                         f"design written by cbh_exu; run it with:\n"
                         f"  python -m cbh_exu --config-dir {config_dir.resolve()} design={name}")
    path = config_dir / "design" / f"{name}.yaml"
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text)
    return path
