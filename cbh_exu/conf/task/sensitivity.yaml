# Global sensitivity of the speed, hop height and cost of transport to the design parameters over
# a box around the composed design (cbh_exu/studies/sensitivity.py): Saltelli sampling and Sobol
# indices with SALib, n_base*(D+2) runs. Writes sensitivity.csv, sensitivity.png (S1 and ST with
# confidence intervals), sensitivity_samples.csv, sensitivity_summary.json.
#   python -m cbh_exu task=sensitivity sim=fast               # 512 runs around Table 4.1
#   python -m cbh_exu task=sensitivity sim=fast -cd RUN/conf design=best task.n_base=32
# The gait map (speed over omega x stiffness with the structure's modes): task=gait_map.
name: sensitivity
kind: sensitivity
method: sobol
n_base: 64              # [-] N of Saltelli's scheme (a power of 2): N*(D+2) runs
seed: 0                 # [-] scrambling of the Sobol' sequence and the bootstrap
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
