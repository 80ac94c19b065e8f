# Turning as a design variable (the spatial robot: python -m cbh_exu task=rotor_offset robot=spatial):
# the rotor's plane off the beam's mid-plane, swept directly, eps = head.rotor_offset_y [m] (+ = to
# the left). Symmetric (0) the robot goes straight; off-centre it turns (results.csv:
# heading_per_metre [rad/m], the path's curvature 1/R; path_speed [m/s] along the path, where
# speed is the x chord's). The planar robot refuses a rotor offset (robot.kind=spatial needed).
name: rotor_offset
kind: sweep
mode: value
parameter: head.rotor_offset_y
eps_range: [-0.01, 0.01]  # [m] +-10 mm (the rotor's radius is 35 mm, the beam 30 mm wide)
n_points: 11              # 2 mm apart
follow: add               # in task=optimize: eps_range + (current offset - nominal)
nominal: 0.0
description: lateral rotor offset head.rotor_offset_y [m], swept directly (robot=spatial)
