"""Running a hopper: a whole run or step by step, when the contact state advances, what is recorded.

- :mod:`.run` -- :class:`Simulation` (a built robot and its recorder; public hooks
  ``add_step_callback``, ``post_step``) and :func:`simulate` (build and run: a :class:`Result`);
- :mod:`.stepper` -- :class:`Stepper`, one communication step at a time (the FMU's path);
- :mod:`.contact_update` -- the contact-update policies (``step``, ``event``);
- :mod:`.recording` -- :class:`Trajectory`, :class:`Result`, the recorder, :data:`SIGNALS` and
  the run-size limit.

What a run *means* (speed, gait, stress) is :mod:`cbh_exu.analysis.metrics`; a design's
evaluation over one or more starts is :mod:`cbh_exu.evaluate`.
"""

from .recording import (
    MAX_RECORD_BYTES,
    SIGNALS,
    Recorder,
    Result,
    Trajectory,
    record_bytes_per_sample,
    run_size_problems,
)
from .run import Simulation, check_run_size, real_time_factor, simulate, solver_settings

__all__ = ["MAX_RECORD_BYTES", "SIGNALS", "Recorder", "Result", "Simulation", "Trajectory",
           "check_run_size", "real_time_factor", "record_bytes_per_sample", "run_size_problems",
           "simulate", "solver_settings"]
