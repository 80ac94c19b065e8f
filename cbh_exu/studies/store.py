"""The results store of a run folder: SQLite (``results.db``) with ``results.csv`` as its export.

Why a database: the points of a study finish one by one in worker processes, and more than one
process may write into a folder at once (a resumed run started twice, two terminals, a multirun
job); a CSV file appended by several writers and rewritten at the end loses or cuts rows. SQLite
(Python's standard library) gives atomic transactions and one writer at a time across processes.

``results.db`` (WAL journal, ``synchronous=FULL``, a busy timeout for concurrent writers):

- table ``study``: one row, the hash and the JSON of the config the folder belongs to (for a sweep
  the task's ε map and the base parameters; never the folder path) and the CSV columns;
- table ``points``: one row per finished point, written in one transaction as soon as the point
  finishes: ``key`` (primary key: a point is stored once, whichever writer finishes it first),
  ``config_hash`` (the hash of the config that produced this row: the point's resolved parameters
  and the task), ``task``, ``eps``, ``success``, ``speed`` (for queries), ``final`` (0: a point lost
  with its worker, computed again on resume), ``written`` [s since the epoch], ``writer``
  (host:pid) and ``row`` (the whole row, JSON of the strings that ``results.csv`` shows).

``results.csv`` (same columns as before this store: a public interface) is rewritten from the
database by :meth:`ResultsStore.export_csv` (a sweep calls it as points finish, at most once a
second, and at its end), atomically (temporary file + ``os.replace``) and under the database's
write lock, so that an export shows every point committed before it, sorted.

Opening a folder whose study config differs raises :class:`StoreError` (one line: the differing
keys and the way out) before anything is written; so does a folder written by an older version of
the store (schema 1, before the rows held typed values): its ``results.csv`` stays readable, a new
run needs a new folder.

Rows are stored as typed JSON (numbers, booleans, strings; NaN as JSON's NaN) and formatted for
``results.csv`` only when exported (:func:`format_value`: floats with every digit, booleans 1/0).

Why one module of ~330 lines: the database and its CSV export share one row format and one set of
checks; about a fifth of the file is this docstring.
"""

from __future__ import annotations

import csv
import errno
import hashlib
import json
import logging
import math
import os
import resource
import socket
import sqlite3
import time
from collections.abc import Callable, Iterator, Mapping, Sequence
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import numpy as np

from ..analysis.metrics import success_code
from ..files import atomic_open, check_writable

__all__ = [
    "DB_NAME",
    "ResultsStore",
    "StoreError",
    "check_folder",
    "config_hash",
    "format_value",
    "read_csv",
    "read_store",
    "write_csv",
]

log = logging.getLogger(__name__)

DB_NAME = "results.db"
SCHEMA_VERSION = 2  # 2: typed rows (1: rows of strings, before 0.3)
#: [s] how long a writer waits for another one's transaction (points take seconds, commits ms)
BUSY_TIMEOUT_S = 120.0

_SCHEMA = """
CREATE TABLE IF NOT EXISTS study (
    id INTEGER PRIMARY KEY CHECK (id = 1),
    schema INTEGER NOT NULL,
    config_hash TEXT NOT NULL,
    config TEXT NOT NULL,
    columns TEXT NOT NULL,
    created REAL NOT NULL
);
CREATE TABLE IF NOT EXISTS points (
    key TEXT PRIMARY KEY,
    config_hash TEXT NOT NULL,
    task TEXT,
    eps REAL,
    success INTEGER,
    speed REAL,
    final INTEGER NOT NULL DEFAULT 1,
    written REAL NOT NULL,
    writer TEXT NOT NULL,
    row TEXT NOT NULL
);
"""


class StoreError(ValueError):
    """A run folder cannot be used as asked (another config, a damaged file); one line."""


#: SQLite's words for a database that is fine but cannot be written (a full disk, a file-size
#: limit, a read-only file or folder): such an error is the disk's (an OSError), not the file's
_DISK_WORDS = ("database or disk is full", "disk i/o error", "readonly database",
               "unable to open database file")


