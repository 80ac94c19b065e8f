# Gait map (cbh_exu/studies/sensitivity.py): speed over the rotor speed omega and the stiffness
# eps of task stiffness (w ~ eps, so k_elem and m_elem ~ eps; its omega coupling is dropped: omega
# is the other axis) as a heat map, 1:1 hops marked, with the clamped structure's eigenfrequencies
# omega_i(eps) [rad/s] drawn on it. Writes gait_map.png, gait_map.csv, gait_map_modes.csv.
#   python -m cbh_exu task=gait_map sim=fast                  # 17 x 11 = 187 runs
name: gait_map
kind: sensitivity
method: gait_map
omega_range: [14.0, 30.0]   # [rad/s] rotor speed axis
n_omega: 17
eps_range: [0.6, 1.8]       # [-] stiffness factor axis (1 = the composed design)
n_eps: 11
stiffness_task: stiffness   # the scale task whose couplings (except omega) make eps
n_modes: 3                  # eigenfrequencies drawn
robust: null                # [-] K initial rotor phases per run, null = one start
