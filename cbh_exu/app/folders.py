"""A run folder belongs to one task and config: who owns a folder, and may this run write there?

A run writes its files into Hydra's run folder (``hydra.run.dir``; ``outputs/DATE/TIME`` by
default). Running another task into a folder that holds results (``task=search`` into a sweep's
folder, a plain run into it) would replace its ``best_design.yaml``, ``conf/design/best.yaml`` and
``config.yaml``; running the same task with another design would replace its tables. So a folder
belongs to the first task and config that ran there, and :func:`claim_problem` refuses any other
in one line, before anything is written (the CLI asks before Hydra writes ``.hydra/`` or the
log: :mod:`cbh_exu.app.cli`).

- **The claim** is the folder's ``config.yaml``, the resolved config of the run that made it (the
  CLI writes it when a job starts, :func:`write_claim`); a folder without one but with a results
  store (``results.db``, a sweep or task=optimize of an older version) is claimed by the store's
  study kind.
- **The same run**: the same task (its kind, its name and ``continuation``) and, for a task that
  resumes (``TaskKind.resumable``), the same parameters (the groups design, beam, foot, head,
  contact, sim) and ``robust`` -- its study checks the rest itself (a sweep's store: the ε map;
  a search's study: its box and sampler), since more or other points, trials and ``workers`` are
  a resume; for any other task the whole config but :data:`VOLATILE` (a re-run gives the same
  files).
- A folder without a claim (a new one, the current folder, a user's folder) is anyone's.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import yaml

from ..files import atomic_write
from ..studies.store import DB_NAME, describe_difference, read_store
from .config import GROUPS

__all__ = ["CLAIM", "VOLATILE", "claim_problem", "identity", "recorded", "write_claim"]

#: the file of a run folder that says which task and config it belongs to
CLAIM = "config.yaml"
#: top-level keys that do not change what a run computes (another value is the same run)
VOLATILE = ("workers", "animate")


def identity(cfg: Mapping[str, Any]) -> tuple[str, str, str]:
    """(task kind, task name, continuation) of a plain config: what a folder is for."""
    task = cfg.get("task") or {}
    if not isinstance(task, Mapping):
        return (str(task), "", "")
    return (str(task.get("kind", "")), str(task.get("name", "")),
            str(cfg.get("continuation") or ""))


def describe(ident: tuple[str, str, str]) -> str:
    """``task=size (kind sweep)`` for an :func:`identity`."""
    kind, name, cont = ident
    text = f"task={name or kind}" + (f" (kind {kind})" if kind and kind != name else "")
    return text + (f" continuation={cont}" if cont else "")


def recorded(folder: str | Path) -> dict[str, Any] | None:
    """The config a folder belongs to (its ``config.yaml``; or ``{"task": {"kind": K, "name":
    N}}`` from its results store), None when it has none. A ``config.yaml`` that is not a
    mapping is no claim (a user's file)."""
    folder = Path(folder)
    path = folder / CLAIM
    if path.is_file():
        try:
            data = yaml.safe_load(path.read_text(encoding="utf-8"))
        except (OSError, UnicodeDecodeError, yaml.YAMLError):
            data = None
        if isinstance(data, Mapping) and "task" in data:
            return dict(data)
    if (folder / DB_NAME).is_file():
        try:
            got = read_store(folder)
        except ValueError:  # a damaged store: the store itself refuses it with its reason
            return None
        if got is not None:
            study = got[0]
            task = study.get("task") if isinstance(study.get("task"), Mapping) else {}
            return {"task": {"kind": study.get("kind", ""),
                             "name": task.get("name", study.get("kind", ""))}}
    return None


def _compared(cfg: Mapping[str, Any], resumable: bool) -> dict[str, Any]:
    if resumable:
        return {k: cfg.get(k) for k in (*GROUPS, "robust")}
    return {k: v for k, v in cfg.items() if k not in VOLATILE}


def claim_problem(folder: str | Path, cfg: Mapping[str, Any], *, resumable: bool) -> str:
    """'' when a run of ``cfg`` (a plain resolved config) may write into ``folder``, else one
    line: whose folder it is and the way out (module docstring)."""
    folder = Path(folder)
    old = recorded(folder)
    if old is None:
        return ""
    was, now = identity(old), identity(cfg)
    if was != now:
        return (f"{folder} belongs to {describe(was)} (its {CLAIM}); {describe(now)} would"
                " overwrite its files: use a new hydra.run.dir")
    if set(old) <= {"task"}:  # claimed by a store alone: the store checks its config
        return ""
    a, b = _compared(old, resumable), _compared(cfg, resumable)
    if a != b:
        return (f"{folder} holds the results of another {describe(now)} config"
                f" ({describe_difference(a, b)}): use a new hydra.run.dir")
    return ""


def write_claim(folder: str | Path, config_yaml: str) -> Path:
    """Write the folder's claim (``config.yaml``: the resolved config of this run)."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    return atomic_write(folder / CLAIM, config_yaml)