def disk_error(exc: BaseException, path: Path) -> OSError | None:
    """The :class:`OSError` (with its errno, naming ``path``) behind an SQLite error of a full
    or read-only disk, for :func:`cbh_exu.files.disk_problem`; None for other errors.

    SQLite does not pass the system's errno on: it says "database or disk is full" for a full
    disk and "disk I/O error" when a write of its journal fails (a file-size limit gives that
    too). So: EFBIG when this process has a file-size limit (``ulimit -f``) that the database or
    its journal reaches, ENOSPC when the disk has less than :data:`LOW_SPACE_B` free, else
    EIO ("full" without either: ENOSPC); EROFS or EACCES for a read-only database."""
    text = str(exc).lower()
    if not isinstance(exc, sqlite3.Error) or not any(w in text for w in _DISK_WORDS):
        return None
    if "full" in text or "i/o" in text:
        if _at_size_limit(path):
            code = errno.EFBIG
        elif "full" in text or _free_bytes(path.parent) < LOW_SPACE_B:
            code = errno.ENOSPC
        else:
            code = errno.EIO
    else:  # read-only database or a folder where its journal cannot be made
        try:
            ro = bool(os.statvfs(path.parent).f_flag & os.ST_RDONLY)
        except OSError:
            ro = False
        code = errno.EROFS if ro else errno.EACCES
    return OSError(code, os.strerror(code), str(path))


#: [B] free space below which a failed database write is taken for a full disk
LOW_SPACE_B = 1 << 20


def _free_bytes(folder: Path) -> float:
    try:
        st = os.statvfs(folder)
    except OSError:
        return math.inf
    return float(st.f_bavail * st.f_frsize)


def _at_size_limit(path: Path) -> bool:
    """True when this process may not write files as large as the database or its journal
    (plus a page of slack: the failed write would have grown them)."""
    limit = resource.getrlimit(resource.RLIMIT_FSIZE)[0]
    if limit == resource.RLIM_INFINITY:
        return False
    sizes = []
    for p in (path, path.with_name(path.name + "-wal")):
        try:
            sizes.append(p.stat().st_size)
        except OSError:
            pass
    return max(sizes, default=0) + 65536 >= limit


def _raise_disk(exc: sqlite3.Error, path: Path) -> None:
    """Raise the disk's OSError for ``exc`` when it is one (else return: the caller re-raises)."""
    err = disk_error(exc, path)
    if err is not None:
        raise err from None


# ------------------------------------------------------------------------------------------------
# values, hashes, CSV files


