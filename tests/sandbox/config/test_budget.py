"""Small inputs that asked for huge memory or work are refused up front, in one line
naming the keys, in well under a second (``CHUTE_MEMORY_GIB`` raises the budget)."""

from __future__ import annotations

import time
from pathlib import Path

import pytest

import sandbox
from continuum import run_case
from sandbox.app.cli import main
from sandbox.errors import ConfigError

BOXES = {
    "score": {"box_m": 1e-4, "scan_speed_m_s": 100, "frames": 2},
    "feed": {"delay_s": 2, "batches": 2},
    "chutes": [{"kind": "straight", "width_m": 0.12}],
}


def _refused_quickly(make, words: str) -> None:  # type: ignore[no-untyped-def]
    start = time.perf_counter()
    with pytest.raises(ConfigError, match=words):
        make()
    assert time.perf_counter() - start < 1.0


def test_line_scan_frames_beyond_the_budget_name_their_keys() -> None:
    words = r"score\.box_m = 0\.0001 is not allowed with score\.scan_speed_m_s"
    _refused_quickly(lambda: sandbox.configure(BOXES), words)


def test_the_budget_can_be_raised_for_a_machine_that_has_the_memory(monkeypatch) -> None:  # type: ignore[no-untyped-def]
    monkeypatch.setenv("CHUTE_MEMORY_GIB", "64")
    assert sandbox.configure(BOXES).score.box_m == 1e-4
    monkeypatch.setenv("CHUTE_MEMORY_GIB", "lots")
    with pytest.raises(ConfigError, match="CHUTE_MEMORY_GIB = 'lots' is not allowed"):
        sandbox.configure(BOXES)


def test_trajectories_beyond_the_budget_name_the_interval() -> None:
    feed = {"kind": "continuous", "rate_grains_s": 1000, "duration_s": 600}
    _refused_quickly(lambda: sandbox.configure(trajectory_interval_s=1e-6, feed=feed,
                                               physics={"t_max_s": 700}),
                     r"trajectory_interval_s = 1e-06 is not allowed")  # fmt: skip


def test_the_default_experiment_is_well_inside_the_budget() -> None:
    from sandbox.config.budget import BYTES_PER_BOX, budget_bytes

    config = sandbox.ExperimentConfig()
    box = config.score.box_m
    assert (0.3 / box) * (5.0 * 1.0 / config.score.frames / box) * BYTES_PER_BOX < budget_bytes()


def test_a_sweep_of_a_hundred_million_points_is_refused_before_its_list(tmp_path: Path,
                                                                     capsys) -> None:  # type: ignore[no-untyped-def]  # fmt: skip
    import tomli_w

    axes = {"seed": list(range(40)), "feed.batches": list(range(2, 42)),
            "physics.restitution_grain_grain": [0.1 + 0.01 * i for i in range(40)],
            "physics.restitution_grain_wall": [0.1 + 0.01 * i for i in range(40)],
            "feed.delay_s": [0.02 + 0.001 * i for i in range(40)]}  # fmt: skip
    path = tmp_path / "s.toml"
    path.write_text(tomli_w.dumps({"name": "big", "axes": axes}))
    from sandbox.app import sweep_file

    _refused_quickly(lambda: sweep_file.load(path), r"a sweep of at most 100000 runs")
    assert main(["sweep", str(path), "--out", str(tmp_path / "o"), "--quiet"]) == 2
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize(
    ("args", "words"),
    [(["--width-m", "100"], "width_m = 100.0 is not allowed"),
     (["--width-m", "inf"], "width_m = inf is not allowed"),
     (["--cells", "100000", "--refine", "16", "--classes", "256"],
      "--cells 100000 x --refine 16 x --classes 256")],
)  # fmt: skip
def test_compare_options_beyond_reason_are_refused_first(
    tmp_path: Path, capsys, args, words
) -> None:  # type: ignore[no-untyped-def]
    start = time.perf_counter()
    assert main(["compare", str(tmp_path / "no-such-run"), *args]) == 2
    assert time.perf_counter() - start < 1.0
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and words in err[0], err


def test_a_continuum_case_of_a_million_hours_is_refused() -> None:
    case = {"name": "x", "nu": 0.01, "diagram": {"kind": "gamma"},
            "grid": {"x_left": 0.0, "x_right": 1.0, "cells": 50}, "scheme": {},
            "initial": {"kind": "step", "left": "0.2+", "right": "0.5+", "x0": 0.5},
            "boundary": {"left": {"kind": "wall"}, "right": {"kind": "wall"}},
            "output": {"times": [0.0, 1e9]}}  # fmt: skip
    start = time.perf_counter()
    with pytest.raises(ValueError, match=r"output\.times = .* is not allowed: a march of at most"):
        run_case(case)
    assert time.perf_counter() - start < 1.0
