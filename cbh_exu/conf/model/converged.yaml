# @package _global_
# The robot computed so that refining the beam no longer moves the answer (the default): the
# Hencky chain of 24 elements (conf/beam/converged.yaml) and the physical start (conf/start/
# physical.yaml: static equilibrium on the ground, 0.5 s spin-up). A group on the command line
# (beam=..., start=...) or a key (beam.n_elements=32) still overrides it. The presets:
# cbh_exu/params/models.py; why these: bench/RESULTS.md, section "The converged model (issue 17)".
defaults:
  - override /beam: converged
  - override /start: physical
model: converged
