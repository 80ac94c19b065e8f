# Rotational speed of the top (report 3.2.1, Figure 4.1; MATLAB Frequency.m):
# the sweep takes omega's value directly, eps = omega [rad/s].
# `python -m cbh_exu task=frequency eps=18.5,20 n=11`
name: frequency
kind: sweep
mode: value
parameter: design.omega
eps_range: [18.5, 20.0]   # Frequency.m: linspace(18.5, 20, nsim)
n_points: 11              # run_shape.m: params.nsim = 11
# in task=optimize the range follows the current omega: eps_range * omega / nominal
follow: scale
nominal: 19.45            # Table 4.1
description: rotor speed omega [rad/s], swept directly
