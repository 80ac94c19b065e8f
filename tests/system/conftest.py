"""The system tier: the package driven from outside (CLI subprocesses, FMU build/deploy/hosts,
notebooks, the wheel, Ray, processes and signals). Every test here is ``slow``, so the quick
loop ``pytest -m "not slow"`` leaves the whole tier out."""

from __future__ import annotations

from pathlib import Path

import pytest

HERE = Path(__file__).resolve().parent


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    for item in items:
        if HERE in item.path.resolve().parents:
            item.add_marker(pytest.mark.slow)
