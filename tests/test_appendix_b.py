"""Thesis App. B: a periodic feed u = A cos(k x) forms clusters one wavelength apart.

Oracle (REFERENCE.md section 3): with lambda = m d (d the grain spacing) and
e -> 0, clusters form at the roots of u where u falls, one per wavelength, so
their spacing is m d: 0.0040, 0.0060, 0.0080 m for m = 2, 3, 4 (the thesis
observed 0.0039, 0.0057, 0.0075 m at e = 0.01, Table B.1). For e > 0 the
spacing shrinks by about s = e (u1 - u2) t, here at most 0.01 * 0.02 * 0.3 =
6e-5 m, so the expected spacing is m d to within 2%.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from sandbox.config import ExperimentConfig, FeedConfig, PhysicsConfig
from sandbox.geometry import StraightChute
from sandbox.run import simulate_chute

SPACING = 0.002


def cluster_spacing(x: np.ndarray, diameter: float) -> float:
    """Median distance between centroids of touching groups along the row."""
    xs = np.sort(x)
    breaks = np.flatnonzero(np.diff(xs) > 1.05 * diameter)
    groups = np.split(xs, breaks + 1)
    centres = np.array([g.mean() for g in groups if g.size >= 2])
    return float(np.median(np.diff(centres)))


@pytest.mark.parametrize("m", [2, 3, 4])
def test_cosine_feed_clusters_one_wavelength_apart(m: int) -> None:
    config = ExperimentConfig(
        name="appb",
        snapshot_times_s=(0.29,),
        physics=dataclasses.replace(
            PhysicsConfig(), restitution_grain_grain=0.01, restitution_grain_wall=0.01, t_max_s=0.3
        ),
        feed=FeedConfig(
            batches=1,
            spacing_m=SPACING,
            u_distribution="cosine",
            u_fluctuation_m_s=0.01,
            u_wavelength_m=m * SPACING,
            v_fluctuation_m_s=0.0,
        ),
        chutes=(StraightChute(name="row", width_m=0.3, length_m=1.0),),
    )
    res = simulate_chute(config, config.chutes[0], np.random.default_rng(0))
    x = res.snapshots[0.29][:, 0]
    assert x.size == 150
    spacing = cluster_spacing(x, config.grains.diameter_m)
    assert spacing == pytest.approx(m * SPACING, rel=0.02)
