# Full-dimensional design search with Optuna (cbh_exu/studies/search.py): every parameter below at
# once, maximizing the speed [m/s] of feasible designs (ran, did not fall, beam stays elastic, gait
# limits: Optuna constraints of each trial). Writes trials.csv, best_design.yaml +
# conf/design/best.yaml, search_summary.json, search_{history,parallel,importance}.png and
# search_plots.html; the study lives in study.journal (Optuna's journal file) in the run folder:
# run the same command with hydra.run.dir=<run folder> to continue it (with the same settings:
# others are refused); optuna-dashboard <run folder>/study.journal shows it.
#   python -m cbh_exu task=search sim=fast                       # 200 trials of CMA-ES
#   python -m cbh_exu task=search task.sampler=tpe task.n_trials=100 task.min_hop_height=0.01
#   python -m cbh_exu -m task=search task.storage=/shared/study.journal task.worker=0,1,2,3 \
#       hydra/launcher=ray_local workers=1                        # 4 processes, one shared study
name: search
kind: search
sampler: cmaes          # cmaes | tpe | random
n_trials: 200           # [-] trials of the whole study (trial 0 = the composed design)
seed: 0                 # [-] sampler seed
window: 8               # [-] trials in flight (asked, not told): results do not depend on workers
storage: null           # null = journal: RUN/study.journal; sqlite: RUN/study.db (with heartbeats;
                        # more parent CPU, bench/RESULTS.md); a file path (*.db: SQLite); a URL
study_name: search
worker: 0               # [-] index of this process when several share one storage
robust: null            # [-] K: score the median speed over K initial rotor phases (null = 1)
constraint_mode: constraints  # constraints: told with speed + Optuna constraints; filter: fail
                        # infeasible trials (the old name of `constraints`, penalty, still reads)
max_stress_ratio: 1.0   # [-] peak bending stress / design.yield_strength allowed (1 = yield)
min_hop_height: null    # [m] least median apex of the lifting foot edge (null = no limit)
max_slide_share: null   # [-] largest share of stance time sliding (null = no limit)
start: true             # trial 0 is the composed design (Table 4.1 by default); queued by worker 0 only
plots: true
# The box (SI units): a factor 2 either way around Table 4.1, log-uniform (Table 4.1 is its
# centre, where CMA-ES starts); the offset angle +-0.2 rad.
params:
  design.depth: {low: 0.0758, high: 0.3032, log: true}       # [m]     a/2
  design.height: {low: 0.1516, high: 0.6064, log: true}      # [m]     b
  design.thickness: {low: 0.55e-3, high: 2.2e-3, log: true}  # [m]     t
  design.width: {low: 15.0e-3, high: 60.0e-3, log: true}     # [m]     w
  design.omega: {low: 9.725, high: 38.9, log: true}          # [rad/s] omega_rot
  design.offset_angle: {low: -0.2, high: 0.2}                # [rad]   Alpha_offs
