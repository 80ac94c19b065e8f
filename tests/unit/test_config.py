"""Tests of cbh_exu.app.config: the conf/ tree composes, agrees with params.py and converts."""

from __future__ import annotations

import shutil
from dataclasses import MISSING, fields
from pathlib import Path

import pytest
import yaml
from hydra import compose, initialize_config_dir
from omegaconf import OmegaConf
from omegaconf.errors import ConfigAttributeError, ConfigKeyError, ValidationError

from cbh_exu.app.config import (
    CONF_DIR,
    GROUPS,
    SCHEMAS,
    group_to_yaml,
    params_to_yaml,
    register_configs,
    to_params,
    write_design,
)
from cbh_exu.app.tasks import TASKS
from cbh_exu.params import Design, HopperParams, ParameterError
from cbh_exu.params.models import DEFAULT_MODEL, PRESETS, apply_model, model_of

#: group → default option (conf/config.yaml's defaults list)
DEFAULTS = {"design": "table4_1", "beam": "rigid_chain", "contact": "report", "sim": "default",
            "foot": "report", "head": "report", "start": "report", "robot": "planar", "task":
            "simulate"}
#: (group, key) → value where a default YAML differs from params.py on purpose (none today)
ON_PURPOSE: dict[tuple[str, str], object] = {}

register_configs()


def compose_cfg(overrides: list[str] | None = None, conf_dir: Path = CONF_DIR):
    with initialize_config_dir(config_dir=str(conf_dir), version_base="1.3"):
        return compose("config", overrides=list(overrides or []))


def dataclass_default(cls: type, name: str) -> object:
    f = next(f for f in fields(cls) if f.name == name)
    value = f.default if f.default is not MISSING else f.default_factory()
    return [list(v) for v in value] if isinstance(value, tuple) else value


def yaml_differences(conf_dir: Path) -> list[str]:
    """Where the default option files of ``conf_dir`` disagree with params.py (or miss a key)."""
    out = []
    for group, cls in GROUPS.items():
        data = yaml.safe_load((conf_dir / group / f"{DEFAULTS[group]}.yaml").read_text())
        for f in fields(cls):
            if f.name not in data:
                out.append(f"{group}.{f.name} missing")
                continue
            want = ON_PURPOSE.get((group, f.name), dataclass_default(cls, f.name))
            if data[f.name] != want:
                out.append(f"{group}.{f.name}: yaml {data[f.name]!r} != params {want!r}")
        for key in set(data) - {f.name for f in fields(cls)}:
            out.append(f"{group}.{key} not in params.{cls.__name__}")
    return out


# ------------------------------------------------------------------------------------------------


def test_default_config_is_hopper_params_in_the_converged_model():
    """``python -m cbh_exu`` is the report's robot (HopperParams' defaults) computed in the
    converged model (params.models); ``model=report`` is HopperParams() itself."""
    cfg = compose_cfg()
    assert to_params(cfg) == apply_model(HopperParams(), DEFAULT_MODEL) and cfg.model == "converged"
    assert to_params(compose_cfg(["model=report"])) == HopperParams()
    assert compose_cfg(["model=report"]).model == "report"
    assert cfg.task.name == "simulate" and cfg.task.kind == "simulate"
    assert cfg.eps is None and cfg.n is None and cfg.workers is None and cfg.animate is False
    assert "seed" not in cfg


@pytest.mark.parametrize("name", PRESETS)
def test_the_model_files_select_the_presets_of_params_models(name):
    """conf/model/<name>.yaml and params.models.MODELS are one fact: the composed groups carry
    exactly the preset's values, and a group or key on the command line still overrides."""
    p = to_params(compose_cfg([f"model={name}"]))
    assert p == apply_model(HopperParams(), name) and model_of(p) == name
    assert to_params(compose_cfg([f"model={name}", "beam=ancf"])).beam.kind == "ancf"
    assert to_params(compose_cfg([f"model={name}", "beam.n_elements=32"])).beam.n_elements == 32
    assert to_params(compose_cfg([f"model={name}", "start=physical"])).start.kind == "static"


def test_default_yaml_files_agree_with_params():
    assert yaml_differences(CONF_DIR) == []


