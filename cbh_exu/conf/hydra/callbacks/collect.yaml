# @package hydra.callbacks
# Collect a multirun sweep's jobs into one results.csv / speed_vs_eps.png / best_design.yaml in the
# sweep folder, and make the multirun's exit status the largest of its jobs' whatever the launcher
# (cbh_exu/app/collect.py). Enable with `+hydra/callbacks=collect` on the command line, or (the
# project default) through conf/config.yaml's hydra.callbacks.
collect_sweep:
  _target_: cbh_exu.app.collect.CollectSweep
exit_status:
  _target_: cbh_exu.app.collect.JobExitStatus
# every refusal of a single run before Hydra makes its folder or writes .hydra/ and the log
precheck:
  _target_: cbh_exu.app.cli.Precheck
# hydra/launcher=ray_local: Ray's session_* folders in a temporary folder removed at the end
ray_temp_dir:
  _target_: cbh_exu.app.collect.RayTempDir
