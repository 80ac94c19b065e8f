"""Shared settings of the studies' tests (sweeps, stores, searches), in whichever tier they run.

``QUICK``/``BASE`` and :func:`make_cfg`: a sweep's config as the CLI composes it, on short runs;
``SHORT``/:func:`settings`: task=search's shipped settings on short runs (plots off).
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import yaml
from omegaconf import OmegaConf

from cbh_exu.app.config import CONF_DIR
from cbh_exu.params import HopperParams

ROOT = Path(__file__).resolve().parents[2]

# ------------------------------------------------------------------------------------------------
# sweeps and their stores

QUICK = {"sim": {"t_end": 0.3}, "beam": {"n_elements": 8}}
BASE = HopperParams().replace(**QUICK)


def task_cfg(name: str) -> dict:
    return yaml.safe_load((ROOT / "conf" / "task" / f"{name}.yaml").read_text())


def make_cfg(task: str = "size", **top) -> OmegaConf:
    data = {"task": task_cfg(task) if isinstance(task, str) else task, "eps": None, "n": None,
            "workers": 1, "animate": False, **QUICK}
    data.update(top)
    return OmegaConf.create(data)


# ------------------------------------------------------------------------------------------------
# task=search

SHORT = HopperParams().replace(sim={"t_end": 0.3}, beam={"n_elements": 8})
SEARCH_YAML = yaml.safe_load((CONF_DIR / "task" / "search.yaml").read_text())


def settings(**kw):
    """task=search's settings of conf/task/search.yaml on SHORT, plots off, ``kw`` replaced."""
    from cbh_exu.studies.search import settings_from_task  # needs optuna: the callers skip

    s = settings_from_task({**SEARCH_YAML, "plots": False}, SHORT)
    return replace(s, **kw)


def evaluated_trials(study) -> list:
    """The trials of ``study`` that were evaluated (have metrics) and not voided."""
    return [t for t in study.trials if "metrics" in t.user_attrs and "void" not in t.user_attrs]
