"""The FMU's sources, shipped inside the package (package data), so that an installed wheel builds
the FMU as an editable checkout does (``python -m cbh_exu task=fmu``):

- ``CurvedBeamHopper.py``: the pythonfmu entry point (the slave class; the model is
  :class:`cbh_exu.fmu_slave.SlaveModel`);
- ``requirements.txt``: what the FMU needs at run time (``pythonfmu deploy``);
- ``shim/fmi2_status_shim.c``: the Linux status shim (see :mod:`cbh_exu.fmu_build`);
- ``cosim_run.py``: a libcosim host for the built FMU (``python fmu/cosim_run.py --help``);
- ``README.md``: how hosts import the FMU.

The repository's top-level ``fmu/`` is a link to this folder.
"""

from pathlib import Path

#: this folder: the FMU's sources (slave, requirements, status shim)
SOURCES = Path(__file__).resolve().parent
