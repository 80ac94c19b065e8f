"""The one worker pool of every study, and its one ``map``.

:func:`map` runs ``fn`` over a (lazy) sequence of items on spawned worker processes and hands each
result to the caller as it is ready, in input order or as finished. Every study fans out through
it (sweeps, searches, robustness, sensitivity, the gait map, the fidelity comparison, the
continuation's branches); none brings a pool or signal handling of its own.

Workers (:class:`WorkerPool`, a ``ProcessPoolExecutor`` with the spawn start method: nothing is
inherited, every worker imports the package anew, as on every platform)

- ignore SIGINT: Ctrl-C goes to the whole process group, the parent decides;
- end when their parent ends, whatever ended it (Ctrl-C, SIGTERM, SIGKILL, a crash): a watchdog
  thread in each worker exits the process when ``os.getppid()`` changes (checked every
  :data:`WATCHDOG_PERIOD_S`), and on Linux ``PR_SET_PDEATHSIG`` makes the kernel send SIGKILL at
  once (pools started from the main thread: the kernel ties it to the starting thread). With the
  workers gone, multiprocessing's resource tracker ends too;
- import exudyn (slow) once, not once per item; a pool per size is kept for the next study of
  the process (:func:`get_pool`; task=optimize runs several sweeps), ended at exit.

What :func:`map` promises:

- **the same answers serial or parallel**: ``workers`` = 1 runs the items in this process in
  the same order, with the same ``window`` of items taken ahead (a search's sampler sees the same
  history); ``ordered`` delivers in input order;
- **a crashed worker costs nothing but time**: every item in flight when a worker died
  (a segfault, the out-of-memory killer) is run again, each alone in a fresh worker; an item
  whose worker dies again is delivered as :class:`Lost` (not evaluated, for the caller to leave
  unstored), never as a failed result;
- **interruptions keep what finished**: Ctrl-C stops taking items, lets the running ones finish
  and delivers them (a second Ctrl-C ends them at once), then raises :class:`Interrupted`;
  SIGTERM or SIGHUP end the workers at once and raise it too (the caller's finished results are
  stored; its exit status is 128 + the signal); the caller's ``on_result`` and the taking of the
  next item run inside :func:`cbh_exu.signals.deferred`, so neither is cut in half;
- **workers at most the cores**: more are capped at ``os.cpu_count()`` with a log note (more
  processes than cores only share them, and each holds an Exudyn model).
"""

from __future__ import annotations

import atexit
import ctypes
import ctypes.util
import logging
import multiprocessing as mp
import os
import signal
import sys
import threading
import time
from collections import deque
from collections.abc import Callable, Iterable, Iterator
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass
from typing import Any

from ..signals import as_interrupts, deferred, interrupt_signal

__all__ = ["Interrupted", "Lost", "WorkerPool", "cores", "get_pool", "kill_workers", "map",
           "n_workers", "preload_exudyn", "progress_bar", "shutdown_pools"]

log = logging.getLogger(__name__)

#: [s] how often a worker checks that its parent still lives
WATCHDOG_PERIOD_S = 0.25
_PR_SET_PDEATHSIG = 1


class Interrupted(KeyboardInterrupt):
    """Ctrl-C (``signum`` SIGINT), SIGTERM or SIGHUP during :func:`map`; every result that
    finished was delivered first."""

    def __init__(self, signum: int = signal.SIGINT) -> None:
        super().__init__(signum)
        self.signum = int(signum)

    @property
    def exit_code(self) -> int:
        """128 + the signal number, as a shell reports a process ended by that signal."""
        return 128 + self.signum


@dataclass(frozen=True)
class Lost:
    """The result of an item whose worker died twice: it was not evaluated (``reason`` says how
    the worker ended); the caller leaves it out (a study's resume computes it again)."""

    reason: str


def progress_bar(**kwargs: Any) -> Any:
    """A tqdm bar of a study's evaluations (``kwargs``: tqdm's), on stderr: the notebook widget
    where ipywidgets is importable, else the console bar (``tqdm.auto`` without ipywidgets warns
    "IProgress not found" in a Jupyter kernel before falling back to it)."""
    import importlib.util

    if importlib.util.find_spec("ipywidgets") is not None:
        from tqdm.auto import tqdm
    else:
        from tqdm import tqdm
    return tqdm(file=sys.stderr, **kwargs)


