"""Task files: a task by name, as Hydra composes it (the one place that reads ``conf/task/``).

``python -m cbh_exu task=NAME`` composes ``conf/task/NAME.yaml`` into ``cfg.task``. A study that
needs another task by its name (the stages of ``task=optimize``, the optimize and search tasks of
``task=compare_methods``, the stiffness task of ``task=gait_map``) composes it here the same way,
so that what reaches ``cfg.task`` reaches these tasks too:

- inside the running Hydra app (``python -m cbh_exu``, where ``GlobalHydra`` is initialized):
  ``hydra.compose`` on the app's primary config with the app's search path (``--config-dir``/
  ``-cd``, ``hydra.searchpath``: a task file in such a folder is found by its name), the run's own
  overrides except ``task``/``task.*`` (so ``design.omega=20`` reaches a ``${design.omega}``
  interpolation in a task file), then ``task=NAME`` and the caller's overrides
  (``task.n_points=5``; a stage's ``overrides`` list in task=optimize);
- outside it (a test or a notebook calling :func:`cbh_exu.studies.optimize.run_optimize`):
  ``initialize_config_dir`` on :data:`cbh_exu.app.config.CONF_DIR`, the caller's overrides only.

:func:`compose_task` gives the plain mapping, :func:`load_task` the validated
:class:`~cbh_exu.studies.task_spec.TaskSpec` of a sweep task (from a name, a mapping or a
DictConfig).
"""

from __future__ import annotations

import logging
from collections.abc import Mapping, Sequence
from typing import Any

from ..studies.task_spec import TaskError, TaskSpec, task_from_dict
from .config import to_plain

__all__ = ["compose_task", "load_task", "run_overrides", "task_names"]

log = logging.getLogger(__name__)

#: keys of a task=optimize config that :func:`load_task` leaves to its caller
OPTIMIZE_KEYS = ("stages", "rounds", "accept")


def _in_app() -> bool:
    """True inside a Hydra app (or after ``hydra.initialize*``): compose with its search path."""
    from hydra.core.global_hydra import GlobalHydra

    return GlobalHydra.instance().is_initialized()


def run_overrides() -> list[str]:
    """The running job's overrides that are not about the task (none outside a Hydra job).

    ``task=...`` and ``task.*`` name the running task (e.g. task=optimize's ``task.stages``), not
    the one composed; Hydra's own (``hydra.*``) are not the job's.
    """
    from hydra.core.hydra_config import HydraConfig
    from hydra.core.override_parser.overrides_parser import OverridesParser

    if not HydraConfig.initialized():
        return []
    given = [str(o) for o in HydraConfig.get().overrides.task]
    parsed = OverridesParser.create().parse_overrides(given)
    out = []
    for text, o in zip(given, parsed, strict=True):
        key = o.key_or_group
        if key == "task" or key.startswith(("task.", "task/", "hydra.", "hydra/")):
            continue
        out.append(text)
    return out


def _config_name() -> str:
    from hydra.core.hydra_config import HydraConfig

    if HydraConfig.initialized():
        return str(HydraConfig.get().job.config_name or "config")
    return "config"


def _compose_here(name: str, overrides: Sequence[str], config_name: str) -> dict[str, Any]:
    """``cfg.task`` of ``config_name`` with ``task=name`` (GlobalHydra initialized)."""
    from hydra import compose
    from hydra.errors import MissingConfigException

    try:
        cfg = compose(config_name=config_name, overrides=[f"task={name}", *overrides])
    except MissingConfigException as exc:
        if f"task/{name}" not in str(exc):
            raise
        raise TaskError(f"unknown task '{name}' (available: {', '.join(task_names())})"
                        ) from None
    task = to_plain(cfg.get("task"))
    if not isinstance(task, Mapping):
        raise TaskError(f"task '{name}': its file does not hold a mapping of keys")
    return dict(task)


def compose_task(name: str, overrides: Sequence[str] = ()) -> dict[str, Any]:
    """The task file ``name`` as ``cfg.task`` of a run with ``task=name`` (module docstring).

    ``overrides`` are Hydra overrides applied after ``task=name`` (``task.n_points=5``).
    Raises :class:`TaskError` (one line) for an unknown task name.
    """
    if not isinstance(name, str) or not name:
        raise TaskError(f"a task name must be a non-empty string (got {name!r})")
    overrides = [str(o) for o in overrides]
    if _in_app():
        given = run_overrides()
        log.debug("composing task=%s with the app's search path (run overrides %s, then %s)",
                  name, given, overrides)
        return _compose_here(name, [*given, *overrides], _config_name())
    from hydra import initialize_config_dir

    from .config import CONF_DIR, register_configs

    register_configs()
    with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"):
        return _compose_here(name, overrides, "config")


def task_names() -> list[str]:
    """The task files Hydra can find (the app's search path, else :data:`CONF_DIR`'s)."""
    def names() -> list[str]:
        from hydra.core.global_hydra import GlobalHydra

        hydra = GlobalHydra.instance().hydra
        return sorted(hydra.config_loader.get_group_options("task")) if hydra else []

    if _in_app():
        return names()
    from hydra import initialize_config_dir

    from .config import CONF_DIR

    with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"):
        return names()


def load_task(spec: Any, overrides: Sequence[str] = ()) -> TaskSpec:
    """A sweep task from a name (composed, :func:`compose_task`), a mapping or a DictConfig.

    A mapping may carry task=optimize's own keys (:data:`OPTIMIZE_KEYS`); a task file loaded by
    its name is validated as it stands.
    """
    if isinstance(spec, str):
        return task_from_dict(compose_task(spec, overrides))
    if overrides:
        raise TaskError("overrides apply to a task given by its name only")
    return task_from_dict(to_plain(spec), extra_ok=OPTIMIZE_KEYS)
