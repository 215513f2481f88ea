"""What every test package shares: the ``--run-slow`` option that the long validation
runs (marked ``slow``) need. Nothing here imports the sandbox, so the analysis and
continuum suites run where pymunk is not installed; the sandbox's fixtures are in
``tests/sandbox/conftest.py``."""

from __future__ import annotations

import pytest


def pytest_addoption(parser: pytest.Parser) -> None:
    parser.addoption(
        "--run-slow",
        action="store_true",
        help="also run the long validation runs marked slow (CI runs them after the suite)",
    )


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    if config.getoption("--run-slow"):
        return
    skip = pytest.mark.skip(reason="a long validation run: pytest -m slow --run-slow")
    for item in items:
        if "slow" in item.keywords:
            item.add_marker(skip)