def cores() -> int:
    """The cores this process may use."""
    try:
        return len(os.sched_getaffinity(0))
    except (AttributeError, OSError):  # pragma: no cover -- not Linux
        return os.cpu_count() or 1


_CAPPED: set[tuple[int, int]] = set()  # (workers asked, cores) already noted in the log


def n_workers(workers: int | None, n_items: int | None = None) -> int:
    """Processes for ``n_items`` items: ``workers`` (None = all cores), at most the cores (a
    note in the log when capped, once per process: task=optimize maps many sweeps) and the
    items, at least 1."""
    have = cores()
    n = have if workers is None else int(workers)
    if n > have:
        if (n, have) not in _CAPPED:
            _CAPPED.add((n, have))
            log.info("workers=%d capped at the %d cores of this machine", n, have)
        n = have
    if n_items is not None:
        n = min(n, n_items)
    return max(1, n)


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
                 initializer: Callable[[], None] | None,
                 chains: dict[str, Any] | None = None) -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    if chains:  # beam kinds the parent registered at run time
        from ..beams.registry import BEAMS

        BEAMS.update(chains)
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


def _registered_chains() -> dict[str, Any]:
    """The beam kinds registered at run time (beyond the built-in ones): spawned workers start
    from the package as imported, so they get these at start (their builders must pickle:
    module-level functions)."""
    from ..beams.registry import BEAMS, BUILT_IN

    return {k: v for k, v in BEAMS.items() if BUILT_IN.get(k) is not v}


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
        self.chains = _registered_chains()
        self._ex = ProcessPoolExecutor(
            max_workers=n_workers, mp_context=mp.get_context("spawn"), initializer=_worker_init,
            initargs=(os.getpid(), self.main_thread, initializer, self.chains))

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
    if pool is not None and pool.chains != _registered_chains():
        pool = None  # a beam kind registered since: workers that know it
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


@atexit.register
def shutdown_pools() -> None:
    """End every kept pool (at exit, and whenever a caller wants no worker left)."""
    for key, pool in list(_POOLS.items()):
        pool.shutdown()
        _POOLS.pop(key, None)


def kill_workers() -> None:
    """SIGKILL the workers of every kept pool now (no exception: safe in a signal handler while
    :func:`shutdown_pools` waits for them; the pools then end as broken ones)."""
    for pool in list(_POOLS.values()):
        for pid in pool.pids():
            try:
                os.kill(pid, signal.SIGKILL)
            except OSError:  # already gone
                pass


# ------------------------------------------------------------------------------------------------
# the one map


def map(fn: Callable[[Any], Any], items: Iterable[Any], *, workers: int | None = None,  # noqa: A001
        ordered: bool = True, window: int | None = None,
        on_result: Callable[[int, Any, Any], None] | None = None,
        progress: str | None = None) -> list[Any] | None:
    """``fn(item)`` for every item on ``workers`` processes (module docstring).

    ``items`` may be lazy (a generator): an item is taken when there is room for it, at most
    ``window`` (default: the number of processes) in flight; taking it runs inside
    :func:`cbh_exu.signals.deferred`. ``on_result(index, item, result)`` gets each result
    (a :class:`Lost` for an item whose worker died twice) in input order (``ordered``) or as
    finished, inside :func:`~cbh_exu.signals.deferred`; without it the results are returned as a
    list in input order. ``fn`` and the items must be picklable (a module-level function or a
    ``functools.partial``). An exception raised by ``fn`` itself propagates (a bug: ``fn`` is
    meant to never raise, as :func:`cbh_exu.evaluate.evaluate`). Raises :class:`Interrupted`
    after Ctrl-C, SIGTERM or SIGHUP, once every finished result was delivered. ``progress``: the
    description of a bar (:func:`progress_bar`) that counts the delivered results.
    """
    n_items = len(items) if hasattr(items, "__len__") else None  # type: ignore[arg-type]
    n = n_workers(workers, n_items)
    win = max(1, int(window) if window is not None else n)
    collected: dict[int, Any] = {}
    bar = progress_bar(total=n_items, desc=progress, unit="run") if progress else None

    def deliver(i: int, item: Any, result: Any) -> None:
        if bar is not None:
            bar.update(1)
        if on_result is None:
            collected[i] = result
        else:
            with deferred():
                on_result(i, item, result)

    try:
        with as_interrupts():
            if n <= 1:
                _serial(fn, iter(items), win, deliver)
            else:
                _Parallel(fn, iter(items), n, win, ordered, deliver).run()
    finally:
        if bar is not None:
            bar.close()
    if on_result is None:
        return [collected[i] for i in sorted(collected)]
    return None