def test_disagreeing_yaml_is_detected(tmp_path):
    conf = tmp_path / "conf"
    shutil.copytree(CONF_DIR, conf)
    path = conf / "design" / "table4_1.yaml"
    path.write_text(path.read_text().replace("thickness: 1.1e-3", "thickness: 1.2e-3"))
    assert yaml_differences(conf) == ["design.thickness: yaml 0.0012 != params 0.0011"]
    assert to_params(compose_cfg(conf_dir=conf)) != HopperParams()


def test_schema_is_generated_from_params():
    for group, cls in GROUPS.items():
        schema_fields = {f.name: f for f in fields(SCHEMAS[group])}
        assert list(schema_fields) == [f.name for f in fields(cls)]
        node = OmegaConf.structured(SCHEMAS[group])
        for f in fields(cls):
            assert node[f.name] == dataclass_default(cls, f.name), (group, f.name)


def _options(group: str) -> list[str]:
    return sorted(p.stem for p in (CONF_DIR / group).glob("*.yaml"))


@pytest.mark.parametrize("group,option",
                         [(g, o) for g in (*GROUPS, "task") for o in _options(g)])
def test_every_group_option_composes_and_converts(group, option):
    cfg = compose_cfg([f"{group}={option}"])
    p = to_params(cfg)
    assert isinstance(p, HopperParams)
    if group == "beam":
        assert p.beam.kind == yaml.safe_load(
            (CONF_DIR / "beam" / f"{option}.yaml").read_text())["kind"]
    if group == "task":
        assert cfg.task.kind in TASKS
        assert cfg.task.name == option


def test_beam_kinds_of_the_beam_group():
    kinds = {o: yaml.safe_load((CONF_DIR / "beam" / f"{o}.yaml").read_text())["kind"]
             for o in _options("beam")}
    assert kinds == {"rigid_chain": "rigid_chain", "hencky_chain": "hencky_chain",
                     "ancf": "ancf", "converged": "hencky_chain"}


@pytest.mark.parametrize("override,group,key,value", [
    ("design.thickness=0.001", "design", "thickness", 0.001),
    ("design.depth=0.1", "design", "depth", 0.1),
    ("design.height=0.25", "design", "height", 0.25),
    ("design.width=0.04", "design", "width", 0.04),
    ("design.omega=21", "design", "omega", 21.0),
    ("design.offset_angle=-0.1", "design", "offset_angle", -0.1),
    ("design.shape=circle", "design", "shape", "circle"),
    ("design.material=steel", "design", "material", "steel"),
    ("design.youngs_modulus=70e9", "design", "youngs_modulus", 70e9),
    ("design.points=[[0,0],[0.1,0.3]]", "design", "points", ((0.0, 0.0), (0.1, 0.3))),
    ("beam=rigid_chain", "beam", "kind", "rigid_chain"),
    ("beam.n_elements=8", "beam", "n_elements", 8),
    ("sim.t_end=0.3", "sim", "t_end", 0.3),
    ("sim.dt=5e-4", "sim", "dt", 5e-4),
    ("contact.points=4", "contact", "points", 4),
    ("head.direction=1", "head", "direction", 1),
    ("foot.mass_M=0.1", "foot", "mass_M", 0.1),
])
def test_overrides_land_in_params(override, group, key, value):
    p = to_params(compose_cfg([override]))
    got = getattr(getattr(p, group), key)
    assert got == value and type(got) is type(value)
    others = {g: getattr(p, g) for g in GROUPS if g != group}
    default = apply_model(HopperParams(), DEFAULT_MODEL)
    assert others == {g: getattr(default, g) for g in GROUPS if g != group}


def test_task_group_is_free_form():
    cfg = compose_cfg(["+task.couplings={design.width: 1.0}", "+task.n_points=5",
                       "+task.eps_range=[0.8,1.2]"])
    assert cfg.task.couplings == {"design.width": 1.0}
    assert cfg.task.n_points == 5
    assert list(cfg.task.eps_range) == [0.8, 1.2]


@pytest.mark.parametrize("overrides,key", [
    (["design.thickness=-0.001"], "design.thickness"),
    (["design.depth=0"], "design.depth"),
    (["beam.n_elements=15"], "beam.n_elements"),
    (["design.shape=blob"], "design.shape"),
    (["design.material=wood"], "design.material"),
    (["sim.dt=0"], "sim.dt"),
    (["contact.points=3"], "contact.points"),
])
def test_invalid_values_raise_parameter_error(overrides, key):
    with pytest.raises(ParameterError, match=key.replace(".", r"\.")) as info:
        to_params(compose_cfg(overrides))
    assert "\n" not in str(info.value)


