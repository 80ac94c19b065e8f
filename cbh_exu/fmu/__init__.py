"""The co-simulation FMU (FMI 2.0, pythonfmu): its modules and its sources, inside the package
(package data), so that an installed wheel builds the FMU as an editable checkout does
(``python -m cbh_exu task=fmu``).

- :mod:`cbh_exu.fmu.build`: builds ``CurvedBeamHopper.fmu`` (variables with units and bounds from
  the parameters' facts; the status shim) — the runner of ``task=fmu``;
- :mod:`cbh_exu.fmu.slave`: the model behind the FMI calls (:class:`cbh_exu.fmu.slave.SlaveModel`,
  a :class:`cbh_exu.simulation.stepper.Stepper` with FMU variables);
- ``CurvedBeamHopper.py``: the pythonfmu entry point that the FMU ships (it loads the slave of
  the FMU's own copy of the package);
- ``requirements.txt``: what the FMU needs at run time (``pythonfmu deploy``);
- ``shim/fmi2_status_shim.c``: the Linux status shim (see :mod:`cbh_exu.fmu.build`);
- ``cosim_run.py``: a libcosim host for the built FMU (``python fmu/cosim_run.py --help``);
- ``README.md``: how hosts import the FMU.

The repository's top-level ``fmu/`` is a link to this folder; ``cbh_exu.fmu_build`` and
``cbh_exu.fmu_slave`` are the old names of the two modules.
"""

from pathlib import Path

#: this folder: the FMU's sources (slave entry point, requirements, status shim)
SOURCES = Path(__file__).resolve().parent
