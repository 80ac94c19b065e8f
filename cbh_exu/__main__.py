"""``python -m cbh_exu``: see :mod:`cbh_exu.app.cli` (``python -m cbh_exu --help``)."""

from .app.cli import main

if __name__ == "__main__":
    main()
