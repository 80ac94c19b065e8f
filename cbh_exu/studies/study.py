"""The Optuna side of a search: storage, sampler, study, stale trials and the trial budget.

**Storage** (``task.storage``): None / ``journal`` → ``study.journal`` in the run folder (Optuna's
journal file: an append-only log, the storage Optuna recommends for several processes; a study's
bookkeeping costs the parent far less CPU than SQLite's, ``bench/RESULTS.md``); ``sqlite`` →
``study.db`` there (SQLite, write-ahead log, with heartbeats); a path (``*.db``, ``*.sqlite``:
SQLite, anything else: a journal file; on a shared file system several machines can use it); a
database URL (``postgresql://``, ``mysql://``, ``sqlite:///``: with heartbeats) or
``grpc://HOST:PORT`` (Optuna's gRPC storage proxy). A run folder that holds a ``study.db`` and no
``study.journal`` (made before the journal was the default) keeps its SQLite study.
``optuna-dashboard RUN/study.journal`` or ``optuna-dashboard sqlite:///RUN/study.db`` shows it.

**Opening** a study (:func:`open_study`) is safe when several processes start on one fresh
storage at once: the creation runs under a lock of the storage's folder and is retried on the
errors of a race (two processes creating SQLite's tables, its version row or one study name).
The study's objective is named (``study.set_metric_names``: :data:`METRIC_NAME`) and its
``identity`` (what a trial's answer depends on) is compared on every opening.

**Constraints** (:func:`set_constraints`): each evaluated trial carries the values of
:func:`cbh_exu.studies.constraints.constraint_values` as Optuna's ``constraints`` system attribute,
the list that Optuna's ``constraints_func`` writes (read by Optuna 5.1 as the trial's constraints
"0", "1", ...: ``trial.constraints``, ``study.best_trial``, TPE, ``optuna.visualization``; and by
optuna-dashboard 0.21, which greys infeasible trials and keeps them off its best-value line; it
does not read the named ``trial.set_constraint`` of Optuna 5, hence the list), the same values
named in the trial's user attribute ``constraints`` and their names in the study's user attribute
``constraint_names``.

**Samplers** (:func:`make_sampler`) and the constraints: ``tpe`` uses them (Optuna's constrained
TPE: infeasible trials are ranked by their summed miss, below the feasible ones); ``random``
needs none; ``cmaes``: Optuna 5.1's ``CmaEsSampler`` ignores constraints, so
:class:`ConstrainedCmaEs` hands it the penalty rank of
:func:`cbh_exu.studies.constraints.rank_value` for infeasible trials (and for evaluated trials
that failed: no speed), while the study keeps their speed.

**Stale trials** (:func:`recover_stale`), failed and queued again once (Optuna's
``RetryHeartbeatStaleTrialCallback(max_retry=1)``): on an RDB storage (SQLite, URLs) by Optuna's
heartbeats (:class:`Heartbeats` records one per trial in flight every :data:`HEARTBEAT_S`; a
trial without one for :data:`GRACE_S` is stale: a process or machine that died); by the owner's
host:pid for a process of this machine that is gone (at once, without waiting for the grace
period, and for the journal storage, which has no heartbeats in Optuna 5.1); and a trial that
never got an owner (its process died right after asking it) after :data:`ORPHAN_AFTER_S`.

The budget ``task.n_trials`` counts the trials of the whole study (:func:`counted`): the
evaluated ones and those in flight, not the waiting ones, the stale ones (retried instead) and
those voided (interrupted by Ctrl-C, lost, asked when another process had filled the budget).

Why one module of ~460 lines: storage, sampler, heartbeats, stale trials and the budget all read
the same study and its storage; :mod:`cbh_exu.studies.search` drives them.
"""

from __future__ import annotations

