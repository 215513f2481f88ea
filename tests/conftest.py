"""Shared fixtures: small configurations and one real default run."""

from __future__ import annotations

from pathlib import Path

import pytest

from sandbox.app.cli import main


@pytest.fixture(scope="session")
def default_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The README's main job: ``chute run`` with no configuration."""
    out = tmp_path_factory.mktemp("default") / "run"
    assert main(["run", "--out", str(out), "--quiet"]) == 0
    return out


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
