# Head (top mass) and eccentric rotor with its speed controller T = k_ctrl*(omega_des - omega)
# (section 2.1.4, Table 2.4). The commanded speed omega_des is design.omega.
# Keys = cbh_exu.params.Head.
mass_top_M: 0.088      # [kg]         M_top: head mass, distributed on the top beam element
rotor_mass_m: 0.0334   # [kg]         M_rot: rotating point mass at r_rot
link_mass_m: 0.008     # [kg]         M_link: uniform link rod from the axis to r_rot
rotor_radius_r: 0.035  # [m]          r_rot: rotation radius
gain_k_ctrl: 0.1       # [N m s/rad]  k_ctrl: speed controller gain
direction: -1          # [-]          sense of rotation: +1 counter-clockwise, -1 clockwise (hops forward, +x)
initial_speed: 0.0     # [rad/s]      rotor speed at t = 0, relative to the head
initial_angle: 0.0     # [rad]        rotor angle at t = 0, from the top element's axis
rotor_offset_y: 0.0    # [m]          lateral offset of the rotor plane from the beam's mid-plane, + = left (robot=spatial)
