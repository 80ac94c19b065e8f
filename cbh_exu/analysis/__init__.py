"""Analysis of a run's results: quantities computed from a trajectory (stress, ...).

Pure numpy on what a simulation recorded; nothing here builds or steps an Exudyn system.
"""
