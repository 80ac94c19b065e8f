# Rigid chain vs. convergent chain vs. ANCF flexible beam on the current design
# (cbh_exu/fidelity.py): fidelity.csv + fidelity_{stiffness,frequencies,speed,hop_height,
# success,wall_time}.png.  `python -m cbh_exu task=fidelity design.thickness=0.9e-3`
name: fidelity
kind: fidelity
rigid_n: [8, 16, 32]     # the report's rigid chain (16 = the report's model)
hencky_n: [8, 16, 32]    # Hencky bar-chain (converges at O(1/N^2))
ancf_n: [4, 8, 16]       # ANCF cable elements
t_end: null              # [s] simulated time per model; null = sim.t_end
simulate: true           # false: structure figures (stiffness, eigenfrequencies) only