import contextlib
import copy
import datetime
import json
import logging
import os
import socket
import threading
import time
import warnings
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from .constraints import MODES, rank_value, violation_of
from .store import describe_difference
from .trials import BUDGET_VOID, METRICS_ATTR, OWNER

log = logging.getLogger(__name__)

SAMPLERS = ("cmaes", "tpe", "random")
#: the name of the study's objective (optuna-dashboard's axis and column; the unit with it)
METRIC_NAME = "speed [m/s]"
#: [s] interval of the heartbeats of trials in flight (RDB storages)
HEARTBEAT_S = 10
#: [s] a trial of an RDB storage without a heartbeat this long is stale (its process died)
GRACE_S = 60
#: [s] a running trial without an owner this long after its start was left by a dead process
ORPHAN_AFTER_S = 60.0
#: attempts at creating/opening a study while other processes race to create it
OPEN_ATTEMPTS = 6


class StudyError(ValueError):
    """The study cannot be opened as asked (one line)."""


# ------------------------------------------------------------------------------------------------
# storage


def storage_file(spec: str | None, outdir: Path) -> Path | None:
    """The file of a file storage (SQLite or journal) of ``task.storage``; None for URLs."""
    if spec is None:
        db, journal = outdir / "study.db", outdir / "study.journal"
        return db if db.exists() and not journal.exists() else journal
    if spec == "journal":
        return outdir / "study.journal"
    if spec == "sqlite":
        return outdir / "study.db"
    if "://" in spec:
        return Path(spec[len("sqlite:///"):]) if spec.startswith("sqlite:///") else None
    return Path(spec).expanduser().resolve()


def _is_sqlite(path: Path) -> bool:
    return path.suffix in (".db", ".sqlite", ".sqlite3")


def open_storage(spec: str | None, outdir: Path) -> Any:
    """The Optuna storage of ``task.storage`` (module docstring): a URL string or an object."""
    import optuna

    if spec is not None and spec.startswith("grpc://"):
        host, _, port = spec[len("grpc://"):].partition(":")
        return optuna.storages.GrpcStorageProxy(host=host, port=int(port or 13000))
    path = storage_file(spec, outdir)
    if spec is not None and "://" in spec:  # a database URL
        return _sqlite(path) if path is not None else _rdb(spec)
    assert path is not None
    path.parent.mkdir(parents=True, exist_ok=True)
    if _is_sqlite(path):
        return _sqlite(path)
    from optuna.storages.journal import JournalFileBackend, JournalStorage

    return JournalStorage(JournalFileBackend(str(path)))


def _rdb(url: str, **engine_kwargs: Any) -> Any:
    """An RDB storage with heartbeats and one retry of a stale trial."""
    import optuna

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", optuna.exceptions.ExperimentalWarning)
        return optuna.storages.RDBStorage(
            url, engine_kwargs=engine_kwargs or None, heartbeat_interval=HEARTBEAT_S,
            grace_period=GRACE_S,
            heartbeat_stale_trial_callback=optuna.storages.RetryHeartbeatStaleTrialCallback(
                max_retry=1))


def _sqlite(path: Path) -> Any:
    """An SQLite RDB storage in write-ahead-log mode with ``synchronous=NORMAL``: a commit does
    not wait for a file sync (far fewer waits on a busy disk); a crash of the process loses no
    committed trial (only an operating-system crash could lose the last ones)."""
    import sqlite3

    from sqlalchemy import event

    with contextlib.closing(sqlite3.connect(path, timeout=60)) as con:
        con.execute("PRAGMA journal_mode=WAL")
    storage = _rdb(f"sqlite:///{path}", connect_args={"timeout": 60})

    @event.listens_for(storage.engine, "connect")
    def _pragmas(dbapi_con: Any, _record: Any) -> None:
        dbapi_con.execute("PRAGMA synchronous=NORMAL")

    storage.engine.dispose()  # the next connection gets the pragma
    return storage


