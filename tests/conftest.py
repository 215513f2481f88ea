"""Shared fixtures: small configurations and one real default run."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import pytest

from sandbox.cli import main
from sandbox.config import ExperimentConfig, FeedConfig
from sandbox.geometry import StraightChute


@pytest.fixture(scope="session")
def default_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The README's main job: ``chute run`` with no configuration."""
    out = tmp_path_factory.mktemp("default") / "run"
    assert main(["run", "--out", str(out), "--quiet"]) == 0
    return out


def small_config(**feed: object) -> ExperimentConfig:
    """Two short chutes and a few batches: seconds, not minutes."""
    base = ExperimentConfig()
    return dataclasses.replace(
        base,
        name="small",
        snapshot_times_s=(0.2,),
        feed=dataclasses.replace(FeedConfig(), batches=2, **feed),  # type: ignore[arg-type]
        chutes=(
            StraightChute(name="straight", width_m=0.1, length_m=0.3),
            StraightChute(name="narrow", width_m=0.05, length_m=0.3),
        ),
    )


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
