# Time integration: implicit generalized-alpha at a fixed step (cbh_exu/simulation.py).
# Keys = cbh_exu.params.Sim.
t_end: 10.0            # [s]      simulated time (the report: 10 s)
dt: 1.0e-3             # [s]      fixed time step
spectral_radius: 0.8   # [-]      rho_inf of generalized-alpha: numerical damping of high modes, in [0, 1]
newton_rel_tol: 1.0e-4 # [-]      relative Newton tolerance (bench/convergence_study.py; bench/RESULTS.md)
newton_abs_tol: 1.0e-7 # [N]      absolute residual tolerance |r|/n_coords
newton_max_iter: 25    # [-]      Newton iterations per step
gravity_g: 9.81        # [m/s^2]  g
speed_window: 8.0      # [s]      speed = distance over the last speed_window s (the report: last 8 of 10 s)
record_every: 1        # [-]      keep every n-th step in the trajectory
contact_update: auto   # [-]      contact state update: step = once after each accepted step (switch acts from the next step);
                       #          event = a step whose end switches the contact force is re-solved with the new state;
                       #          auto = event for every beam (step misses the 1 % rule at 1 ms on Table 4.1; bench/RESULTS.md)
