# The planar robot (the report's plane: x forward, z up; cbh_exu/robots/chain_bodies.py, chain_tree.py,
# ancf.py): no lateral coordinate, so the lateral perturbations must stay 0.
# Keys = cbh_exu.params.Robot.
kind: planar        # planar | spatial: planar (x-z plane) or spatial (3-D rigid bodies)
initial_roll: 0.0   # [rad]  roll at t = 0 (spatial only)
initial_yaw: 0.0    # [rad]  heading at t = 0 (spatial only)
