# Size of the structure (report 3.2.3, Figure 4.3; MATLAB SizeStiffFreqNew.m).
# a = a0*eps, b = b0*eps, w = w0, t = t0*eps  =>  l_elem ~ eps, m_elem ~ eps^2, k_elem ~ eps^2,
# so k/m and the small-deflection force k/l^2 stay constant; omega constant.
name: size
kind: sweep
mode: scale
couplings:
  design.depth: 1
  design.height: 1
  design.thickness: 1
eps_range: [0.8, 1.2]     # SizeStiffFreqNew.m: linspace(.8, 1.2, nsim)
n_points: 11
description: depth, height and thickness together (omega constant)
