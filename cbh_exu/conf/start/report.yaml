# The report's start: the undeformed (stress-free) robot at rest on the ground, the rotor commanded
# to full speed at t = 0 (cbh_exu/simulation/start.py). Keys = cbh_exu.params.Start.
kind: stress_free   # stress_free (undeformed shape on the ground, the report's) | static (static equilibrium)
spin_up_time: 0.0   # [s]  rotor command ramp from 0 to design.omega; 0 = the step command of the report
