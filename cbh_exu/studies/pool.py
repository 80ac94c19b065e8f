"""The worker pool of a study, and what the parent does with SIGINT/SIGTERM.

:class:`WorkerPool` wraps a ``ProcessPoolExecutor`` with the spawn start method (nothing is
inherited: every worker imports the package anew, as on every platform). Its workers

- ignore SIGINT: Ctrl-C goes to the whole process group, the parent decides (finish the running
  points, or end them at a second Ctrl-C);
- end when their parent ends, whatever ended it (Ctrl-C, SIGTERM, SIGKILL, a crash): a watchdog
  thread in each worker exits the process when ``os.getppid()`` changes (checked every
  :data:`WATCHDOG_PERIOD_S`), and on Linux ``PR_SET_PDEATHSIG`` makes the kernel send SIGKILL at
  once (only for pools started from the main thread: the kernel ties it to the starting thread).
  With the workers gone, the pipe of multiprocessing's resource tracker closes and the tracker
  ends too;
- import exudyn (slow) once, not once per point.

:func:`get_pool` keeps a pool per size for the next sweep of the process (task=optimize runs
several); :func:`shutdown_pools` (also at exit) ends them; :func:`map_in_workers` runs a list of
calls on a kept pool (task=robustness, continuation). :func:`sigterm_as_interrupt` makes
SIGTERM raise :class:`Terminated` (a ``KeyboardInterrupt``) in the main thread, so that a study
ends as after Ctrl-C: finished points kept, workers ended, exit status 128 + 15.
"""

from __future__ import annotations

import atexit
import ctypes
import ctypes.util
import multiprocessing as mp
import os
import signal
import sys
import threading
import time
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import Future, ProcessPoolExecutor
from contextlib import contextmanager
from typing import Any

__all__ = [
    "Terminated",
    "WorkerPool",
    "drop",
    "get_pool",
    "interrupt_signal",
    "map_in_workers",
    "preload_exudyn",
    "release",
    "shutdown_pools",
    "sigterm_as_interrupt",
]

#: [s] how often a worker checks that its parent still lives
WATCHDOG_PERIOD_S = 0.25
_PR_SET_PDEATHSIG = 1


class Terminated(KeyboardInterrupt):
    """SIGTERM in a study's parent (raised by the handler of :func:`sigterm_as_interrupt`)."""

    signum = signal.SIGTERM


def interrupt_signal(exc: BaseException) -> int:
    """The signal number behind an interruption: SIGTERM for :class:`Terminated`, else SIGINT."""
    return int(getattr(exc, "signum", signal.SIGINT))


# ------------------------------------------------------------------------------------------------
# worker side


def _set_parent_death_signal() -> None:
    """Linux: the kernel sends SIGKILL to this process when its parent thread ends."""
    if not sys.platform.startswith("linux"):
        return
    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6", use_errno=True)
        libc.prctl(_PR_SET_PDEATHSIG, int(signal.SIGKILL), 0, 0, 0)
    except (OSError, AttributeError):  # pragma: no cover -- the watchdog still covers it
        pass


def _watch_parent(parent_pid: int) -> None:
    while True:
        if os.getppid() != parent_pid:
            os._exit(1)  # the parent is gone: nobody takes our result
        time.sleep(WATCHDOG_PERIOD_S)


def preload_exudyn() -> None:
    """The default worker initializer: pay the (slow) exudyn import once per worker."""
    import exudyn  # noqa: F401


def _worker_init(parent_pid: int, death_signal: bool,
                 initializer: Callable[[], None] | None) -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    if death_signal:
        _set_parent_death_signal()
    if os.getppid() != parent_pid:  # the parent died before the line above
        os._exit(1)
    threading.Thread(target=_watch_parent, args=(parent_pid,), name="parent-watchdog",
                     daemon=True).start()
    if initializer is not None:
        initializer()


# ------------------------------------------------------------------------------------------------
# parent side


