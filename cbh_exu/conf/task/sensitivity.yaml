# Which design parameters the speed, the gait (the 1:1-hop indicator), the hop height and the
# cost of transport depend on, over a box around the composed design
# (cbh_exu/studies/sensitivity.py): Morris screening with SALib, n_trajectories*(D+1) runs; every
# index with its bootstrap interval, and the summary names a most influential parameter only
# where the intervals separate it from the next (else: "not resolved at this budget", with the
# budget that would). Writes sensitivity.csv, sensitivity.png, sensitivity_samples.csv,
# sensitivity_summary.json; resumable (run the same command into the same folder).
#   python -m cbh_exu task=sensitivity sim=fast               # 20 x 7 = 140 runs around Table 4.1
#   python -m cbh_exu task=sensitivity sim=fast -cd RUN/conf design=best task.n_trajectories=40
# Sobol indices (dearer): task=sobol. The gait map: task=gait_map.
name: sensitivity
kind: sensitivity
method: morris
n_trajectories: 20      # [-] r Morris trajectories: r*(D+1) runs
num_levels: 4           # [-] grid levels of each parameter (even)
seed: 0                 # [-] the trajectories and the bootstrap
conf_level: 0.95        # [-] confidence level of the bootstrap intervals
num_resamples: 200      # [-] bootstrap resamples
robust: null            # [-] K initial rotor phases per run (median speed), null = one start
# the box: +-10 % around the design (uniform), the offset angle +-0.02 rad
params:
  design.depth: {rel: 0.1}         # [m]     a/2
  design.height: {rel: 0.1}        # [m]     b
  design.thickness: {rel: 0.1}     # [m]     t
  design.width: {rel: 0.1}         # [m]     w
  design.omega: {rel: 0.1}         # [rad/s] omega_rot
  design.offset_angle: {abs: 0.02} # [rad]   Alpha_offs