@contextlib.contextmanager
def _folder_lock(path: Path | None) -> Iterator[None]:
    """An exclusive lock of ``path``'s folder (flock of the folder itself: no file is left
    behind); none where the platform or the file system has no flock (the retries remain)."""
    if path is None:
        yield
        return
    try:
        import fcntl

        fd = os.open(path.parent, os.O_RDONLY)
    except (ImportError, OSError):
        yield
        return
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX)
        except OSError:
            pass
        yield
    finally:
        os.close(fd)  # closing releases the lock


def _race(exc: BaseException) -> bool:
    """An error of two processes creating one storage or study at the same moment."""
    import sqlalchemy.exc

    text = str(exc).lower()
    return isinstance(exc, (sqlalchemy.exc.IntegrityError, sqlalchemy.exc.OperationalError)) and (
        "already exists" in text or "unique" in text or "locked" in text
        or isinstance(exc, sqlalchemy.exc.IntegrityError))


# ------------------------------------------------------------------------------------------------
# samplers


def _cmaes_class() -> type:
    """:class:`ConstrainedCmaEs`, made on first use (Optuna is imported lazily)."""
    global ConstrainedCmaEs
    if ConstrainedCmaEs is not None:
        return ConstrainedCmaEs
    import optuna
    from optuna.trial import TrialState

    class _ConstrainedCmaEs(optuna.samplers.CmaEsSampler):
        """Optuna's CMA-ES, ranking infeasible trials by :func:`~cbh_exu.studies.constraints.
        rank_value` (module docstring): CMA-ES reads its trials through ``_get_trials``; this
        one returns copies of the infeasible trials (and of the evaluated trials that failed)
        with their rank as value, as Optuna's own CMA-ES does for pruned trials. With
        ``rank_infeasible=False`` (``task.constraint_mode=filter``) it is Optuna's CMA-ES."""

        def __init__(self, *, rank_infeasible: bool = True, **kwargs: Any) -> None:
            super().__init__(**kwargs)
            self._rank_infeasible = rank_infeasible

        def _get_trials(self, study: Any) -> list[Any]:
            if not self._rank_infeasible:
                return super()._get_trials(study)
            out = []
            for t in study._get_trials(deepcopy=False, use_cache=True):
                evaluated_fail = (t.state == TrialState.FAIL and METRICS_ATTR in t.user_attrs
                                  and BUDGET_VOID not in t.user_attrs)
                if t.state != TrialState.COMPLETE and not evaluated_fail:
                    continue
                viol = violation_of(t.constraints)
                if viol == 0.0 and t.state == TrialState.COMPLETE:
                    out.append(t)
                    continue
                ranked = copy.copy(t)  # shallow: only the value differs
                ranked.state = TrialState.COMPLETE
                ranked.value = rank_value(t.value if t.value is not None else float("nan"),
                                          viol if viol > 0.0 else 1.0)
                out.append(ranked)
            return out

        def after_trial(self, study: Any, trial: Any, state: Any, values: Any) -> None:
            # Optuna's CMA-ES warns on every trial with constraints that it does not use them:
            # this one does (above)
            self._independent_sampler.after_trial(study, trial, state, values)

    ConstrainedCmaEs = _ConstrainedCmaEs
    return ConstrainedCmaEs


ConstrainedCmaEs: Any = None


def make_sampler(name: str, seed: int, worker: int = 0, n_existing: int = 0,
                 constraint_mode: str = "constraints") -> Any:
    """The sampler ``name`` (cmaes, tpe, random), seeded by ``seed``, the worker index and the
    number of trials already in the study (a resumed or a second process must not repeat the
    first one's points); how each uses the constraints: module docstring."""
    import optuna

    if name not in SAMPLERS:
        raise StudyError(f"task.sampler must be one of {', '.join(SAMPLERS)} (got {name!r})")
    if constraint_mode not in MODES:
        raise StudyError(f"task.constraint_mode must be one of {', '.join(MODES)}"
                         f" (got {constraint_mode!r})")
    seed = int(seed) + 1_000_003 * int(worker) + int(n_existing)
    if name == "cmaes":
        return _cmaes_class()(seed=seed, n_startup_trials=0, warn_independent_sampling=False,
                              rank_infeasible=constraint_mode == "constraints")
    if name == "tpe":
        return optuna.samplers.TPESampler(seed=seed, multivariate=True, constant_liar=True)
    return optuna.samplers.RandomSampler(seed=seed)


