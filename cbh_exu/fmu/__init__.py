"""The co-simulation FMUs (FMI 2.0 with pythonfmu, FMI 3.0 with pythonfmu3): their modules and
their sources, inside the package (package data), so that an installed wheel builds the FMU as an
editable checkout does (``python -m cbh_exu task=fmu [task.fmi=3]``).

- :mod:`cbh_exu.fmu.build`: builds ``CurvedBeamHopper.fmu`` / ``CurvedBeamHopper_fmi3.fmu``
  (variables with units, bounds and enumerations from the parameters' facts; the status shim;
  written atomically; ``task=fmu`` is :func:`cbh_exu.app.runners.run_fmu`);
- :mod:`cbh_exu.fmu.slave`: the model behind the FMI calls of both versions
  (:class:`cbh_exu.fmu.slave.SlaveModel`: FMU variables, statuses, the doStep bound);
- :mod:`cbh_exu.fmu.checkpoint`: exact FMU states in bounded memory (checkpoints of a
  :class:`cbh_exu.simulation.stepper.Stepper` run);
- :mod:`cbh_exu.fmu.loader`: how an instance loads the ``cbh_exu`` of its own resources;
- ``CurvedBeamHopper.py`` (FMI 2.0) and ``CurvedBeamHopperFmi3.py`` (FMI 3.0): the entry points
  the FMUs ship (thin front ends of the slave of the FMU's own copy of the package);
- ``requirements.txt``: what the FMU needs at run time (``pythonfmu deploy``);
- ``shim/fmi2_status_shim.c``: the Linux status shim of the FMI 2.0 FMU (statuses, messages,
  the exit-order fix, the resource URI), see :mod:`cbh_exu.fmu.build`;
- ``cosim_run.py``: a libcosim host for the built FMU (``python fmu/cosim_run.py --help``);
- ``README.md``: how hosts import the FMU.

The repository's top-level ``fmu/`` is a link to this folder.
"""

from pathlib import Path

#: this folder: the FMU's sources (slave entry points, requirements, status shim)
SOURCES = Path(__file__).resolve().parent
