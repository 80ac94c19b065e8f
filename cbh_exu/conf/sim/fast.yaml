# Faster runs of the chain beams: event-consistent contact steps at 2.5 ms
# (python -m cbh_exu sim=fast ...; for beam=ancf use sim=fast_ancf).
# A step whose end switches the contact force is re-solved with the new state, which removes the
# one-step lag that limits the step update to small steps.
# Chain beams: within the 1 % rule of a converged reference in fewer steps than the default
# (1 ms); not for ANCF 16, which misses the rule at 2.5 ms (bench/contact_update_study.py,
# bench/bench_speed.py, bench/bench_ancf.py; figures: bench/RESULTS.md, section "Sim presets,
# the Newton tolerance, the contact-update default").
# Communication steps of an FMU must be multiples of dt.
defaults:
  - default
  - _self_

dt: 2.5e-3             # [s]      fixed time step
contact_update: event  # [-]      see default.yaml
