# Faster sweeps: event-consistent contact steps at 2.5 ms (python -m cbh_exu sim=fast ...).
# A step whose end switches the contact force is re-solved with the new state, which removes the
# one-step lag that limits the default (step update) to ~1 ms.
# Chain beams, measured on three designs (Table 4.1 at omega = 20, the optimized design, a small
# one): forward speed within 0.24-0.95 % of a 0.25 ms reference, 0.41-0.46 s CPU per 10 s hop vs
# 0.75-0.95 s for the default (bench/contact_update_study.py).
# ANCF beams (beam=ancf; bench/bench_ancf.py: Table 4.1 at omega = 20, 10 s hop, error vs the
# converged speed of the same model in bench/ancf_reference.json, wall time):
#   8 elements:  +0.55 % in 0.67 s (default: -1.38 % in 1.06 s);
#   16 elements: -1.21 % in 1.00 s (default: -2.62 % in 1.58 s): sim=fast does NOT meet the 1 %
#   rule for ANCF 16 (nor does the default), and ANCF 16 event runs at 1.25 and 2 ms fail
#   (Newton, see bench_ancf.py): no reliable faster step for ANCF 16 yet.
# Communication steps of an FMU must be multiples of dt.
defaults:
  - default
  - _self_

dt: 2.5e-3             # [s]      fixed time step
contact_update: event  # [-]      see default.yaml