def _take(it: Iterator[Any]) -> tuple[bool, Any]:
    """The next item (taken with signals deferred), or (False, None) at the end."""
    with deferred():
        try:
            return True, next(it)
        except StopIteration:
            return False, None


def _serial(fn: Callable[[Any], Any], it: Iterator[Any], window: int,
            deliver: Callable[[int, Any, Any], None]) -> None:
    """In this process, in order, ``window`` items taken ahead (as the parallel map does)."""
    ahead: deque[tuple[int, Any]] = deque()
    index, more = 0, True
    try:
        while True:
            while more and len(ahead) < window:
                more, item = _take(it)
                if more:
                    ahead.append((index, item))
                    index += 1
            if not ahead:
                return
            i, item = ahead[0]
            result = fn(item)
            ahead.popleft()
            deliver(i, item, result)
    except KeyboardInterrupt as exc:
        raise Interrupted(interrupt_signal(exc)) from None


class _Parallel:
    """The parallel :func:`map`: a kept pool, a fresh single-worker pool for re-runs."""

    def __init__(self, fn: Callable[[Any], Any], it: Iterator[Any], n: int, window: int,
                 ordered: bool, deliver: Callable[[int, Any, Any], None]) -> None:
        self.fn, self.it, self.n, self.window = fn, it, n, window
        self.ordered, self.deliver = ordered, deliver
        self.pool = get_pool(n)
        self.running: dict[Future, tuple[int, Any]] = {}
        self.rerun: deque[tuple[int, Any]] = deque()  # items in flight when a worker died
        self.rerun_pool: WorkerPool | None = None
        self.rerun_future: Future | None = None
        self.rerun_item: tuple[int, Any] | None = None
        self.done: dict[int, tuple[Any, Any]] = {}  # finished, not yet delivered (ordered)
        self.next_out = 0  # the next index to deliver (ordered)
        self.taken = 0
        self.more = True
        self.stopping = False

    # -- the loop ---------------------------------------------------------------------------
    def run(self) -> None:
        try:
            self._loop()
        except KeyboardInterrupt as exc:
            signum = interrupt_signal(exc)
            try:
                if signum == signal.SIGINT and (self.running or self.rerun_future):
                    self._drain()
            except KeyboardInterrupt as again:  # a second Ctrl-C, or SIGTERM: end them now
                signum = interrupt_signal(again)
            finally:
                self._end(terminate=True)
            raise Interrupted(signum) from None
        except BaseException:
            self._end(terminate=True)
            raise
        self._end(terminate=False)

    def in_flight(self) -> int:
        """Items taken and not yet delivered."""
        return (len(self.running) + len(self.done) + len(self.rerun)
                + (self.rerun_future is not None))

    def _loop(self) -> None:
        while True:
            self._fill()
            waiting = list(self.running) + ([self.rerun_future] if self.rerun_future else [])
            if not waiting:
                self._flush(final=True)
                return
            finished, _ = wait(waiting, return_when=FIRST_COMPLETED)
            for fut in finished:
                self._finished(fut)
            self._flush()

    def _fill(self) -> None:
        """Take items while there is room; start the next re-run when none is running."""
        while not self.stopping and self.more and self.in_flight() < self.window:
            self.more, item = _take(self.it)
            if not self.more:
                break
            self._submit(self.taken, item)
            self.taken += 1
        if self.rerun_future is None and self.rerun and not self.stopping:
            self.rerun_item = self.rerun.popleft()
            if self.rerun_pool is None:
                self.rerun_pool = WorkerPool(1)
            self.rerun_future = self.rerun_pool.submit(self.fn, self.rerun_item[1])

    def _submit(self, i: int, item: Any) -> None:
        try:
            fut = self.pool.submit(self.fn, item)
        except (BrokenProcessPool, RuntimeError):  # a kept pool broken earlier: a new one
            self._renew()
            fut = self.pool.submit(self.fn, item)
        self.running[fut] = (i, item)

    def _renew(self) -> None:
        drop(self.pool)
        self.pool.terminate()
        self.pool = get_pool(self.n, fresh=True)

    def _finished(self, fut: Future) -> None:
        if fut is self.rerun_future:
            i, item = self.rerun_item  # type: ignore[misc]
            self.rerun_future = self.rerun_item = None
            try:
                result = fut.result()
            except BrokenProcessPool as exc:
                reason = f"its worker died twice ({_why(exc)})"
                log.warning("item %d: %s; it is left out", i, reason)
                result = Lost(reason)
                self.rerun_pool.terminate()  # type: ignore[union-attr]
                self.rerun_pool = None
            self._done(i, item, result)
            return
        if fut not in self.running:  # broken with another one of this wait: already re-queued
            return
        i, item = self.running.pop(fut)
        try:
            result = fut.result()
        except BrokenProcessPool as exc:
            # every item in flight on the broken pool: each runs again, alone in a fresh worker
            lost = [(i, item)] + [self.running.pop(f) for f in list(self.running)]
            log.warning("a worker died (%s); %d item(s) in flight run again, each alone",
                        _why(exc), len(lost))
            self.rerun.extend(sorted(lost, key=lambda x: x[0]))
            self._renew()
            return
        self._done(i, item, result)

    def _done(self, i: int, item: Any, result: Any) -> None:
        if self.ordered:
            self.done[i] = (item, result)
        else:
            self.deliver(i, item, result)

    def _flush(self, final: bool = False) -> None:
        """Deliver the finished results whose turn it is (ordered); all of them at the end."""
        if not self.ordered:
            return
        while self.next_out in self.done:
            item, result = self.done.pop(self.next_out)
            self.deliver(self.next_out, item, result)
            self.next_out += 1
            # the next item is taken right after each delivery, as the serial map does: a lazy
            # producer (a search's asks) then sees the same results before each item
            self._fill()
        if final or self.stopping:
            for i in sorted(self.done):
                item, result = self.done.pop(i)
                self.deliver(i, item, result)

    def _drain(self) -> None:
        """After the first Ctrl-C: no new items; the running ones finish and are delivered (a
        second Ctrl-C ends them)."""
        self.stopping = True
        for fut in list(self.running):
            if fut.cancel():
                self.running.pop(fut)
        n = len(self.running) + (self.rerun_future is not None)
        log.warning("interrupted: finishing %d running item(s), Ctrl-C again to end them;"
                    " finished results are kept", n)
        with as_interrupts():
            while self.running or self.rerun_future:
                waiting = list(self.running) + ([self.rerun_future] if self.rerun_future
                                                else [])
                finished, _ = wait(waiting, return_when=FIRST_COMPLETED)
                for fut in finished:
                    if fut is self.rerun_future:
                        self.rerun_future = None
                        try:
                            i, item = self.rerun_item  # type: ignore[misc]
                            self._done(i, item, fut.result())
                        except BrokenProcessPool:
                            pass  # left for the resume
                        continue
                    i, item = self.running.pop(fut)
                    try:
                        self._done(i, item, fut.result())
                    except BrokenProcessPool:
                        pass  # left for the resume
                self._flush()

    def _end(self, terminate: bool) -> None:
        if self.rerun_pool is not None:
            self.rerun_pool.terminate()
        if terminate:
            drop(self.pool)
            self.pool.terminate()
        else:
            release(self.pool)


def _why(exc: BaseException) -> str:
    text = str(exc).strip().splitlines()
    return f"{type(exc).__name__}: {text[0]}" if text else type(exc).__name__
