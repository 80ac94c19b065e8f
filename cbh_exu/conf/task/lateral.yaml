# The spatial robot out of its plane (python -m cbh_exu task=lateral robot=spatial): the design
# run once per perturbation below (robust=K: K rotor phases each), reporting the heading drift per
# metre travelled (heading_per_metre [rad/m], the path's curvature 1/R), the lateral drift [m] and
# the largest roll [rad] and whether it stays upright (fell_sideways: |roll| reached pi/2); see
# cbh_exu/analysis/metrics.py METRICS. Writes lateral.csv (every metric per row),
# lateral_path.png (the foot's path seen from above) and a one-line summary
# (cbh_exu/studies/lateral.py). Every key is a parameter (group.field, SI units); {} is the design.
name: lateral
kind: lateral
perturbations:
  - {}                              # the design itself (symmetric: straight, upright)
  - {robot.initial_roll: 0.05}      # [rad]  started rolled onto its right edge, released
  - {robot.initial_yaw: 0.3}        # [rad]  started turned: the same motion, turned
  - {head.rotor_offset_y: 0.005}    # [m]    rotor plane 5 mm to the left of the beam's
  - {head.rotor_offset_y: -0.005}   # [m]    ... and to the right
  - {design.clamp_yaw: 0.02}        # [rad]  the beam's clamp turned 1.1 deg (a small asymmetry)
