# The spatial robot (cbh_exu/robots/spatial.py): foot, chain beam, head and rotor as 3-D rigid bodies
# with the report's inertia tensors, the contact law at the four foot corners in the ground plane,
# out-of-plane bending and torsion springs. Symmetric, it moves as the planar robot; perturb it with
# head.rotor_offset_y, design.clamp_yaw or the start below. Chain beams only (rigid_chain,
# hencky_chain); beam.formulation is not used. Keys = cbh_exu.params.Robot.
kind: spatial       # planar | spatial: planar (x-z plane) or spatial (3-D rigid bodies)
initial_roll: 0.0   # [rad]  roll about the forward axis at t = 0, + = left side up (rests on an edge)
initial_yaw: 0.0    # [rad]  heading at t = 0, + = counter-clockwise seen from above
