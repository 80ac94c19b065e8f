"""The exit statuses of this process's jobs, collected for ``python -m cbh_exu`` to exit with.

A job of a run records its status here (:mod:`cbh_exu.app.cli`), as do the multirun callbacks for
jobs that ran in other processes (:class:`cbh_exu.app.collect.JobExitStatus`); the CLI exits with
the largest. Its own module so that the CLI and the Hydra callbacks need not import each other.
"""

from __future__ import annotations

from collections.abc import Iterable

EXIT_CODES: list[int] = []  # exit statuses of this process's jobs; the CLI exits with the max
SWEEP_DIRS: list[str] = []  # the sweep folder of each multirun that ended (for its resume line)


def record_exit_codes(codes: Iterable[int], sweep_dir: str | None = None) -> None:
    """Add job exit statuses (e.g. of multirun jobs that ran in other processes) and the
    multirun's sweep folder."""
    EXIT_CODES.extend(int(c) for c in codes)
    if sweep_dir is not None:
        SWEEP_DIRS.append(str(sweep_dir))