# ------------------------------------------------------------------------------------------------
# the study


def open_study(storage_spec: str | None, study_name: str, identity: dict[str, Any],
               outdir: Path, sampler: str, seed: int, worker: int = 0,
               extra_attrs: dict[str, Any] | None = None,
               constraint_mode: str = "constraints",
               constraint_names: list[str] | None = None) -> Any:
    """Create or load the study (maximize, objective :data:`METRIC_NAME`); refuse one whose
    ``identity`` differs (its trials would mean something else), in one line naming the
    differing keys. Safe against processes creating the same storage at the same moment."""
    import optuna

    path = storage_file(storage_spec, outdir)
    ident = json.loads(json.dumps(identity))
    for attempt in range(OPEN_ATTEMPTS):
        try:
            with _folder_lock(path):
                storage = open_storage(storage_spec, outdir)
                try:  # load first: creating an existing study appends to a journal
                    study = optuna.load_study(study_name=study_name, storage=storage)
                except KeyError:
                    study = optuna.create_study(storage=storage, study_name=study_name,
                                                direction="maximize", load_if_exists=True)
                old = study.user_attrs.get("identity")
                if old is None:
                    study.set_user_attr("identity", ident)
                    study.set_user_attr("constraint_names", constraint_names or [])
                    for k, v in (extra_attrs or {}).items():
                        study.set_user_attr(k, json.loads(json.dumps(v)))
                    with warnings.catch_warnings():
                        warnings.simplefilter("ignore", optuna.exceptions.ExperimentalWarning)
                        study.set_metric_names([METRIC_NAME])
            break
        except Exception as exc:  # noqa: BLE001 -- only the errors of a race are retried
            if not _race(exc) or attempt == OPEN_ATTEMPTS - 1:
                raise
            log.info("storage busy while another process creates it (%s): retrying",
                     type(exc).__name__)
            time.sleep(0.2 * (attempt + 1))
    if old is not None and old != ident:
        where = storage_spec or storage_file(None, outdir)
        raise StudyError(f"the study '{study_name}' in {where} was made with other settings"
                         f" ({describe_difference(old, ident, limit=4)}); continue it with those,"
                         " or use a new run folder or task.study_name")
    study.sampler = make_sampler(sampler, seed, worker, len(study.get_trials(deepcopy=False)),
                                 constraint_mode)
    return study


#: Optuna's system attribute of a trial's constraint values (the list of ``constraints_func``)
CONSTRAINTS_KEY = "constraints"
#: user attribute of a trial: its constraint values by name
CONSTRAINTS_ATTR = "constraints"


def set_constraints(trial: Any, values: dict[str, float]) -> None:
    """Store a running trial's constraint values (module docstring: why the list)."""
    trial.set_user_attr(CONSTRAINTS_ATTR, dict(values))
    trial.storage.set_trial_system_attr(trial._trial_id, CONSTRAINTS_KEY,
                                        [float(v) for v in values.values()])


def owner() -> str:
    """host:pid of this process (who evaluates a trial)."""
    return f"{socket.gethostname()}:{os.getpid()}"


