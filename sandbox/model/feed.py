"""How grains enter: the random draws of each new grain (speeds, type, size, angle).

Where they enter, the feed line and its checks, is pure geometry and lives in
:mod:`sandbox.config.feedline`; this module draws from the run's random stream, in
an order that does not depend on the feed's kind (``docs/theory.md``, "Feed")."""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from ..config import FeedConfig, GrainConfig, Mixture


def batch_velocities(
    rng: np.random.Generator, n: int, feed: FeedConfig, x: NDArray[np.float64] | None = None
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Horizontal and downward speeds (m/s) of one batch of ``n`` grains.

    ``x`` (metres from the first grain of the line, as the thesis's x_i) is
    needed by the periodic feeds: ``cosine`` is u = A cos(2 pi x / wavelength)
    (thesis App. B), ``thesis`` is the thesis's u_i = (-1)^i A sin(x_i / 1 m)
    (ch. 3). The random feeds
    ignore it. The downward speeds are drawn in every case, so the stream of
    random numbers does not depend on the feed's kind.
    """
    a = feed.u_fluctuation_m_s
    if feed.u_distribution in ("cosine", "thesis") and (x is None or len(x) != n):
        raise ValueError(f"feed.u_distribution = {feed.u_distribution!r} needs the n positions x")
    if feed.u_distribution == "uniform":
        u = rng.uniform(-a, a, n)
    elif feed.u_distribution == "normal":
        u = rng.normal(0.0, a, n)
    elif feed.u_distribution == "cosine":
        u = a * np.cos(2 * np.pi * np.asarray(x) / feed.u_wavelength_m)
    else:
        u = a * (-1.0) ** np.arange(n) * np.sin(np.asarray(x))
    v = feed.v_mean_m_s + rng.uniform(0.0, feed.v_fluctuation_m_s, n)
    return u, v


def grain_draws(
    rng: np.random.Generator, n: int, grains: GrainConfig
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Size factors and angles (radians from the x axis) of ``n`` new grains: rice
    along the chute (pi/2) turned by up to half ``angle_spread_deg`` either way. Numbers
    are drawn only for a spread > 0, so equal disks use the stream as before."""
    scale = (
        rng.uniform(1.0 - grains.size_spread, 1.0 + grains.size_spread, n)
        if grains.size_spread > 0
        else np.ones(n)
    )
    half = 0.5 * math.radians(grains.angle_spread_deg)
    turn = rng.uniform(-half, half, n) if grains.rice and half > 0 else np.zeros(n)
    return scale, 0.5 * math.pi + turn


def mixture_draws(
    rng: np.random.Generator, n: int, mix: Mixture
) -> tuple[NDArray[np.int64], NDArray[np.float64], NDArray[np.float64]]:
    """Type indices, size factors and angles of ``n`` new grains: each grain's type
    drawn by the mixture's shares, then each type's grains drawn as
    :func:`grain_draws`, type by type. One type draws no type numbers, so a plain
    feed uses the stream as before."""
    if len(mix.types) == 1:
        return np.zeros(n, dtype=np.int64), *grain_draws(rng, n, mix.types[0])
    types = rng.choice(len(mix.types), size=n, p=np.asarray(mix.fractions))
    scale, angle = np.ones(n), np.zeros(n)
    for k, t in enumerate(mix.types):
        mine = types == k
        scale[mine], angle[mine] = grain_draws(rng, int(mine.sum()), t)
    return types.astype(np.int64), scale, angle
