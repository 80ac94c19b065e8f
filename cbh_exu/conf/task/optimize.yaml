# The report's optimization procedure (chapter 4): the tasks in turn, each sweep starting from the
# previous stage's best design (scale tasks: eps = 1 is the current design; value tasks: the
# task's range moved to the current value, see `follow` in its file). Writes optimize_summary.csv
# (initial vs final parameters and speed), optimize_stages.csv, optimize.png (every stage),
# best_design.yaml and conf/design/best.yaml (`python -m cbh_exu -cd <run>/conf design=best`).
# `n=...` sets every stage's number of points; `task.rounds=2` repeats the sequence.
name: optimize
kind: optimize
rounds: 1
# improve: take a stage's best point only if it is faster than the current design; best: always
accept: improve
stages:
  - frequency                 # Frequency.m: omega in [18.5, 20] rad/s (follows omega)
  - task: stiffness           # Stiffness.m sweeps eps in [1.1, 1.5]; here a range around the
    eps_range: [0.8, 1.8]     #   current design (eps = 1) that reaches the report's width*1.7
  - size                      # SizeStiffFreqNew.m: eps in [0.8, 1.2]
  - shape                     # eps in [0.6, 1.2]: slender (eps < 1) to wider
