# The converged model's beam (conf/model/converged.yaml): the Hencky chain of 24 elements, whose
# median speed over 4 rotor phases stays within 3 % of ANCF-32's on every design measured
# (bench/RESULTS.md, section "The converged model (issue 17)"). Keys = cbh_exu.params.BeamModel.
kind: hencky_chain      # rigid_chain | hencky_chain | ancf
n_elements: 24          # [-]          N: number of beam elements (even for ellipse/circle shapes)
joint_damping_d: 0.003  # [N m s/rad]  d_elem: damping of every element joint
formulation: bodies     # [-]          bodies (rigid bodies + joints, faster: bench/RESULTS.md) | tree (kinematic tree)
