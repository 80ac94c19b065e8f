"""Session-wide pytest settings: no process outlives the test session.

At the end of the session the worker pools that cbh_exu keeps for the next sweep of the process
(:mod:`cbh_exu.studies.pool`) are shut down, and the session fails if a child process of pytest
still runs then (multiprocessing's resource tracker excepted: it ends with this process). A test
that leaves a process behind is a bug, reported here with the process's command line.

The session used to end with ``os._exit`` to hide a "corrupted double-linked list" abort seen once
at interpreter teardown after the FMU tests; that skipped the pool shutdown and left the workers
and the resource tracker running (PPID 1). The interpreter now tears down normally.
"""

from __future__ import annotations

import os

import pytest
from support.processes import HAVE_PROC, children, cmdline, wait_for


def _left_over() -> list[int]:
    return [p for p in children(os.getpid()) if "resource_tracker" not in cmdline(p)]


def pytest_sessionfinish(session: pytest.Session, exitstatus: int) -> None:
    try:
        from cbh_exu.studies.pool import shutdown_pools
    except ImportError:  # pragma: no cover -- the package does not import: tests say why
        return
    shutdown_pools()
    if not HAVE_PROC or wait_for(lambda: not _left_over(), timeout=15.0, every=0.1):
        return
    lines = [f"  {p}: {cmdline(p)[:160]}" for p in _left_over()]
    reporter = session.config.pluginmanager.get_plugin("terminalreporter")
    text = "processes left running by the tests:\n" + "\n".join(lines)
    if reporter is not None:
        reporter.write_line(text, red=True)
    else:  # pragma: no cover
        print(text)
    if session.exitstatus == 0:
        session.exitstatus = pytest.ExitCode.TESTS_FAILED
