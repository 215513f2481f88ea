"""Every example configuration loads."""

from __future__ import annotations

from pathlib import Path

import pytest

from sandbox import config as cfgmod

EXAMPLES = sorted((Path(__file__).parent.parent / "examples").glob("*.toml"))


@pytest.mark.parametrize("path", EXAMPLES, ids=[p.name for p in EXAMPLES])
def test_example_loads(path: Path) -> None:
    cfg = cfgmod.load(path)
    assert cfg.chutes
