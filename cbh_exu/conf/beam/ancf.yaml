# Flexible beam of 2D ANCF cable elements (Exudyn). Keys = cbh_exu.params.BeamModel.
kind: ancf              # rigid_chain | hencky_chain | ancf
n_elements: 16          # [-]          N: number of finite elements (even for ellipse/circle shapes)
joint_damping_d: 0.003  # [N m s/rad]  d_elem: damping of the bending (as for the chain models)
formulation: bodies     # [-]          chain models only (bodies | tree); ignored for ancf
