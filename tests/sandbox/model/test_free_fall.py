"""One grain down a frictionless straight chute: closed-form free fall."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from sandbox.config import ExperimentConfig, FeedConfig, PhysicsConfig
from sandbox.geometry import StraightChute
from sandbox.model.records import crossing
from sandbox.model.run import simulate_chute


@pytest.mark.parametrize("dt_s", [2e-5, 0.0], ids=["fixed", "adaptive"])
def test_exit_speed_and_time_match_free_fall(dt_s: float) -> None:
    v0, width, length = 0.7, 0.1, 1.0
    cfg = dataclasses.replace(
        ExperimentConfig(),
        physics=PhysicsConfig(dt_s=dt_s),
        snapshot_times_s=(),
        # spacing = width puts exactly one grain on the feed line, at the centre
        feed=dataclasses.replace(
            FeedConfig(),
            batches=1,
            spacing_m=width,
            u_fluctuation_m_s=0.0,
            v_mean_m_s=v0,
            v_fluctuation_m_s=0.0,
        ),
        chutes=(StraightChute(name="straight", width_m=width, length_m=length),),
    )
    res = simulate_chute(cfg, cfg.chutes[0], np.random.default_rng(0))
    assert res.exited == 1 and res.escaped == 0
    g = cfg.physics.g_along_m_s2
    drop = length - cfg.feed.spawn_y_m
    v_exact = math.sqrt(v0**2 + 2 * g * drop)
    t_exact = (v_exact - v0) / g
    # Symplectic Euler keeps v exact at step times and is O(dt) in position:
    # the exit speed error is below g dt / v relative, the time error below dt
    # (an adaptive step: its largest).
    dt = cfg.physics.dt_most_s
    assert abs(res.exits["vy"][0] / v_exact - 1) < g * dt / v_exact
    assert abs(res.exits["vy"][0] / v_exact - 1) < 0.01  # the 1 %
    assert abs(res.exits["t"][0] - t_exact) < dt
    assert abs(res.exits["x"][0] - width / 2) < 1e-12


def test_crossing_interpolation_is_exact_for_ballistic_motion() -> None:
    g, t_cross, y_line = 8.5, 0.3, 1.0
    vy_c, vx = 4.0, 0.2
    tau = np.array([0.0, 1e-4, 3e-4])  # time since the crossing
    y = y_line + vy_c * tau + 0.5 * g * tau**2
    state = np.column_stack(
        [0.1 + vx * tau, y, np.full(3, vx), vy_c + g * tau, 0.5 + 2.0 * tau, np.full(3, 2.0)]
    )
    out = crossing(state, y_line, g, t_cross + tau)
    np.testing.assert_allclose(out[:, 0], t_cross, atol=1e-15)
    np.testing.assert_allclose(out[:, 1], 0.1, atol=1e-15)
    np.testing.assert_allclose(out[:, 4], vy_c, atol=1e-12)
    np.testing.assert_allclose(out[:, 5], 0.5, atol=1e-15)
