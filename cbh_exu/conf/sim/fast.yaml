# Faster runs of the chain beams: event-consistent contact steps at 2.5 ms
# (python -m cbh_exu sim=fast ...; for beam=ancf use sim=fast_ancf).
# A step whose end switches the contact force is re-solved with the new state, which removes the
# one-step lag that limits the default (step update) to ~1 ms.
# Chain beams, measured on three designs (Table 4.1 at omega = 20, the optimized design, a small
# one): forward speed within 0.24-0.95 % of a 0.25 ms reference, 0.41-0.46 s CPU per 10 s hop vs
# 0.75-0.95 s for the default (bench/contact_update_study.py, bench/bench_speed.py).
# Not for ANCF 16: -1.1 % at 2.5 ms (bench/bench_ancf.py); ANCF 8: +0.3 %.
# Communication steps of an FMU must be multiples of dt.
defaults:
  - default
  - _self_

dt: 2.5e-3             # [s]      fixed time step
contact_update: event  # [-]      see default.yaml
