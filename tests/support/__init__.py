"""Shared test support (not tests): reference computations, process helpers, stand-ins, checkers.

``helpers``: the report's numbers and independent closed-form/point-mass computations;
``processes``: starting, waiting for and reaping subprocesses, the process table in ``/proc``;
``stubs``: analytic stand-ins for the physics in tests of the studies' machinery;
``checks``: a checking Simulation shared by the contact-update tests.

``tests/`` is on ``sys.path`` (``pythonpath`` in pyproject.toml), so every tier imports these as
``from support import helpers`` or ``from support.processes import ...``.
"""
