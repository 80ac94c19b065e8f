# Rigid chain with Hencky's spring placement (converges to the Euler-Bernoulli beam as N grows).
# Keys = cbh_exu.params.BeamModel.
kind: hencky_chain      # rigid_chain | hencky_chain | ancf
n_elements: 16          # [-]          N: number of beam elements (even for ellipse/circle shapes)
joint_damping_d: 0.003  # [N m s/rad]  d_elem: damping of every element joint
formulation: bodies     # [-]          bodies (rigid bodies + joints, faster: bench/RESULTS.md) | tree (kinematic tree)
