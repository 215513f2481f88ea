"""Derived physical quantities are checked before pymunk sees them: a grain whose mass
is infinite would abort Chipmunk (the process, or a notebook's kernel), a subnormal one
trips its assertions. Each is one line naming the key, in a process that must not abort."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest


@pytest.mark.parametrize(
    ("text", "key"),
    [
        ("[grains]\nthickness_m = 1e308\ndensity_kg_m3 = 1e308\n", "grains.density_kg_m3"),
        ("[grains]\nmass_kg = 1e-320\n", "grains.mass_kg"),
        ("[grains]\nmass_kg = 1e6\n", "grains.mass_kg"),
        ("[grains]\ndensity_kg_m3 = 1e-300\n", "grains.density_kg_m3"),
    ],
)
def test_an_impossible_grain_mass_is_one_line_not_an_abort(
    text: str, key: str, tmp_path: Path
) -> None:
    path = tmp_path / "c.toml"
    path.write_text(text)
    done = subprocess.run(
        [sys.executable, "-m", "sandbox", "run", str(path), "--out", str(tmp_path / "o"),
         "--quiet"],
        capture_output=True, text=True, timeout=120,
    )  # fmt: skip
    assert done.returncode == 2, (done.returncode, done.stderr)
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"chute run: error: {key} = "), lines
    assert "kg" in lines[0] and not (tmp_path / "o").exists()


def test_the_default_grains_are_well_inside_the_mass_range() -> None:
    from sandbox.config import GrainConfig
    from sandbox.config.sections import MAX_MASS_KG, MIN_MASS_KG

    for g in (GrainConfig(), GrainConfig(shape="rice", density_kg_m3=1036, thickness_m=2.5e-3)):
        assert 1e3 * MIN_MASS_KG < g.mass_nominal_kg < 1e-3 * MAX_MASS_KG
