# @package _global_
# The report's robot as the report computed it: its 16-element rigid chain (conf/beam/
# rigid_chain.yaml) and its start (conf/start/report.yaml: the stress-free shape, the rotor at
# full command from t = 0); chapter 4's procedure reproduces as before the presets.
defaults:
  - override /beam: rigid_chain
  - override /start: report
model: report
