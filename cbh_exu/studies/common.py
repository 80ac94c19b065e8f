"""What the study tasks' CLI adapters share: the task mapping, top-level keys, workers, progress."""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import yaml


class StudyConfigError(ValueError):
    """A study task's config is invalid (one line)."""


def to_plain(value: Any) -> Any:
    """``value`` with OmegaConf nodes as plain dicts and lists (interpolations resolved)."""
    from omegaconf import OmegaConf

    return OmegaConf.to_container(value, resolve=True) if OmegaConf.is_config(value) else value


def cfg_value(cfg: Any, key: str, default: Any = None) -> Any:
    """``cfg[key]`` as a plain value (DictConfig nodes → dicts/lists); ``default`` when absent or
    ``cfg`` is not a mapping."""
    try:
        return to_plain(cfg.get(key, default))
    except AttributeError:
        return default


def task_dict(cfg: Any) -> dict[str, Any]:
    """``cfg.task`` as a plain dict (``cfg`` a DictConfig or a mapping)."""
    task = cfg.get("task") if hasattr(cfg, "get") else None
    return dict(to_plain(task) or {})


def refuse_sweep_keys(cfg: Any, kind: str) -> None:
    """The top-level sweep keys ``eps`` and ``n`` mean nothing to a study: refuse them."""
    for key in ("eps", "n"):
        if hasattr(cfg, "get") and cfg.get(key) is not None:
            raise StudyConfigError(f"task={kind} takes no {key} (a key of the sweep tasks; see"
                                   f" conf/task/{kind}.yaml for this task's keys)")


def workers_of(cfg: Any) -> int | None:
    """The top-level ``workers`` (None = all cores); one-line error for a bad value."""
    w = to_plain(cfg.get("workers")) if hasattr(cfg, "get") else None
    if w is None:
        return None
    if isinstance(w, bool) or not isinstance(w, int) or w < 1:
        raise StudyConfigError(f"workers must be an integer >= 1 or null for all cores"
                               f" (got {w!r})")
    return w


def n_workers(workers: int | None, cap: int) -> int:
    """Processes to start: ``workers`` (None = all cores), at most ``cap``, at least 1."""
    return max(1, min(workers or os.cpu_count() or 1, cap))


def config_text(cfg: Any) -> str | None:
    """The resolved config as YAML (the run folder's ``config.yaml``)."""
    try:
        from omegaconf import OmegaConf

        return OmegaConf.to_yaml(cfg, resolve=True)
    except Exception:  # noqa: BLE001 -- a plain dict
        return yaml.safe_dump(to_plain(cfg), sort_keys=False) if cfg is not None else None


def progress_enabled() -> bool:
    """Progress bars on stderr unless ``CBH_PROGRESS=0``."""
    return os.environ.get("CBH_PROGRESS", "1") != "0"


def write_csv(path: Path, rows: Sequence[Mapping[str, Any]], cols: Sequence[str]) -> Path:
    """A small table as CSV (floats as repr: exact round trip)."""
    import csv

    with path.open("w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(cols), extrasaction="ignore")
        w.writeheader()
        for r in rows:
            w.writerow({k: (repr(v) if isinstance(v, float) else v) for k, v in r.items()})
    return path
