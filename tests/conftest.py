"""Session-wide pytest settings.

The FMU tests load native FMI code into this process (fmpy + pythonfmu's wrapper, which runs the
FMU's Python slave with Exudyn inside). Once, on a loaded machine, the interpreter aborted *after*
pytest had reported every result ("corrupted double-linked list" during teardown of those
libraries), turning a finished run into exit status 134. The outcome is final once the session has
finished, so the process ends with pytest's own exit status without that teardown.
"""

from __future__ import annotations

import os
import sys

import pytest

_STATUS: list[int] = []


def pytest_sessionfinish(session: pytest.Session, exitstatus: int) -> None:
    _STATUS.append(int(exitstatus))


@pytest.hookimpl(trylast=True)
def pytest_unconfigure(config: pytest.Config) -> None:
    if _STATUS and os.environ.get("CBH_PYTEST_CLEAN_EXIT", "1") == "1":
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(_STATUS[-1])
