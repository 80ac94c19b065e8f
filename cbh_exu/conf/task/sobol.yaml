# Sobol indices (variance-based) of the speed, the gait (1:1-hop indicator), the hop height and
# the cost of transport over the box of task=sensitivity (cbh_exu/studies/sensitivity.py):
# Saltelli's scheme on a scrambled Sobol' sequence, n_base*(D+2) runs; first-order S1 and total
# ST with bootstrap intervals, and the summary says whether the intervals resolve a ranking (at
# n_base 64 around Table 4.1 they did not: the response is dominated by hop/shuffle switching;
# bench/RESULTS.md). Resumable.
#   python -m cbh_exu task=sobol sim=fast                     # 256 x 8 = 2048 runs
name: sobol
kind: sensitivity
method: sobol
n_base: 256             # [-] N of Saltelli's scheme (a power of 2): N*(D+2) runs
seed: 0                 # [-] scrambling of the Sobol' sequence and the bootstrap
conf_level: 0.95        # [-] confidence level of the bootstrap intervals
num_resamples: 200      # [-] bootstrap resamples
robust: null            # [-] K initial rotor phases per run (median speed), null = one start
params:
  design.depth: {rel: 0.1}         # [m]     a/2
  design.height: {rel: 0.1}        # [m]     b
  design.thickness: {rel: 0.1}     # [m]     t
  design.width: {rel: 0.1}         # [m]     w
  design.omega: {rel: 0.1}         # [rad/s] omega_rot
  design.offset_angle: {abs: 0.02} # [rad]   Alpha_offs
