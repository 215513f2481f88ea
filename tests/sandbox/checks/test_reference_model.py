"""The pymunk sandbox against an independent numpy implementation of the thesis's own
hard-disk model (ch. 3) on the same one-line problem, from identical starts."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from scipy import stats

from sandbox.checks.reference import hard_disks
from sandbox.config import ExperimentConfig, FeedConfig, PhysicsConfig
from sandbox.config.feedline import line_x
from sandbox.geometry import StraightChute
from sandbox.model.feed import batch_velocities
from sandbox.model.run import simulate_chute

SEEDS = range(6)
CONFIG = ExperimentConfig(
    name="reference",
    snapshot_times_s=(),
    trajectory_interval_s=0.0,
    physics=dataclasses.replace(
        PhysicsConfig(), restitution_grain_grain=0.4, restitution_grain_wall=0.4, t_max_s=0.6
    ),
    feed=dataclasses.replace(
        FeedConfig(),
        batches=1,
        u_distribution="uniform",
        u_fluctuation_m_s=0.1,
        v_fluctuation_m_s=0.0,
    ),
    chutes=(StraightChute(name="line", width_m=0.3, length_m=0.5),),
)


def _both(seed: int) -> tuple[dict[str, np.ndarray], object]:
    chute = CONFIG.chutes[0]
    sandbox = simulate_chute(CONFIG, chute, np.random.default_rng(seed)).exits
    xs = line_x(chute, CONFIG.feed)
    u, v = batch_velocities(np.random.default_rng(seed), xs.size, CONFIG.feed, xs - xs[0])
    ref = hard_disks(
        xs,
        u,
        v,
        y0=CONFIG.feed.spawn_y_m,
        diameter=CONFIG.grains.diameter_m,
        width=chute.width_m,
        length=chute.exit_y,
        g=CONFIG.physics.g_along_m_s2,
        e=0.4,
        e_wall=0.4,
        dt=2e-5,  # the reference's own fixed step
        t_max=CONFIG.physics.t_max_s,
    )
    return sandbox, ref


@pytest.mark.slow  # a minute of two models side by side: run in CI's validation step
def test_sandbox_and_reference_agree_statistically() -> None:
    mean_u_sandbox, mean_u_ref, x_sandbox, x_ref = [], [], [], []
    for seed in SEEDS:
        sb, ref = _both(seed)
        assert len(sb["x"]) == len(ref.x) == 150  # every disk leaves in both
        mean_u_sandbox.append(np.mean(np.abs(sb["vx"])))
        mean_u_ref.append(np.mean(np.abs(ref.vx)))
        x_sandbox.append(sb["x"])
        x_ref.append(ref.x)
    # mean |u| at the exit: paired by seed (same start), the difference within three
    # standard errors of its own spread over the seeds
    diff = np.array(mean_u_sandbox) - np.array(mean_u_ref)
    se = diff.std(ddof=1) / np.sqrt(len(diff))
    assert abs(diff.mean()) < 3 * se + 1e-12, (diff.mean(), se)
    # |u| falls from the feed's mean 0.05 m/s through the inelastic collisions in both
    assert np.mean(mean_u_ref) < 0.05 and np.mean(mean_u_sandbox) < 0.05
    # the final x distribution: two-sample Kolmogorov-Smirnov on the pooled exits
    ks = stats.ks_2samp(np.concatenate(x_sandbox), np.concatenate(x_ref), method="asymp")
    assert ks.pvalue > 0.01, ks