def _alive(who: str) -> bool:
    host, _, pid = who.rpartition(":")
    if host != socket.gethostname() or not pid.isdigit():
        return True  # another machine's trial: its heartbeats (RDB storages) decide
    try:
        os.kill(int(pid), 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def heartbeats_enabled(study: Any) -> bool:
    from optuna.storages._heartbeat import is_heartbeat_enabled

    return is_heartbeat_enabled(study._storage)


class Heartbeats:
    """Heartbeats of the trials in flight of an RDB storage (Optuna's ``record_heartbeat``,
    every :data:`HEARTBEAT_S`) from one thread; Optuna records them only inside
    ``study.optimize``, and a search asks and tells. A no-op for storages without heartbeats.
    Use as a context manager; :meth:`add` and :meth:`discard` a trial id as it is asked, told."""

    def __init__(self, study: Any) -> None:
        self._storage = study._storage
        self._on = heartbeats_enabled(study)
        self._ids: set[int] = set()
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None

    def add(self, trial_id: int) -> None:
        if self._on:
            self._storage.record_heartbeat(trial_id)  # at once: the trial is never without one
            with self._lock:
                self._ids.add(trial_id)

    def discard(self, trial_id: int) -> None:
        with self._lock:
            self._ids.discard(trial_id)

    def _run(self) -> None:
        while not self._stop.wait(HEARTBEAT_S):
            with self._lock:
                ids = sorted(self._ids)
            for i in ids:
                try:
                    self._storage.record_heartbeat(i)
                except Exception as exc:  # noqa: BLE001 -- a missed beat is retried next time
                    log.debug("heartbeat of trial id %d failed: %s", i, exc)

    def __enter__(self) -> Heartbeats:
        if self._on:
            self._thread = threading.Thread(target=self._run, name="cbh-heartbeats", daemon=True)
            self._thread.start()
        return self

    def __exit__(self, *exc: Any) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join()


def recover_stale(study: Any) -> int:
    """Fail the stale trials (module docstring) and queue each again once (Optuna's
    ``RetryHeartbeatStaleTrialCallback(max_retry=1)``). Returns how many were failed."""
    import optuna
    from optuna.trial import TrialState

    n = 0
    if heartbeats_enabled(study):
        before = {t.number for t in study.get_trials(deepcopy=False,
                                                     states=(TrialState.RUNNING,))}
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", optuna.exceptions.ExperimentalWarning)
            optuna.storages.fail_stale_trials(study)
        after = {t.number for t in study.get_trials(deepcopy=False,
                                                    states=(TrialState.RUNNING,))}
        n += len(before - after)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", optuna.exceptions.ExperimentalWarning)
        retry = optuna.storages.RetryHeartbeatStaleTrialCallback(max_retry=1)
    now = datetime.datetime.now()
    for t in study.get_trials(deepcopy=False, states=(TrialState.RUNNING,)):
        who = t.user_attrs.get(OWNER)
        # a trial gets its owner right after it is asked: none for a minute means its process
        # died in between
        orphan = who is None and t.datetime_start is not None and (
            now - t.datetime_start).total_seconds() > ORPHAN_AFTER_S
        if orphan or (who and not _alive(who)):
            try:
                study._storage.set_trial_state_values(t._trial_id, state=TrialState.FAIL)
            except optuna.exceptions.UpdateFinishedTrialError:
                continue  # another process failed it first
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", optuna.exceptions.ExperimentalWarning)
                retry(study, study._storage.get_trial(t._trial_id))
            n += 1
    return n


def counts(t: Any) -> bool:
    """Whether trial ``t`` counts towards ``task.n_trials`` (module docstring)."""
    from optuna.trial import TrialState

    if BUDGET_VOID in t.user_attrs:
        return False
    if t.state == TrialState.FAIL:
        return METRICS_ATTR in t.user_attrs  # evaluated; else stale (retried instead)
    return t.state != TrialState.WAITING


def counted(study: Any, below: int | None = None) -> int:
    """Trials that count towards ``task.n_trials`` (those numbered below ``below``)."""
    return sum(1 for t in study.get_trials(deepcopy=False)
               if counts(t) and (below is None or t.number < below))
