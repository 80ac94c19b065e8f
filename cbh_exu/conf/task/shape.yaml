# Shape of the structure (report 3.2.4, Figure 4.4; the MATLAB ShapeOpt.m is not listed).
# a = a0*eps, b = b0, w = w0, xi = l_elem(eps)/l_elem0 of the re-discretized curve, t = t0*xi
#   =>  m_elem ~ xi^2, k_elem ~ xi^2 (k/m constant); omega constant.
# The range is ours (no listing): eps < 1 is a more slender shape, which the report found better,
# with too slender shapes unstable.
name: shape
kind: sweep
mode: scale
couplings:
  design.depth: 1
xi_couplings:
  design.thickness: 1
eps_range: [0.6, 1.2]
n_points: 11
description: depth of the ellipse at constant height, thickness ~ xi
