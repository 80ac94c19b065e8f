# The report's initial design (Table 4.1) with an aluminium beam (section 2.1.4).
# Keys = fields of cbh_exu.params.Design; SI units; report symbols in brackets.
# Depth and height are NOT Table 4.1's printed 0.15/0.3: that table rounds. The report's own code,
# current_param.m (appendix D.5.1), builds the shape from `.3032/2` (semi-axes 0.1516 m), and it
# matters: Table 4.1 sits at the onset of hopping (0.15/0.3 barely moves). README "Reading the report".
shape: ellipse        # centre curve: ellipse | circle | ellipse_trim | triangle | polyline
depth: 0.1516         # [m]     a/2: depth of the beam shape = horizontal semi-axis of the ellipse
height: 0.3032        # [m]     b: full height of the beam shape (a semicircle)
thickness: 1.1e-3     # [m]     t: beam thickness (bending)
width: 30.0e-3        # [m]     w: beam width (out of plane)
omega: 19.45          # [rad/s] omega_rot = omega_des: commanded rotor speed
offset_angle: 0.0     # [rad]   Alpha_offs: beam angle at the foot, + = counter-clockwise
material: aluminium   # aluminium (E 69 GPa, rho 2700 kg/m^3) | steel (200 GPa, 7800 kg/m^3)
youngs_modulus: null  # [Pa]    E: null = the material's; set with density for a custom material
density: null         # [kg/m^3] rho: null = the material's
yield_strength: null  # [Pa]    sigma_y: null = the material's (aluminium 6061-T6 241 MPa, steel
                      #         A36 248 MPa; minimum specified values, see params.MATERIALS)
radius: 0.15          # [m]     R: shape circle only
total_length: 0.5     # [m]     N*l_elem: arc length, shapes ellipse_trim / triangle only
end_x: 0.0            # [m]     x_trim: end point x, shapes ellipse_trim / triangle only
end_z: 0.3            # [m]     y_trim: end point height, shapes ellipse_trim / triangle only
points: []            # [m]     [[x, z], ...]: shape polyline only
head_n_chords: 16     # [-]     N: the head (top element, M_top, rotor axis at its middle) is the
                      #         last of this many equal chords of the curve, for every beam model
poisson_ratio: null   # [-]     nu: null = the material's (aluminium 0.33, steel 0.30); spatial robot's
                      #         torsion springs G*J/l, G = E/(2 (1 + nu))
clamp_yaw: 0.0        # [rad]   yaw of the beam's clamp on the foot, + = counter-clockwise from above
                      #         (robot=spatial)
