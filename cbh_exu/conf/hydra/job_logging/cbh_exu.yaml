# Logging of a run (replaces Hydra's default, same file): progress and diagnostics of the package's
# loggers (cbh_exu.*) go to the console (stderr, short: stdout keeps only the result, so
# `python -m cbh_exu > out` holds the metrics table) and to RUN_DIR/cbh_exu.log (with times);
# a run's final result (the metrics table, the files written, a one-line error) is printed and also
# written to the log file by the logger cbh_exu.result, which does not echo on the console.
version: 1
formatters:
  console:
    format: '[%(levelname)s] %(name)s: %(message)s'
  file:
    format: '[%(asctime)s][%(name)s][%(levelname)s] - %(message)s'
handlers:
  console:
    class: logging.StreamHandler
    formatter: console
    stream: ext://sys.stderr
  file:
    class: logging.FileHandler
    formatter: file
    filename: ${hydra.runtime.output_dir}/${hydra.job.name}.log
loggers:
  cbh_exu.result:
    level: INFO
    handlers: [file]
    propagate: false
root:
  level: INFO
  handlers: [console, file]
disable_existing_loggers: false