@pytest.mark.parametrize("override,error", [
    ("design.thickness=abc", ValidationError),
    ("beam.n_elements=1.5", ValidationError),
    ("design.typo=1", (ConfigKeyError, ConfigAttributeError)),
    ("typo=1", (ConfigKeyError, ConfigAttributeError)),
])
def test_typed_schema_rejects_bad_overrides(override, error):
    with pytest.raises(Exception) as info:  # noqa: B017 -- Hydra wraps the OmegaConf error
        compose_cfg([override])
    chain = [info.value, info.value.__cause__]
    assert any(isinstance(e, error) for e in chain), chain


def test_to_params_rejects_unknown_key_of_plain_dict():
    with pytest.raises(ParameterError, match=r"design\.typo"):
        to_params({"design": {"typo": 1}})


def test_params_to_yaml_round_trip():
    p = HopperParams().replace(design={"omega": 21.5, "shape": "polyline",
                                       "points": ((0.0, 0.0), (0.05, 0.3))},
                               beam={"n_elements": 8})
    assert to_params(yaml.safe_load(params_to_yaml(p))) == p


def test_write_design_is_selected_by_design_override(tmp_path):
    p = HopperParams().replace(design={"omega": 21.25, "thickness": 1.3e-3, "depth": 0.12,
                                       "points": ((0.0, 0.0), (-0.1, 0.15), (0.0, 0.3))})
    path = write_design(p, tmp_path / "saved", "best")
    assert path == tmp_path / "saved" / "design" / "best.yaml"
    assert "--config-dir" in path.read_text() and "design=best" in path.read_text()
    cfg = compose_cfg([f"hydra.searchpath=[file://{tmp_path / 'saved'}]", "design=best",
                       "beam.n_elements=8"])
    q = to_params(cfg)
    assert q.design == p.design
    assert q.beam.n_elements == 8


def test_write_design_refuses_a_name_of_the_project(tmp_path):
    with pytest.raises(ValueError, match="table4_1"):
        write_design(HopperParams(), tmp_path, "table4_1")
    with pytest.raises(ValueError, match="plain file stem"):
        write_design(HopperParams(), tmp_path, "best.yaml")
    assert not (tmp_path / "design").exists()


def test_group_to_yaml_other_group():
    p = HopperParams().replace(sim={"t_end": 2.0})
    assert yaml.safe_load(group_to_yaml(p, "sim"))["t_end"] == 2.0
    with pytest.raises(ParameterError, match="allowed"):
        group_to_yaml(p, "nope")
    with pytest.raises(TypeError):
        group_to_yaml(Design(), "sim")




def test_top_level_keys_are_one_table():
    """The schema, --help and the CLI's "allowed keys" read TopLevel (issue 21: the README's and
    the help's key lists had drifted)."""
    from dataclasses import fields

    from cbh_exu.app import cli
    from cbh_exu.app.config import TOP_LEVEL_KEYS, ConfigSchema, TopLevel, keys_help

    names = [f.name for f in fields(TopLevel)]
    assert {"eps", "n", "workers", "continuation", "robust", "model", "confirm"} <= set(names)
    text = keys_help()
    for name in names:
        assert f"\n  {name} " in "\n" + text, name
        assert name in ConfigSchema.__dataclass_fields__
    assert set(TOP_LEVEL_KEYS) <= set(cli.TOP_LEVEL_KEYS)
    assert "TWO values are a RANGE" in text and "n=2" in text


def test_two_eps_values_say_they_are_a_range():
    from cbh_exu.studies.task_points import points_note

    line = points_note(["0.8", "1.2"], [0.8, 0.9, 1.0, 1.1, 1.2])
    assert line is not None and "range" in line and "5 points (0.8, 0.9, 1, 1.1, 1.2)" in line
    assert "n=2" in line
    assert points_note("0.8,1.2", [0.8, 1.0, 1.2]) is not None  # the raw string form
    assert points_note([0.8, 1.2], [0.8, 1.2]) is None  # n=2: the two points themselves
    assert points_note([0.8, 1.0, 1.2], [0.8, 1.0, 1.2]) is None
    assert points_note(1.0, [1.0]) is None
