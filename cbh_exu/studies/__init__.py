"""Studies: many simulations of one or more designs (sweeps, optimization, robustness, search).

Physics lives below (``cbh_exu.simulation``, ``cbh_exu.metrics``); a study turns typed parameters
into many runs and their results, and knows nothing of Hydra (the CLI adapters pass it typed
parameters and plain values).
"""
