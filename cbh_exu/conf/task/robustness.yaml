# One design from K initial rotor phases (head.initial_angle + 2*pi*j/K), optionally at omega +
# delta: gaits coexist near resonance, so a single run's speed is a draw from a distribution.
# Writes robustness.csv (a row per start), robustness.png and metrics.json (speed_median,
# speed_min, speed_max [m/s], hop_fraction: share of starts ending in a 1:1 hop, see metrics.py).
name: robustness
kind: robustness
n_phases: 8          # [-] K initial rotor phases
omega_deltas: [0.0]  # [rad/s] omega offsets; e.g. [-0.2, 0.0, 0.2]
