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
    """Print ``text`` (stdout; stderr when ``error``) and log it to the run's log file."""
    print(text, file=sys.stderr if error else sys.stdout, flush=error)
    _result.info(text)
