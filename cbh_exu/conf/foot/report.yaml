# The foot plate (section 2.1.2, Table 2.2); the beam is clamped at its middle.
# Keys = cbh_exu.params.Foot.
length_L: 0.275  # [m]   L_foot: length along x (running direction)
width_W: 0.248   # [m]   W_foot: width along y (out of plane)
mass_M: 0.073    # [kg]  M_foot
# [kg m^2] pitch inertia: report_simulation = M (L^2 + W^2)/12 (the report's SimMechanics model is
# y-up; its foot tensor I.B, current_param.m, read there), thin_plate = M L^2/12
pitch_inertia_model: report_simulation
