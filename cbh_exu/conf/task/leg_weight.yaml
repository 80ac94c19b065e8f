# Weight of the leg elements at constant stiffness (report Figure 3.1; MATLAB LegWeight.m):
# w = w0*eps^-3, t = t0*eps  =>  k_elem ~ w t^3 = const, m_elem ~ w t = eps^-2.
name: leg_weight
kind: sweep
mode: scale
couplings:
  design.width: -3
  design.thickness: 1
eps_range: [0.9, 1.1]     # LegWeight.m: linspace(.9, 1.1, nsim)
n_points: 11
description: element mass ~ eps^-2 at constant element stiffness
