# Build CurvedBeamHopper.fmu (FMI 2.0 co-simulation, pythonfmu; task.fmi=3: FMI 3.0, pythonfmu3,
# CurvedBeamHopper_fmi3.fmu) from the composed config: every scalar design/foot/head/contact/beam/
# sim parameter becomes an FMU parameter whose start value is this config's value.
# `python -m cbh_exu task=fmu [task.fmi=3] [design.thickness=1.2e-3] [task.dest=dir]`
# See fmu/README.md for importing it (fmpy, libcosim, ecospy, non-Python hosts).
name: fmu
kind: fmu
fmi: 2                        # FMI version: 2 (FMI 2.0, pythonfmu) or 3 (FMI 3.0, pythonfmu3)
dest: null                    # destination directory or .fmu path; null = the run's output dir
can_get_and_set_state: true   # declare canGetAndSetFMUstate (exact: checkpoint + replay)
validate: true                # run fmpy's validate_fmu on the result (needs fmpy)