def config_hash(config: Any) -> str:
    """A stable hash (20 hex digits) of a JSON-like config: same config, same hash."""
    text = json.dumps(config, sort_keys=True, default=repr, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()[:20]


def format_value(v: Any) -> str:
    """A value as ``results.csv`` shows it (floats with all digits, booleans 1/0, one line)."""
    if v is None:
        return ""
    if isinstance(v, (bool, np.bool_)):
        return "1" if v else "0"
    if isinstance(v, (float, np.floating)):
        return repr(float(v))
    if isinstance(v, np.integer):
        return str(int(v))
    return str(v).replace("\r", " ").replace("\n", " ")


def _coded(row: Mapping[str, Any]) -> Mapping[str, Any]:
    """``row`` with a metrics flag ``success`` (a bool beside ``ok``) as the tables' one code
    (:func:`cbh_exu.analysis.metrics.success_code`: 1 / 0 / -1)."""
    s = row.get("success")
    if isinstance(s, (bool, np.bool_)) and "ok" in row:
        return {**row, "success": success_code(row)}
    return row


def write_csv(path: str | Path, rows: Sequence[Mapping[str, Any]], columns: Sequence[str]) -> Path:
    """Write ``rows`` atomically (:func:`cbh_exu.files.atomic_open`: a temporary file in the same
    folder, then ``os.replace``; a disk error names ``path``).

    Columns: ``columns`` first, then any other key of the rows (sorted); a row's ``success``
    flag is written as the one code of every table (1 / 0 / -1, :func:`_coded`). A reader sees the
    old file or the new one, never a part; concurrent writers each use their own temporary file.
    """
    path = Path(path)
    cols = list(columns) + sorted({k for r in rows for k in r} - set(columns))
    with atomic_open(path, "w", newline="") as fh:  # mode 0666 minus the umask
        w = csv.DictWriter(fh, fieldnames=cols, restval="", extrasaction="ignore")
        w.writeheader()
        for r in rows:
            w.writerow({k: format_value(v) for k, v in _coded(r).items()})
    return path


def read_csv(path: str | Path) -> list[dict[str, str]]:
    """Rows of a CSV written by :func:`write_csv` (a missing file: no rows).

    For exports and tables this package wrote; a damaged file raises :class:`StoreError` naming it.
    """
    path = Path(path)
    if not path.exists():
        return []
    try:
        with path.open(newline="", encoding="utf-8") as fh:
            reader = csv.DictReader(fh)
            rows = list(reader)
    except (UnicodeDecodeError, csv.Error) as exc:
        raise StoreError(f"{path}: cannot be read as CSV ({exc})") from None
    for i, r in enumerate(rows, 2):
        if None in r or None in r.values():
            raise StoreError(f"{path} line {i}: {len(r)} fields where the header has"
                             f" {len(reader.fieldnames or [])}")
    return rows


def _plain(v: Any) -> Any:
    """A value as the store keeps it: plain JSON types (numpy scalars → Python numbers)."""
    if isinstance(v, np.generic):
        return v.item()
    if isinstance(v, (bool, int, float, str)) or v is None:
        return v
    return str(v)


def _float(v: Any) -> float:
    try:
        return float(v)
    except (TypeError, ValueError):
        return math.nan


def default_sort_key(row: Mapping[str, Any]) -> tuple:
    """Rows by task, then ε, then key (ε that is not a number last)."""
    eps = _float(row.get("eps"))
    return (str(row.get("task", "")), math.isnan(eps), 0.0 if math.isnan(eps) else eps,
            str(row.get("key", "")))


# ------------------------------------------------------------------------------------------------
# the store


def _reader(path: Path) -> sqlite3.Connection:
    """A connection that reads ``path`` and leaves nothing behind: read-write where the folder
    and file may be written (SQLite makes and removes its -wal/-shm files as for any connection;
    a read-only connection of a WAL database leaves them), read-only elsewhere."""
    if os.access(path.parent, os.W_OK | os.X_OK) and os.access(path, os.W_OK):
        return sqlite3.connect(path, timeout=BUSY_TIMEOUT_S)
    return sqlite3.connect(f"{path.resolve().as_uri()}?mode=ro", uri=True, timeout=BUSY_TIMEOUT_S)


def read_store(folder: str | Path) -> tuple[dict[str, Any], list[dict[str, Any]]] | None:
    """``(study config, typed rows)`` of ``folder/results.db`` (read only), None when there is
    none (or when it was written by an older store: its ``results.csv`` is the record then)."""
    path = Path(folder) / DB_NAME
    if not path.exists():
        return None
    try:
        con = _reader(path)
        try:
            got = con.execute("SELECT config, schema FROM study").fetchone()
            rows = [json.loads(t) for (t,) in con.execute("SELECT row FROM points")]
        finally:
            con.close()
    except sqlite3.Error as exc:
        raise StoreError(f"{path} is not a readable results database ({exc})") from None
    if got is None or got[1] != SCHEMA_VERSION:
        return None
    return json.loads(got[0]), sorted(rows, key=default_sort_key)


def _flatten(d: Any, prefix: str = "") -> dict[str, Any]:
    if isinstance(d, Mapping):
        out: dict[str, Any] = {}
        for k, v in d.items():
            out.update(_flatten(v, f"{prefix}{k}."))
        return out
    return {prefix[:-1]: d}


def describe_difference(old: Any, new: Any, limit: int = 3) -> str:
    """``'sim.t_end: 10.0 there, 3.0 here; ...'`` for the first differing keys of two configs."""
    a, b = _flatten(old), _flatten(new)
    keys = sorted(k for k in set(a) | set(b) if a.get(k, "<absent>") != b.get(k, "<absent>"))
    parts = [f"{k}: {a.get(k, '<absent>')!r} there, {b.get(k, '<absent>')!r} here"
             for k in keys[:limit]]
    if len(keys) > limit:
        parts.append(f"and {len(keys) - limit} more")
    return "; ".join(parts) or "the stored config cannot be compared"


def check_folder(folder: str | Path, study: Mapping[str, Any],
                 csv_name: str | None = "results.csv") -> None:
    """What opening a :class:`ResultsStore` of ``study`` in ``folder`` would refuse, asked
    without writing anything (before a run folder is made, before any computing): a store of
    another config or of an older schema, a damaged file (:class:`StoreError`), a folder, store
    or export that cannot be written (:class:`OSError`: :func:`cbh_exu.files.check_writable`).
    A full disk shows only when a write meets it."""
    folder = Path(folder)
    path = folder / DB_NAME
    check_writable(folder, path, *(path.with_name(path.name + x) for x in ("-wal", "-shm")),
                   *((folder / csv_name,) if csv_name else ()))
    if not path.exists():
        return
    try:
        con = _reader(path)
        try:
            got = con.execute("SELECT schema, config_hash, config FROM study").fetchone()
        finally:
            con.close()
    except sqlite3.Error as exc:
        if "no such table" in str(exc).lower():  # an empty file: the store creates its tables
            return
        _raise_disk(exc, path)
        raise StoreError(f"{path} is not a readable results database ({exc}); move it away or"
                         " use a new hydra.run.dir") from None
    if got is None:
        return
    schema, stored_hash, stored_config = got
    plain = json.loads(json.dumps(study, default=repr))
    _check_claim(folder, schema, stored_hash, stored_config, plain, csv_name)


def _check_claim(folder: Path, schema: int, stored_hash: str, stored_config: str,
                 study: Any, csv_name: str | None) -> None:
    """StoreError when a folder's stored study (schema, hash, config JSON) is not ``study``."""
    if schema != SCHEMA_VERSION:
        raise StoreError(f"{folder / DB_NAME} was written by an older cbh_exu (store schema"
                         f" {schema}; this version reads {SCHEMA_VERSION}): its results.csv"
                         " stays readable; use a new hydra.run.dir")
    if stored_hash != config_hash(study):
        diff = describe_difference(json.loads(stored_config), study)
        raise StoreError(f"{folder} holds results of another config ({diff}); use a new"
                         f" hydra.run.dir, or delete {DB_NAME}"
                         + (f" and {csv_name}" if csv_name else "") + " there to start over")


class ResultsStore:
    """The finished points of one study in ``folder/results.db``, exported to ``results.csv``.

    ``study`` is the JSON-like config the folder belongs to (its hash is compared on every
    opening); ``columns`` are the CSV's leading columns; ``csv_name=None`` keeps no CSV (a folder
    that only claims a config, e.g. task=optimize's top folder).
    Use as a context manager (or call :meth:`close`).
    """

    def __init__(self, folder: str | Path, study: Mapping[str, Any], columns: Sequence[str] = (),
                 *, csv_name: str | None = "results.csv",
                 sort_key: Callable[[Mapping[str, Any]], Any] = default_sort_key) -> None:
        self.folder = Path(folder)
        self.folder.mkdir(parents=True, exist_ok=True)
        self.db_path = self.folder / DB_NAME
        self.csv_path = self.folder / csv_name if csv_name else None
        self.study = json.loads(json.dumps(study, default=repr))
        self.study_hash = config_hash(self.study)
        self.columns = list(columns)
        self.sort_key = sort_key
        self.writer = f"{socket.gethostname()}:{os.getpid()}"
        try:
            self._con = sqlite3.connect(self.db_path, timeout=BUSY_TIMEOUT_S,
                                        isolation_level=None)
        except sqlite3.Error as exc:
            _raise_disk(exc, self.db_path)
            raise StoreError(f"cannot open {self.db_path} ({exc})") from None
        try:
            self._open()
        except sqlite3.DatabaseError as exc:
            self._con.close()
            _raise_disk(exc, self.db_path)  # a healthy file on a full or read-only disk
            raise StoreError(f"{self.db_path} is not a readable results database ({exc});"
                             " move it away or use a new hydra.run.dir") from None
        except BaseException:
            self._con.close()
            raise

    # -- opening -----------------------------------------------------------------------------
    def _open(self) -> None:
        con = self._con
        con.execute("PRAGMA journal_mode=WAL")
        con.execute("PRAGMA synchronous=FULL")
        with self._write():
            for stmt in _SCHEMA.split(";"):
                if stmt.strip():
                    con.execute(stmt)
            row = con.execute("SELECT schema, config_hash, config, columns FROM study").fetchone()
            if row is None:
                self._create()
                return
            schema, stored_hash, stored_config, stored_columns = row
            _check_claim(self.folder, schema, stored_hash, stored_config, self.study,
                         self.csv_path.name if self.csv_path else None)
            # a write now, before anything is computed: a read-only file fails here, not after
            # the first point (no computed point is lost to a write that was bound to fail)
            con.execute("UPDATE study SET created = created WHERE id = 1")
            self.columns = json.loads(stored_columns) or self.columns

    def _create(self) -> None:
        self._con.execute(
            "INSERT INTO study (id, schema, config_hash, config, columns, created)"
            " VALUES (1, ?, ?, ?, ?, ?)",
            (SCHEMA_VERSION, self.study_hash, json.dumps(self.study, sort_keys=True),
             json.dumps(self.columns), time.time()))

    @contextmanager
    def _write(self) -> Iterator[sqlite3.Connection]:
        """One write transaction (BEGIN IMMEDIATE: takes the write lock now, waits for others).

        An SQLite error of a full or read-only disk leaves as the disk's :class:`OSError`
        (:func:`disk_error`: one line by :func:`cbh_exu.files.disk_problem`), the transaction
        rolled back: the points committed before it are kept."""
        con = self._con
        try:
            con.execute("BEGIN IMMEDIATE")
            try:
                yield con
            except BaseException:
                self._rollback()
                raise
            try:
                con.execute("COMMIT")
            except sqlite3.Error:
                self._rollback()
                raise
        except sqlite3.OperationalError as exc:
            _raise_disk(exc, self.db_path)
            raise

    def _rollback(self) -> None:
        if self._con.in_transaction:
            try:
                self._con.execute("ROLLBACK")
            except sqlite3.Error:  # SQLite rolled it back itself (a full disk)
                pass

    # -- rows --------------------------------------------------------------------------------
    def _insert(self, row: Mapping[str, Any], row_hash: str, *, final: bool) -> bool:
        typed = {k: _plain(v) for k, v in row.items()}
        key = str(typed.get("key", ""))
        if not key:
            raise ValueError("a stored row needs a key")
        succ = _float(typed.get("success"))
        cur = self._con.execute(
            "INSERT INTO points (key, config_hash, task, eps, success, speed, final, written,"
            " writer, row) VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?)"
            " ON CONFLICT(key) DO UPDATE SET config_hash = excluded.config_hash,"
            " task = excluded.task, eps = excluded.eps, success = excluded.success,"
            " speed = excluded.speed, final = excluded.final, written = excluded.written,"
            " writer = excluded.writer, row = excluded.row WHERE points.final = 0",
            (key, row_hash, typed.get("task"), _float(typed.get("eps")),
             int(succ) if math.isfinite(succ) else None, _float(typed.get("speed")),
             int(final), time.time(), self.writer, json.dumps(typed)))
        return cur.rowcount > 0

    def add(self, row: Mapping[str, Any], row_hash: str, *, final: bool = True) -> bool:
        """Store one finished point (one transaction); False when another writer stored it first.

        ``row_hash`` is the hash of the config that produced the row; ``final=False`` marks a
        point lost with its worker (it is replaced when the point is computed again).
        """
        with self._write():
            return self._insert(row, row_hash, final=final)

    def finished(self, expected: Mapping[str, str] | None = None) -> dict[str, dict[str, Any]]:
        """``{key: row}`` of the final rows (of the keys in ``expected`` when given).

        ``expected`` maps keys to the row hash this study would give them; a stored row with the
        same key and another hash raises :class:`StoreError` (it was made by another config).
        """
        out = {}
        for key, row_hash, text in self._con.execute(
                "SELECT key, config_hash, row FROM points WHERE final = 1"):
            if expected is not None:
                if key not in expected:
                    continue
                if row_hash and row_hash != expected[key]:
                    raise StoreError(f"{self.db_path}: the row of point {key} was made by another"
                                     " config; use a new hydra.run.dir")
            out[key] = json.loads(text)
        return out

    def has(self, key: str) -> bool:
        """True when a final row of ``key`` is stored (by any writer)."""
        return self._con.execute("SELECT 1 FROM points WHERE key = ? AND final = 1",
                                 (key,)).fetchone() is not None

    def rows(self) -> list[dict[str, Any]]:
        """Every stored row (typed values), sorted."""
        rows = [json.loads(t) for (t,) in self._con.execute("SELECT row FROM points")]
        return sorted(rows, key=self.sort_key)

    def export_csv(self) -> Path | None:
        """Rewrite ``results.csv`` from the database, atomically, under the write lock."""
        if self.csv_path is None:
            return None
        with self._write():
            rows = self.rows()
            write_csv(self.csv_path, rows, self.columns)
        return self.csv_path

    def close(self) -> None:
        try:
            self._con.close()
        except sqlite3.Error as exc:  # the last checkpoint of the journal met a full disk
            log.warning("closing %s: %s (the committed points are kept)", self.db_path, exc)

    def __enter__(self) -> ResultsStore:
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()
