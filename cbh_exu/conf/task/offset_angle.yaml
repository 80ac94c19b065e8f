# Offset angle of the beam at the foot (report chapter 3 list; MATLAB OffsAngle.m):
# the sweep takes the angle directly, eps = offset angle [rad] (+ = CCW).
name: offset_angle
kind: sweep
mode: value
parameter: design.offset_angle
eps_range: [0.0, 0.09817477042468103]   # OffsAngle.m: linspace(0, pi/32, nsim)
n_points: 11
follow: add               # in task=optimize: eps_range + (current angle - nominal)
nominal: 0.0
description: beam offset angle at the foot [rad], swept directly
