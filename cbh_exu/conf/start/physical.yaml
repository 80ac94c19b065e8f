# A physical start: the robot standing in static equilibrium on the ground (Exudyn's static solver:
# gravity on, foot in stick, rotor at rest at head.initial_angle), then the rotor command ramped up
# (C1 smoothstep) so that neither the fall of the stress-free shape nor the controller's
# first-step overshoot excites the beam (cbh_exu/simulation/start.py; the choice of the ramp time:
# bench/RESULTS.md, section "The converged model (issue 17)"). Keys = cbh_exu.params.Start.
kind: static        # stress_free (undeformed shape on the ground, the report's) | static (static equilibrium)
spin_up_time: 0.5   # [s]  rotor command ramp from 0 to design.omega (1.5-3 rotor turns); the start settles before the 8 s window of a 10 s run opens
