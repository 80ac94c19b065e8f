# The report's beam model (section 2.1.3, Table 2.3): N rigid elements of equal chord joined by
# torsional springs k_elem = E*w*t^3/(12*l_elem) and dampers d_elem. Keys = cbh_exu.params.BeamModel.
kind: rigid_chain       # rigid_chain | hencky_chain | ancf
n_elements: 16          # [-]          N: number of beam elements (even for ellipse/circle shapes)
joint_damping_d: 0.003  # [N m s/rad]  d_elem: damping of every element joint
formulation: bodies     # [-]          bodies (rigid bodies + joints, faster: bench/RESULTS.md) | tree (kinematic tree)
