"""The same configuration and seed give the same records, bit for bit."""

from __future__ import annotations

import dataclasses

import numpy as np

from sandbox.model.pool import simulate_all
from tests.sandbox.helpers import small_config


def _same(a, b) -> None:
    for ra, rb in zip(a, b, strict=True):
        assert ra.chute == rb.chute
        for k in ra.exits:
            assert ra.exits[k].tobytes() == rb.exits[k].tobytes(), (ra.chute, k)


def test_serial_runs_are_identical() -> None:
    cfg = small_config()
    _same(simulate_all(cfg, workers=1), simulate_all(cfg, workers=1))


def test_parallel_equals_serial() -> None:
    cfg = small_config()
    serial = simulate_all(cfg, workers=1)
    _same(serial, simulate_all(cfg, workers=2))
    assert all(r.exited == r.entered and r.escaped == 0 for r in serial)


def test_seed_changes_the_feed() -> None:
    cfg = small_config()
    a = simulate_all(cfg, workers=1)[0].exits["x"]
    b = simulate_all(dataclasses.replace(cfg, seed=2), workers=1)[0].exits["x"]
    assert not np.array_equal(a, b)
