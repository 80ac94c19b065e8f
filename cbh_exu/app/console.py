"""A command's final result: printed, and written to the run's log file too.

Progress and diagnostics use :mod:`logging` (module loggers ``cbh_exu.*``; in a Hydra run they go
to the console and to ``RUN_DIR/cbh_exu.log``, see ``conf/hydra/job_logging/cbh_exu.yaml``). A
final result — the metrics table, the files a task wrote, a run's one-line error — is what a user
reads on the terminal, so it is printed as it is; :func:`say` also hands it to the logger
``cbh_exu.result``, which Hydra's job logging sends to the log file only, so that the job log tells
the whole story of a run without the console showing it twice. Outside a Hydra run that logger has
no handler and its INFO records are dropped.
"""

from __future__ import annotations

import logging
import sys

RESULT_LOGGER = "cbh_exu.result"
_result = logging.getLogger(RESULT_LOGGER)


def say(text: str, *, error: bool = False) -> None:
    """Log ``text`` to the run's log file and print it (stdout; stderr when ``error``). A
    terminal that is gone (SIGHUP: writes fail with EIO) does not stop the run's ending: the
    log file has the line (the resume command of an interrupted study, e.g.)."""
    _result.info(text)
    try:
        print(text, file=sys.stderr if error else sys.stdout, flush=error)
    except OSError:
        pass