class WorkerPool:
    """``n_workers`` spawned processes; ``initializer`` (picklable) runs once in each.

    Use :meth:`shutdown` (let running calls end) or :meth:`terminate` (end them now) when done,
    or :func:`get_pool` to keep one for the next study of the process.
    """

    def __init__(self, n_workers: int,
                 initializer: Callable[[], None] | None = preload_exudyn) -> None:
        self.n_workers = n_workers
        self.initializer = initializer
        self.main_thread = threading.current_thread() is threading.main_thread()
        self._ex = ProcessPoolExecutor(
            max_workers=n_workers, mp_context=mp.get_context("spawn"), initializer=_worker_init,
            initargs=(os.getpid(), self.main_thread, initializer))

    def submit(self, fn: Callable[..., Any], *args: Any) -> Future:
        """Run ``fn(*args)`` in a worker; RuntimeError (BrokenProcessPool) for a broken pool."""
        return self._ex.submit(fn, *args)

    def pids(self) -> list[int]:
        """The worker processes' ids (those started so far)."""
        return [p.pid for p in list(getattr(self._ex, "_processes", {}).values()) if p.pid]

    def terminate(self) -> None:
        """End every worker at once (SIGKILL: the parent keeps the results) and the pool."""
        procs = list(getattr(self._ex, "_processes", {}).values())
        for p in procs:
            try:
                p.kill()
            except (OSError, ValueError):  # already gone or closed
                pass
        self._ex.shutdown(wait=True, cancel_futures=True)
        for p in procs:
            try:
                p.join(timeout=5.0)
            except (OSError, ValueError, AssertionError):
                pass

    def shutdown(self) -> None:
        """Cancel what has not started, let the running calls end, end the workers."""
        self._ex.shutdown(wait=True, cancel_futures=True)


_POOLS: dict[tuple[int, Any], WorkerPool] = {}


def get_pool(n_workers: int, initializer: Callable[[], None] | None = preload_exudyn,
             *, fresh: bool = False) -> WorkerPool:
    """A pool of ``n_workers``: the one kept from an earlier sweep of this process, or a new one.

    Pools started outside the main thread are not kept (their parent-death signal would follow
    the starting thread): call :meth:`WorkerPool.shutdown` on them, or :func:`release`.
    """
    key = (n_workers, initializer)
    pool = None if fresh else _POOLS.get(key)
    if pool is None:
        pool = WorkerPool(n_workers, initializer)
        if pool.main_thread:
            old = _POOLS.pop(key, None)
            if old is not None:
                old.terminate()
            _POOLS[key] = pool
    return pool


def release(pool: WorkerPool) -> None:
    """After a sweep: keep a main-thread pool for the next one, shut any other down."""
    if _POOLS.get((pool.n_workers, pool.initializer)) is not pool:
        pool.shutdown()


def drop(pool: WorkerPool) -> None:
    """Forget a pool (broken or terminated) so that the next :func:`get_pool` starts a new one."""
    if _POOLS.get((pool.n_workers, pool.initializer)) is pool:
        del _POOLS[(pool.n_workers, pool.initializer)]


def map_in_workers(fn: Callable[..., Any], calls: Sequence[tuple], n_workers: int) -> list[Any]:
    """``[fn(*args) for args in calls]`` on a kept pool of ``n_workers``, results in order.

    Ctrl-C or SIGTERM (see :func:`sigterm_as_interrupt`) ends the workers at once and is raised
    again; an exception of a call is raised when its result is taken (the pool stays usable).
    """
    pool = get_pool(n_workers)
    try:
        with sigterm_as_interrupt():
            try:
                futures = [pool.submit(fn, *args) for args in calls]
            except RuntimeError:  # a kept pool broken by a worker that died: a new one
                drop(pool)
                pool = get_pool(n_workers, fresh=True)
                futures = [pool.submit(fn, *args) for args in calls]
            return [f.result() for f in futures]
    except KeyboardInterrupt:
        drop(pool)
        pool.terminate()
        raise
    finally:
        release(pool)


@atexit.register
def shutdown_pools() -> None:
    """End every kept pool (at exit, and whenever a caller wants no worker left)."""
    for pool in list(_POOLS.values()):
        pool.shutdown()
    _POOLS.clear()


def _raise_terminated(signum: int, frame: Any) -> None:
    raise Terminated()


@contextmanager
def sigterm_as_interrupt() -> Iterator[None]:
    """Within the block SIGTERM raises :class:`Terminated` (main thread, default handler only)."""
    if (threading.current_thread() is not threading.main_thread()
            or signal.getsignal(signal.SIGTERM) is not signal.SIG_DFL):
        yield
        return
    signal.signal(signal.SIGTERM, _raise_terminated)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, signal.SIG_DFL)
