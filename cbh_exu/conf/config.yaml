# cbh_exu: curved-beam hopper simulation (python -m cbh_exu --help).
# The groups' keys are the fields of the dataclasses in cbh_exu/params/groups.py (with their units,
# symbols and bounds); base_config is the typed schema generated from them (cbh_exu/config.py), so
# unknown keys and non-numbers are rejected.
defaults:
  - base_config
  - design: table4_1    # Table 4.1 design, aluminium
  - beam: rigid_chain   # the report's 16-element rigid chain
  - contact: report     # Table 2.5
  - sim: default        # 10 s, fixed step 1e-3 s
  - foot: report        # Table 2.2
  - head: report        # Table 2.4
  - start: report       # the report's start: stress-free shape, step command (start=physical: static, spin-up)
  - robot: planar       # planar | spatial (3-D rigid bodies, lateral motion)
  - model: converged    # how the robot is computed: converged (Hencky 24, physical start) | report
  - task: simulate      # what to do: simulate | frequency | stiffness | ... (conf/task/)
  - override hydra/callbacks: collect  # a multirun's jobs → one results table (cbh_exu/app/collect.py)
  - override hydra/job_logging: cbh_exu  # RUN_DIR/cbh_exu.log: progress, diagnostics, the result
  - _self_

eps: null        # [-] coupling factor(s) epsilon of sweep tasks: a float or a list of floats
n: null          # [-] number of sweep points (int); null = the task's default
animate: false   # task=simulate also writes animation.gif
workers: null    # [-] parallel workers for sweeps (int); null = all cores
continuation: null  # up|down|both: task=frequency as one run, the state carried from point to point
robust: null     # [-] K: sweeps/optimize score each point by the median speed over K rotor phases

hydra:
  job:
    name: cbh_exu
    chdir: false
  help:
    app_name: cbh_exu
    header: "cbh_exu: simulate and optimize curved-beam hopper robots on Exudyn"
    footer: |-
      Powered by Hydra (https://hydra.cc); Hydra's own options: python -m cbh_exu --hydra-help
    template: |-
      ${hydra.help.header}

      Usage:  python -m cbh_exu [task=NAME] [KEY=VALUE ...]     (or: cbh_exu ...)
              python -m cbh_exu -m KEY=V1,V2 ...                (Hydra multirun: one run per value)
      All values are SI units. Output files go to the Hydra run directory (outputs/DATE/TIME/).

      Tasks (task=NAME picks a file of conf/task/; its kind decides what runs):
      ${cbh_exu_tasks:}
        Every task file: see "task:" under "Config groups" below.

      Parameters (KEY=VALUE; unit, report symbol, meaning (bounds); now = the value of this run;
      from the fields of cbh_exu/params/groups.py):
      ${cbh_exu_parameters:}

      Other keys (KEY=VALUE):
      ${cbh_exu_keys:}
        Presets (GROUP=OPTION, listed under "Config groups"): model, beam, sim, start, robot,
        design, task. Every key and its value: python -m cbh_exu --cfg job

      Examples:
        python -m cbh_exu                                          # Table 4.1 design, 10 s, converged model
        python -m cbh_exu model=report                             # the same robot as the report computed it
        python -m cbh_exu design.omega=20 design.thickness=1.2e-3 sim.t_end=5
        python -m cbh_exu beam=ancf beam.n_elements=8 animate=true
        python -m cbh_exu task=stiffness eps=0.8,1.2 n=11 workers=4  # a sweep: width * 0.8..1.2, 11 points
        python -m cbh_exu task=shape eps=0.8,1.0,1.2               # three points exactly
        python -m cbh_exu task=frequency eps=18,21 n=7             # omega = 18..21 rad/s itself
        python -m cbh_exu task=optimize                            # writes RUN_DIR/conf/design/best.yaml
        python -m cbh_exu task=optimize sim=fast                   # faster, within the 1 % rule
        python -m cbh_exu task=fidelity
        python -m cbh_exu task=search sim=fast                     # 200 trials of CMA-ES
        python -m cbh_exu task=search hydra.run.dir=RUN_DIR        # continue that study
        python -m cbh_exu task=compare_methods sim=fast
        python -m cbh_exu task=sensitivity sim=fast
        python -m cbh_exu task=fmu
        python -m cbh_exu --config-dir RUN_DIR/conf design=best    # run that saved design
        python -m cbh_exu -m design.omega=18,19,20                 # three runs (multirun)

      Config groups (GROUP=OPTION):
      $APP_CONFIG_GROUPS
      ${hydra.help.footer}
