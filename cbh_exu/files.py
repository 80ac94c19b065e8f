"""Writing a result file safely: atomically, readable by collaborators, with honest errors.

Every file this package writes into a run folder (tables, configs, designs, plots' data, the
FMU) goes through :func:`atomic_write`: a temporary file in the same folder, then
``os.replace``, so a reader (another process, a crash, a full disk) sees the old file or the new
one, never a part. The temporary file of :func:`tempfile.mkstemp` is private (mode 0600); the
result gets the mode a plain ``open()`` would have given it (0666 minus the umask), so that
collaborators on a shared file system can read a study's files as they read everything else.

:func:`disk_problem` turns the errors of a full or read-only disk (ENOSPC, EFBIG from a file
size limit, EROFS, EDQUOT, EACCES, EIO) into one line that says what they are;
:func:`check_writable` asks before a study computes anything whether its folder can take files
(a read-only file system, a folder or file without write permission), so that no computed result
is lost to a write that was bound to fail.
"""

from __future__ import annotations

import errno
import os
import tempfile
from pathlib import Path
from typing import IO, Any

__all__ = ["DISK_ERRNOS", "atomic_open", "atomic_write", "check_writable", "disk_problem",
           "file_mode"]

#: errno → what it means for a result file
DISK_ERRNOS: dict[int, str] = {
    errno.ENOSPC: "no space left on the device",
    errno.EFBIG: "the file is larger than this process may write (a file-size limit, ulimit -f)",
    errno.EROFS: "the file system is read-only",
    errno.EDQUOT: "the disk quota is exceeded",
    errno.EACCES: "permission denied",
    errno.EPERM: "operation not permitted",
    errno.EIO: "an input/output error of the disk",
}


def file_mode() -> int:
    """The mode of a new file: 0666 minus the process's umask."""
    mask = os.umask(0)
    os.umask(mask)
    return 0o666 & ~mask


def atomic_write(path: str | Path, data: str | bytes, *, encoding: str = "utf-8") -> Path:
    """Write ``data`` (text or bytes) to ``path`` atomically (module docstring)."""
    mode = "wb" if isinstance(data, bytes) else "w"
    with atomic_open(path, mode, encoding=None if mode == "wb" else encoding) as fh:
        fh.write(data)
    return Path(path)


class atomic_open:  # noqa: N801 -- used like open()
    """``with atomic_open(path, "w") as fh: ...``: the file appears at ``path`` complete when the
    block ends without an exception (module docstring); nothing is left behind otherwise."""

    def __init__(self, path: str | Path, mode: str = "w", *, encoding: str | None = "utf-8",
                 newline: str | None = None) -> None:
        if mode not in ("w", "wb"):
            raise ValueError(f"atomic_open writes new files: mode 'w' or 'wb' (got {mode!r})")
        self.path = Path(path)
        self.mode, self.encoding, self.newline = mode, encoding, newline
        self._tmp = ""
        self._fh: IO[Any] | None = None

    def __enter__(self) -> IO[Any]:
        fd, self._tmp = tempfile.mkstemp(prefix=f".{self.path.name}.", suffix=".tmp",
                                         dir=self.path.parent)
        try:
            os.fchmod(fd, file_mode())
            self._fh = os.fdopen(fd, self.mode, encoding=None if "b" in self.mode
                                 else self.encoding, newline=self.newline)
        except BaseException:
            os.close(fd)
            Path(self._tmp).unlink(missing_ok=True)
            raise
        return self._fh

    def __exit__(self, exc_type: Any, exc: Any, tb: Any) -> None:
        assert self._fh is not None
        try:
            self._fh.close()
            if exc_type is None:
                os.replace(self._tmp, self.path)
        except OSError as err:  # a full disk shows at close (the buffer's last write)
            raise _named(err, self.path) from None
        finally:
            if exc_type is not None or Path(self._tmp).exists():
                Path(self._tmp).unlink(missing_ok=True)
        if isinstance(exc, OSError) and not exc.filename:  # a write in the block: name the file
            raise _named(exc, self.path) from None


def _named(err: OSError, path: Path) -> OSError:
    """``err`` with ``path`` as its file name (a failed ``write`` names no file)."""
    if err.filename or err.errno is None:
        return err
    return type(err)(err.errno, err.strerror or os.strerror(err.errno), str(path))


def _read_only_fs(path: Path) -> bool:
    try:
        return bool(os.statvfs(path).f_flag & os.ST_RDONLY)
    except OSError:
        return False


def check_writable(folder: str | Path, *files: str | Path) -> None:
    """Raise :class:`OSError` (EROFS, EACCES or ENOTDIR, naming the path) when new files cannot
    be made in ``folder`` (or, when it does not exist yet, in its nearest existing parent: a
    file there is ENOTDIR) or when one of ``files`` that exists cannot be written. Asked before
    a study computes anything; a full disk is not foreseen here (:func:`disk_problem` names it
    when a write meets it)."""
    folder = Path(folder)
    here = folder
    while not here.exists() and here != here.parent:
        here = here.parent
    if not here.is_dir():
        raise NotADirectoryError(errno.ENOTDIR, os.strerror(errno.ENOTDIR), str(folder))
    for path in (here, *(Path(f) for f in files)):
        if path is not here and not path.exists():
            continue
        if _read_only_fs(path):
            raise OSError(errno.EROFS, os.strerror(errno.EROFS), str(path))
        if path.is_dir() and not os.access(path, os.W_OK | os.X_OK) or (
                not path.is_dir() and not os.access(path, os.W_OK)):
            raise OSError(errno.EACCES, os.strerror(errno.EACCES), str(path))


def disk_problem(exc: BaseException, *, resume: str = "") -> str | None:
    """One line for an error of a full or read-only disk (None for other errors):
    ``cannot write <file>: no space left on the device; ...``. ``resume`` (a command) is
    appended as what to run once there is room."""
    chain: list[BaseException] = []
    e: BaseException | None = exc
    while e is not None and e not in chain:
        chain.append(e)
        e = e.__cause__ or e.__context__
    for x in chain:
        code = getattr(x, "errno", None)
        if isinstance(x, OSError) and code in DISK_ERRNOS:
            where = f" {x.filename}" if getattr(x, "filename", None) else ""
            tail = f"; finished results are kept, resume with: {resume}" if resume else ""
            return f"cannot write{where}: {DISK_ERRNOS[code]}{tail}"
        text = str(x).lower()
        if "database or disk is full" in text:
            return "cannot write the results database: no space left on the device (or a" \
                   " file-size limit)" + (f"; finished results are kept, resume with: {resume}"
                                          if resume else "")
    return None

