"""Processes as the kernel sees them (Linux ``/proc``): who is alive in a session, who is a child.

Independent of the package: the tests that check that no worker outlives its parent read the
process table directly instead of asking the pool that is under test.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable, Sequence
from pathlib import Path

PROC = Path("/proc")
HAVE_PROC = PROC.is_dir() and sys.platform.startswith("linux")


def _stat(pid: int) -> tuple[str, int, int] | None:
    """(state, parent pid, session id) of a process, None when it is gone."""
    try:
        text = (PROC / str(pid) / "stat").read_text()
    except OSError:
        return None
    fields = text[text.rindex(")") + 2:].split()  # after "pid (comm) "
    return fields[0], int(fields[1]), int(fields[3])


def _pids() -> list[int]:
    return [int(p.name) for p in PROC.iterdir() if p.name.isdigit()]


def alive(pid: int) -> bool:
    """True when ``pid`` runs (a zombie, ended but not yet reaped, does not count)."""
    st = _stat(pid)
    return st is not None and st[0] != "Z"


def cmdline(pid: int) -> str:
    try:
        return (PROC / str(pid) / "cmdline").read_bytes().replace(b"\0", b" ").decode(
            errors="replace").strip()
    except OSError:
        return ""


def session_members(sid: int) -> list[int]:
    """Live processes of session ``sid`` (started with ``start_new_session=True``: sid = pid)."""
    return [p for p in _pids() if (st := _stat(p)) is not None and st[2] == sid and st[0] != "Z"]


def children(pid: int) -> list[int]:
    """Live direct children of ``pid``."""
    return [p for p in _pids() if (st := _stat(p)) is not None and st[1] == pid and st[0] != "Z"]


def wait_for(cond: Callable[[], bool], timeout: float, every: float = 0.05) -> bool:
    """Poll ``cond`` until true or ``timeout`` seconds passed; the last value of ``cond``."""
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if cond():
            return True
        time.sleep(every)
    return cond()


def start(args: Sequence[str], *, cwd: Path, env: dict[str, str] | None = None
          ) -> subprocess.Popen:
    """A process in its own session (its own process group: Ctrl-C is ``killpg(pid, SIGINT)``).

    Its stdout/stderr go to files (``proc.out_path``/``proc.err_path`` in a temporary folder, never
    in ``cwd``, which may be the checkout), not pipes: a child that outlives it would hold a pipe
    open and make reading it wait for that child.
    """
    folder = Path(tempfile.mkdtemp(prefix="cbh_exu-proc-"))
    out_path, err_path = folder / "stdout.txt", folder / "stderr.txt"
    with out_path.open("w") as out, err_path.open("w") as err:
        proc = subprocess.Popen(list(args), cwd=cwd, env=env, start_new_session=True,
                                stdin=subprocess.DEVNULL, stdout=out, stderr=err, text=True)
    proc.out_path, proc.err_path = out_path, err_path  # type: ignore[attr-defined]
    return proc


def reap(proc: subprocess.Popen, timeout: float) -> tuple[int, str, str]:
    """Wait (bounded) for ``proc`` alone; kill its session if it hangs. (code, stdout, stderr);
    the temporary folder of its output files is removed."""
    import shutil

    try:
        proc.wait(timeout=timeout)
    except subprocess.TimeoutExpired:
        kill_session(proc.pid)
        proc.wait(timeout=30)
    out, err = proc.out_path.read_text(), proc.err_path.read_text()  # type: ignore[attr-defined]
    shutil.rmtree(proc.out_path.parent, ignore_errors=True)  # type: ignore[attr-defined]
    return proc.returncode, out, err


def kill_session(sid: int) -> None:
    """SIGKILL every live process of session ``sid`` (cleanup after a failed check)."""
    for p in session_members(sid):
        try:
            os.kill(p, signal.SIGKILL)
        except OSError:
            pass
