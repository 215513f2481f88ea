"""The continuous feed: a Poisson stream at the configured rate, in grains/s or t/h."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sandbox import config as cfgmod
from sandbox.config.feedline import clear_time_s, resolved_rate_grains_s
from sandbox.errors import ConfigError
from sandbox.model.run import simulate_chute

BASE = {
    "name": "cont",
    "snapshot_times_s": [0.1],
    "trajectory_interval_s": 0.0,
    "physics": {"t_max_s": 0.6},
    "feed": {"kind": "continuous", "rate_grains_s": 2000.0, "duration_s": 0.3, "v_mean_m_s": 0.5},
    "score": {"t_start_s": 0.15, "frames": 4, "box_m": 0.005},
    "chutes": [{"kind": "straight", "width_m": 0.1, "length_m": 0.25}],
}


def _config(**feed: object) -> cfgmod.ExperimentConfig:
    data = cfgmod.to_dict(cfgmod.from_dict(BASE))
    data["feed"].update(feed)
    return cfgmod.from_dict(data)


def test_grains_enter_and_leave_at_the_configured_rate() -> None:
    cfg = _config()
    r = simulate_chute(cfg, cfg.chutes[0], np.random.default_rng(3))
    lam = 2000.0 * 0.3
    # the number that entered is Poisson(rate x duration): 4 standard deviations
    assert abs(r.entered - lam) < 4 * math.sqrt(lam)
    assert r.entered == r.exited and r.escaped == 0
    # in the steady state the exit rate is the feed rate (exits are no more variable
    # than the Poisson arrivals they come from over a window this long)
    t = r.exits["t"]
    t_fall = t.min()  # the first grain's transit
    window = (t_fall + 0.05, 0.3 + t_fall - 0.05)
    n = np.sum((t >= window[0]) & (t < window[1]))
    expected = 2000.0 * (window[1] - window[0])
    assert abs(n - expected) < 4 * math.sqrt(expected)
    ids = r.exits["grain_id"].astype(int)
    assert len(set(ids)) == len(ids) == r.entered


def test_tonnes_per_hour_is_grains_per_second_through_the_mass() -> None:
    cfg = _config(rate_grains_s=0.0, rate_t_h=0.005)
    m = cfg.grains.mass_nominal_kg
    assert resolved_rate_grains_s(cfg.feed, cfg.mixture) == pytest.approx(0.005 * 1000 / 3600 / m)


def test_a_rate_beyond_the_feed_line_is_refused_with_its_capacity() -> None:
    cfg = _config()
    places = 50  # 0.1 m at 2 mm
    capacity = places / clear_time_s(cfg.feed, cfg.mixture, cfg.physics)
    with pytest.raises(ConfigError, match=r"feed\.rate_grains_s = .* at most what the feed line"):
        _config(rate_grains_s=1.01 * capacity)
    _config(rate_grains_s=0.99 * capacity)  # just below is fine
    # clear time: v t + g t^2 / 2 = 1.05 d
    t = clear_time_s(cfg.feed, cfg.mixture, cfg.physics)
    assert 0.5 * t + 0.5 * cfg.physics.g_along_m_s2 * t**2 == pytest.approx(1.05e-3)


def test_continuous_feed_needs_exactly_one_rate() -> None:
    with pytest.raises(ConfigError, match="exactly one of feed.rate_grains_s and feed.rate_t_h"):
        _config(rate_grains_s=0.0)
    with pytest.raises(ConfigError, match="exactly one"):
        _config(rate_t_h=1.0)


def test_same_seed_same_continuous_records() -> None:
    cfg = _config(duration_s=0.1)
    a = simulate_chute(cfg, cfg.chutes[0], np.random.default_rng(8))
    b = simulate_chute(cfg, cfg.chutes[0], np.random.default_rng(8))
    assert all(np.array_equal(a.exits[k], b.exits[k]) for k in a.exits)
