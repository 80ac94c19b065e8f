# Faster runs of the ANCF beam (python -m cbh_exu beam=ancf sim=fast_ancf ...): event-consistent
# contact steps at 2 ms, relative Newton tolerance 1e-3.
# Table 4.1 at omega = 20, 10 s hop, error vs the converged speed of the same model
# (tests/data/ancf_reference.json; bench/bench_ancf.py, bench/bench_speed.py):
#   16 elements: -0.5 % (default, event at 1 ms: -0.2 %; 2.5 ms: -1.1 %, fails the 1 % rule);
#   8 elements:  +0.1 %.
# The larger tolerance saves ~15 % of the Newton iterations and moves the speed by 0.1 %.
# Communication steps of an FMU must be multiples of dt.
defaults:
  - default
  - _self_

dt: 2.0e-3             # [s]      fixed time step
contact_update: event  # [-]      see default.yaml
newton_rel_tol: 1.0e-3 # [-]      relative Newton tolerance
