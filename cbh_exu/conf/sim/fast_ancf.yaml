# Faster runs of the ANCF beam (python -m cbh_exu beam=ancf sim=fast_ancf ...): event-consistent
# contact steps at 2 ms, relative Newton tolerance 1e-3.
# ANCF 8 and 16 stay within the 1 % rule of the converged speed of the same model
# (tests/data/ancf_reference.json) at 2 ms, ANCF 16 not at 2.5 ms; the larger tolerance saves
# Newton iterations and barely moves the speed (bench/bench_ancf.py, bench/bench_speed.py; figures:
# bench/RESULTS.md, section "Sim presets, the Newton tolerance, the contact-update default").
# Communication steps of an FMU must be multiples of dt.
defaults:
  - default
  - _self_

dt: 2.0e-3             # [s]      fixed time step
contact_update: event  # [-]      see default.yaml
newton_rel_tol: 1.0e-3 # [-]      relative Newton tolerance
