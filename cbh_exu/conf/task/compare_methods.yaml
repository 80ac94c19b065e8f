# The report's procedure (task=optimize: initial design + 4 stages x 11 points = 45 runs) against
# CMA-ES, TPE and random search over the six parameters of task=search, at equal numbers of
# simulations, every method from the composed design (Table 4.1), 3 seeds per sampler
# (cbh_exu/studies/compare.py). Writes compare.png, compare_table.md/.csv, compare.csv; resumable.
#   python -m cbh_exu task=compare_methods sim=fast            # 45 + 3 x 3 x 200 runs
#   python -m cbh_exu task=compare_methods sim=fast sim.t_end=1 task.budgets=[6,12] \
#       task.seeds=[0] task.n_points=3                         # a quick look (CI's notebook)
name: compare_methods
kind: compare_methods
samplers: [cmaes, tpe, random]
seeds: [0, 1, 2]
budgets: [45, 100, 200]   # [-] simulations: 45 = the report procedure's initial run + 44 points
search: search            # the search task whose box and constraints the samplers use
search_overrides: {}      # keys of that task changed here, e.g. {min_hop_height: 0.01}
optimize: optimize        # the task file of the report's procedure
n_points: null            # [-] points per stage of the procedure, null = the tasks' own (11)
