# Stiffness of the structure (report 3.2.2, Figure 4.2; MATLAB Stiffness.m).
# w = w0*eps, t = t0  =>  m_elem ~ eps, k_elem ~ eps (k/m constant), omega = omega0*sqrt(eps).
# NOTE: the MATLAB listing scales omega with eps^5 (`iterparamspace.^5*omega`); we follow the
# physics of the text (a spring-mass eigenfrequency goes with sqrt(k/m_total): omega ~ eps^0.5).
name: stiffness
kind: sweep
mode: scale
couplings:
  design.width: 1
  design.omega: 0.5
eps_range: [1.1, 1.5]     # Stiffness.m: linspace(1.1, 1.5, nsim)
n_points: 11
description: beam width (stiffness and mass of the elements) with omega ~ sqrt(eps)
