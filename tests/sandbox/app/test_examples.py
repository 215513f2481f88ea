"""Every example configuration loads: experiments with sandbox.config, continuum cases
(``continuum_*.toml``) with continuum.case, sweeps (``sweep_*.toml``) with sandbox.app.sweep
(which builds and validates every point's configuration), studies (``optimize_*.toml``)
with sandbox.app.study_file (which tries every parameter's bounds on the base)."""

from __future__ import annotations

from pathlib import Path

import pytest

from continuum import case as casemod
from sandbox import config as cfgmod
from sandbox.app import study_file
from sandbox.app import sweep as sweepmod
from tests.helpers import EXAMPLES as FOLDER

EXAMPLES = sorted(
    p for p in FOLDER.glob("*.toml") if not p.name.startswith(("continuum_", "sweep_", "optimize_"))
)
STUDIES = sorted(FOLDER.glob("optimize_*.toml"))
CASES = sorted(FOLDER.glob("continuum_*.toml"))
SWEEPS = sorted(FOLDER.glob("sweep_*.toml"))


@pytest.mark.parametrize("path", EXAMPLES, ids=[p.name for p in EXAMPLES])
def test_example_loads(path: Path) -> None:
    cfg = cfgmod.load(path)
    assert cfg.chutes


@pytest.mark.parametrize("path", CASES, ids=[p.name for p in CASES])
def test_continuum_case_loads(path: Path) -> None:
    case = casemod.load(path)
    assert case.times and case.problem.grid.cells >= 3


@pytest.mark.parametrize("path", SWEEPS, ids=[p.name for p in SWEEPS])
def test_sweep_loads(path: Path) -> None:
    spec = sweepmod.load(path)
    assert len(spec.points()) == len(spec.settings) * spec.replicates >= 2


@pytest.mark.parametrize("path", STUDIES, ids=[p.name for p in STUDIES])
def test_study_loads(path: Path) -> None:
    study = study_file.load(path)
    assert study.parameters and study.trials >= 8 and study.validate_seeds >= 10
