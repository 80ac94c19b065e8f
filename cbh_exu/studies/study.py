"""The Optuna side of a search: storage, sampler, study, stale trials and the trial budget.

Storage (``task.storage``): None / ``sqlite`` → ``study.db`` (SQLite, write-ahead log) in the
run folder; ``journal`` → ``study.journal`` there (Optuna's journal file); a path (``*.db``,
``*.sqlite``: SQLite, anything else: a journal file; on a shared file system several machines
can use it); a database URL (``postgresql://``, ``mysql://``, ``sqlite:///``) or
``grpc://HOST:PORT`` (Optuna's gRPC storage proxy) for a cluster.

The budget ``task.n_trials`` counts the trials of the whole study (:func:`counted`): every trial
but the waiting ones and those voided — interrupted by Ctrl-C, left running by a process that
died (:func:`recover_stale` fails them and queues their parameters again) or asked when another
process had already filled the budget.
"""

from __future__ import annotations

import datetime
import json
import os
import socket
from pathlib import Path
from typing import Any

from .trials import BUDGET_VOID, OWNER

SAMPLERS = ("cmaes", "tpe", "random")
#: [s] a running trial without an owner this long after its start was left by a dead process
ORPHAN_AFTER_S = 60.0


class StudyError(ValueError):
    """The study cannot be opened as asked (one line)."""


def open_storage(spec: str | None, outdir: Path) -> Any:
    """The Optuna storage of ``task.storage`` (module docstring): a URL string or an object."""
    import optuna

    if spec is None or spec == "sqlite":
        return _sqlite(outdir / "study.db")
    if spec == "journal":
        spec = str(outdir / "study.journal")
    if spec.startswith("grpc://"):
        host, _, port = spec[len("grpc://"):].partition(":")
        return optuna.storages.GrpcStorageProxy(host=host, port=int(port or 13000))
    if "://" in spec:
        return spec
    path = Path(spec).expanduser().resolve()
    path.parent.mkdir(parents=True, exist_ok=True)
    if path.suffix in (".db", ".sqlite", ".sqlite3"):
        return _sqlite(path)
    from optuna.storages.journal import JournalFileBackend, JournalStorage

    return JournalStorage(JournalFileBackend(str(path)))


def _sqlite(path: Path) -> Any:
    """An SQLite RDB storage in write-ahead-log mode with ``synchronous=NORMAL``: a commit does
    not wait for a file sync (far fewer waits on a busy disk); a crash of the process loses no
    committed trial (only an operating-system crash could lose the last ones)."""
    import sqlite3

    import optuna
    from sqlalchemy import event

    path.parent.mkdir(parents=True, exist_ok=True)
    with sqlite3.connect(path) as con:
        con.execute("PRAGMA journal_mode=WAL")
    storage = optuna.storages.RDBStorage(f"sqlite:///{path}",
                                         engine_kwargs={"connect_args": {"timeout": 60}})

    @event.listens_for(storage.engine, "connect")
    def _pragmas(dbapi_con: Any, _record: Any) -> None:
        dbapi_con.execute("PRAGMA synchronous=NORMAL")

    storage.engine.dispose()  # the next connection gets the pragma
    return storage


def make_sampler(name: str, seed: int, worker: int = 0, n_existing: int = 0) -> Any:
    """The sampler ``name`` (cmaes, tpe, random), seeded by ``seed``, the worker index and the
    number of trials already in the study (a resumed or a second process must not repeat the
    first one's points)."""
    import optuna

    if name not in SAMPLERS:
        raise StudyError(f"task.sampler must be one of {', '.join(SAMPLERS)} (got {name!r})")
    seed = int(seed) + 1_000_003 * int(worker) + int(n_existing)
    if name == "cmaes":
        return optuna.samplers.CmaEsSampler(seed=seed, n_startup_trials=0,
                                            warn_independent_sampling=False)
    if name == "tpe":
        return optuna.samplers.TPESampler(seed=seed, multivariate=True, constant_liar=True)
    return optuna.samplers.RandomSampler(seed=seed)


def open_study(storage_spec: str | None, study_name: str, identity: dict[str, Any],
               outdir: Path, sampler: str, seed: int, worker: int = 0,
               extra_attrs: dict[str, Any] | None = None) -> Any:
    """Create or load the study (maximize); refuse one whose ``identity`` (box, sampler,
    objective) differs: its trials would mean something else."""
    import optuna

    storage = open_storage(storage_spec, outdir)
    study = optuna.create_study(storage=storage, study_name=study_name, direction="maximize",
                                load_if_exists=True)
    ident = json.loads(json.dumps(identity))
    old = study.user_attrs.get("identity")
    if old is None:
        study.set_user_attr("identity", ident)
        for k, v in (extra_attrs or {}).items():
            study.set_user_attr(k, json.loads(json.dumps(v)))
    elif old != ident:
        diff = sorted(k for k in ident if ident[k] != old.get(k))
        where = storage_spec or outdir / "study.db"
        raise StudyError(f"the study '{study_name}' in {where} was made with another"
                         f" {', '.join(diff)}; use a new run folder or task.study_name")
    study.sampler = make_sampler(sampler, seed, worker, len(study.get_trials(deepcopy=False)))
    return study


def owner() -> str:
    """host:pid of this process (who evaluates a trial)."""
    return f"{socket.gethostname()}:{os.getpid()}"


def _alive(who: str) -> bool:
    host, _, pid = who.rpartition(":")
    if host != socket.gethostname() or not pid.isdigit():
        return True  # another machine's trial: its process decides
    try:
        os.kill(int(pid), 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def recover_stale(study: Any) -> int:
    """Trials left running by a dead process of this machine (or by any process that died
    between asking a trial and naming itself its owner): failed (voided, not counted) and their
    parameters queued again. Returns how many."""
    import optuna
    from optuna.trial import TrialState

    n = 0
    now = datetime.datetime.now()
    for t in study.get_trials(deepcopy=False, states=(TrialState.RUNNING,)):
        who = t.user_attrs.get(OWNER)
        # a trial gets its owner right after it is asked: none for a minute means its process
        # died in between
        orphan = who is None and t.datetime_start is not None and (
            now - t.datetime_start).total_seconds() > ORPHAN_AFTER_S
        if orphan or (who and not _alive(who)):
            # Trial(study, id) reopens a running trial of the storage to set its attribute
            optuna.trial.Trial(study, t._trial_id).set_user_attr(BUDGET_VOID, "stale")
            study.tell(t.number, state=TrialState.FAIL)
            study.enqueue_trial(t.params, user_attrs={"retry_of": t.number})
            n += 1
    return n


def counted(study: Any, below: int | None = None) -> int:
    """Trials that count towards ``task.n_trials`` (those numbered below ``below``): all but the
    waiting and the voided ones."""
    from optuna.trial import TrialState

    return sum(1 for t in study.get_trials(deepcopy=False)
               if t.state != TrialState.WAITING and BUDGET_VOID not in t.user_attrs
               and (below is None or t.number < below))
