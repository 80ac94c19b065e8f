# Build CurvedBeamHopper.fmu (FMI 2.0 co-simulation, pythonfmu) from the composed config: every
# scalar design/foot/head/contact/beam/sim parameter becomes an FMU parameter whose start value is
# this config's value. `python -m cbh_exu task=fmu [design.thickness=1.2e-3] [task.dest=dir]`
# See fmu/README.md for importing it (fmpy, libcosim, non-Python hosts).
name: fmu
kind: fmu
dest: null                    # destination directory or .fmu path; null = the run's output dir
can_get_and_set_state: true   # declare canGetAndSetFMUstate (exact, by replaying the run)
validate: true                # run fmpy's validate_fmu on the result (needs fmpy)
