"""``python -m cbh_exu``: see :mod:`cbh_exu.cli` (``python -m cbh_exu --help``)."""

from .cli import main

if __name__ == "__main__":
    main()
