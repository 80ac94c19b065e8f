# The report's ground contact model (section 2.1.5, Table 2.5); values per foot corner.
# Table 2.5 prints rotational units for k and d; they act on displacements: N/m and N s/m.
# Keys = cbh_exu.params.Contact.
mu_slide: 0.4       # [-]      mu_slide: sliding (Coulomb) friction coefficient
mu_stick: 0.5       # [-]      mu_stick: stick -> slide when |F_xy| > mu_stick * F_z
k_z: 140.0          # [N/m]    k_z: normal stiffness
d_z: 15.0           # [N s/m]  d_z: normal damping
k_xy: 20.0          # [N/m]    k_xy: tangential stiffness while sticking
d_xy: 8.0           # [N s/m]  d_xy: tangential damping while sticking
stickyness: 1.0e-4  # [m]      stickynessVal: stays in stance up to this height
points: 2           # [-]      2: front/back edge carrying two corners each (exact in the plane); 4: every corner
backend: python     # python (Python user function) | symbolic (Exudyn symbolic, evaluated in C++)
