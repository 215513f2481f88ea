"""Values that were accepted and then failed with an unclear error after the whole
simulation (a division by zero, an integer overflow) are refused up front, naming the
key: the bounds now include what the quantities derived from them need."""

from __future__ import annotations

from pathlib import Path

import pytest

import continuum
import sandbox
from sandbox.app.cli import main
from sandbox.errors import ConfigError


@pytest.mark.parametrize(
    ("settings", "key"),
    [
        ({"physics": {"air_terminal_speed_m_s": 1e-200}}, "physics.air_terminal_speed_m_s"),
        ({"physics": {"gravity_m_s2": 1e300}}, "physics.gravity_m_s2"),
        ({"trajectory_every_grain": 10**20}, "trajectory_every_grain"),
        ({"ejector": {"valve_pitch_m": 1e-320}}, "ejector.valve_pitch_m"),
        ({"ejector": {"open_time_s": 1e-300}}, "ejector.open_time_s"),
        ({"feed": {"u_distribution": "cosine", "u_wavelength_m": 1e-320}},
         "feed.u_wavelength_m"),
    ],
)  # fmt: skip
def test_a_value_whose_derived_quantities_break_is_refused(settings: dict, key: str) -> None:  # type: ignore[type-arg]
    with pytest.raises((ConfigError, ValueError), match=rf"{key.replace('.', '[.]')} = "):
        sandbox.configure(**settings)


def test_a_continuum_grid_narrower_than_round_off() -> None:
    case = {"name": "x", "nu": 0.01, "diagram": {"kind": "gamma"},
            "grid": {"x_left": 0.0, "x_right": 1e-300, "cells": 50}, "scheme": {},
            "initial": {"kind": "step", "left": "0.2+", "right": "0.5+", "x0": 0.0},
            "boundary": {"left": {"kind": "wall"}, "right": {"kind": "wall"}},
            "output": {"times": [0.0, 0.1]}}  # fmt: skip
    with pytest.raises(ValueError, match=r"grid\.x_right = 1e-300 is not allowed"):
        continuum.run_case(case)


def test_an_empty_rates_option_is_not_the_default_ladder(tmp_path: Path, capsys) -> None:  # type: ignore[no-untyped-def]
    from tests.helpers import EXAMPLES

    assert main(["capacity", str(EXAMPLES / "capacity.toml"), "--rates=", "--out",
                 str(tmp_path / "c")]) == 2  # fmt: skip
    assert "--rates = '' is not allowed" in capsys.readouterr().err
    assert not (tmp_path / "c").exists()


def test_the_examples_still_load() -> None:
    from tests.helpers import EXAMPLES

    for path in sorted(EXAMPLES.glob("*.toml")):
        if path.name.startswith(("sweep", "continuum", "optimize")):
            continue
        sandbox.load(path)
