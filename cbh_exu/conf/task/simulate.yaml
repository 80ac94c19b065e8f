# One simulation: writes config.yaml, metrics.json, trajectory.npz, trajectory.csv, summary.png
# (and animation.gif with animate=true) into the Hydra run directory.
name: simulate
kind: simulate
