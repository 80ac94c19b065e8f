"""The one signal guard: what Ctrl-C, SIGTERM and SIGHUP do to a run or a study.

A study's parent process turns SIGTERM and SIGHUP into exceptions (:func:`as_interrupts`), so that
every way of ending it -- Ctrl-C (:class:`KeyboardInterrupt`), ``kill`` (:class:`Terminated`),
a closed terminal (:class:`HungUp`) -- ends it the same way: finished results kept, workers ended,
the exit status 128 + the signal number and the command that resumes it.

Some code must not be cut in half by such an exception: an Exudyn solve (a Python exception
inside a user function becomes a "solver error" and a failed run), a store's write, a search's
ask/tell bookkeeping. Within :func:`deferred` the signals are only noted; the code may look at the
list of noted signals (the simulation stops its solver at the next step), and at the end of the
block the original handlers run for each noted signal -- raising the exception there, outside
the critical part.

Both only act in the main thread (the only one that receives signals) and only on signals with a
Python handler (an ignored signal stays ignored).
"""

from __future__ import annotations

import signal
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any

__all__ = ["TERMINATING", "HungUp", "Terminated", "as_interrupts", "deferred", "exit_code",
           "interrupt_signal"]


class Terminated(KeyboardInterrupt):
    """SIGTERM in the main thread (raised by the handler of :func:`as_interrupts`)."""

    signum = signal.SIGTERM


class HungUp(KeyboardInterrupt):
    """SIGHUP (the terminal went away) in the main thread (the handler of :func:`as_interrupts`)."""

    signum = signal.SIGHUP


#: the signals that end a run or study as an interruption (SIGINT raises KeyboardInterrupt itself)
TERMINATING: dict[int, type[KeyboardInterrupt]] = {signal.SIGTERM: Terminated,
                                                   signal.SIGHUP: HungUp}


def interrupt_signal(exc: BaseException) -> int:
    """The signal number behind an interruption: SIGTERM/SIGHUP for :class:`Terminated`/
    :class:`HungUp` (or any exception with a ``signum``), else SIGINT."""
    return int(getattr(exc, "signum", signal.SIGINT))


def exit_code(exc: BaseException) -> int:
    """128 + the signal number: what a shell reports for a process ended by that signal."""
    return 128 + interrupt_signal(exc)


def _raise_for(signum: int, _frame: Any) -> None:
    raise TERMINATING[signum]()


def _main_thread() -> bool:
    return threading.current_thread() is threading.main_thread()


@contextmanager
def as_interrupts() -> Iterator[None]:
    """Within the block SIGTERM raises :class:`Terminated` and SIGHUP :class:`HungUp` (both
    KeyboardInterrupts), where they still have their default handlers (main thread only)."""
    if not _main_thread():
        yield
        return
    saved = {}
    for signum in TERMINATING:
        if signal.getsignal(signum) is signal.SIG_DFL:
            saved[signum] = signal.signal(signum, _raise_for)
    try:
        yield
    finally:
        for signum, handler in saved.items():
            signal.signal(signum, handler)


@contextmanager
def deferred() -> Iterator[list[int]]:
    """Within the block SIGINT, SIGTERM and SIGHUP (those with a Python handler) are only noted
    in the yielded list; at the end the original handlers are back and run once for each noted
    signal, in the order noted (raising KeyboardInterrupt, :class:`Terminated`, ...)."""
    noted: list[int] = []
    if not _main_thread():
        yield noted
        return
    saved = {}
    for signum in (signal.SIGINT, *TERMINATING):
        handler = signal.getsignal(signum)
        if callable(handler):
            saved[signum] = handler
            signal.signal(signum, lambda s, _frame: noted.append(s))
    try:
        yield noted
    finally:
        for signum, handler in saved.items():
            signal.signal(signum, handler)
        for signum in dict.fromkeys(noted):
            handler = saved.get(signum)
            if callable(handler):
                handler(signum, None)
