"""Where and how grains enter: batches on a line across the top (thesis ch. 3)."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from .errors import bad
from .geometry import Chute

if TYPE_CHECKING:
    from .config import ExperimentConfig, FeedConfig, GrainConfig, Mixture


def spawn_x(chute: Chute, spacing_m: float, spawn_y_m: float) -> NDArray[np.float64]:
    """Centres of one batch line at depth ``spawn_y_m`` (metres): in each lane (the
    whole width, or each channel between ridges) ``floor(lane / spacing)`` grains
    ``spacing_m`` apart, centred in the lane."""
    out = []
    for lo, hi in chute.lanes(spawn_y_m):
        width = hi - lo
        n = int(math.floor(width / spacing_m + 1e-9))
        offset = lo + 0.5 * (width - n * spacing_m) + 0.5 * spacing_m
        out.append(offset + spacing_m * np.arange(n, dtype=np.float64))
    return np.concatenate(out) if out else np.zeros(0)


def line_x(chute: Chute, feed: FeedConfig) -> NDArray[np.float64]:
    """Centres of one batch line: the whole line at ``feed.spacing_m``
    (:func:`spawn_x`), or with ``feed.count > 0`` that many grains ``spacing_m``
    apart in the middle of it (checked to fit by :func:`check_feed`)."""
    xs = spawn_x(chute, feed.spacing_m, feed.spawn_y_m)
    if feed.count == 0 or feed.count >= xs.size:
        return xs
    first = (xs.size - feed.count) // 2
    return xs[first : first + feed.count]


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
    kinds = rng.choice(len(mix.types), size=n, p=np.asarray(mix.fractions))
    scale, angle = np.ones(n), np.zeros(n)
    for k, t in enumerate(mix.types):
        mine = kinds == k
        scale[mine], angle[mine] = grain_draws(rng, int(mine.sum()), t)
    return kinds.astype(np.int64), scale, angle


def _turned(grains: GrainConfig) -> float:
    """The largest turn of a released rice grain from the chute direction, radians."""
    return min(0.5 * math.radians(grains.angle_spread_deg), 0.5 * math.pi)


def _extent(grains: GrainConfig, a: float, b: float) -> float:
    """The largest a |sin t| + b |cos t| over the release turns t of the largest grain:
    it grows with t up to atan(a / b)."""
    t = min(_turned(grains), math.atan2(a, b))
    return (1.0 + grains.size_spread) * (a * math.sin(t) + b * math.cos(t))


def across_m(grains: GrainConfig) -> float:
    """The widest a released grain is across the chute (largest size, largest turn):
    L sin(t) + W cos(t) for a rice grain turned by t from the chute direction."""
    if not grains.rice:
        return grains.diameter_m * (1.0 + grains.size_spread)
    return _extent(grains, grains.length_m, grains.width_m)


def along_m(grains: GrainConfig) -> float:
    """The longest a released grain is down the chute: W sin(t) + L cos(t)."""
    if not grains.rice:
        return grains.diameter_m * (1.0 + grains.size_spread)
    return _extent(grains, grains.width_m, grains.length_m)


def pass_m(grains: GrainConfig) -> float:
    """The narrowest gap the largest grain passes (its width when aligned)."""
    return (grains.width_m if grains.rice else grains.diameter_m) * (1.0 + grains.size_spread)


def rate_grains_s(config: ExperimentConfig) -> float:
    """A continuous feed's rate in grains per second (``rate_t_h`` through the grain mass)."""
    f = config.feed
    if f.rate_grains_s > 0:
        return f.rate_grains_s
    return f.rate_t_h * 1000.0 / 3600.0 / config.mixture.mass_mean_kg


def duration_s(config: ExperimentConfig) -> float:
    """How long a continuous feed runs."""
    return config.feed.duration_s or config.physics.t_max_s


def clear_time_s(config: ExperimentConfig) -> float:
    """Time for a grain released at the slowest inlet speed to move 1.05 times its length
    down the chute (a diameter for disks), clearing its place on the feed line:
    v t + g t^2 / 2 = 1.05 d."""
    v, g = config.feed.v_mean_m_s, config.physics.g_along_m_s2
    d = 1.05 * max(along_m(t) for t in config.types)
    if g == 0:
        return d / v if v > 0 else math.inf
    return 2.0 * d / (v + math.sqrt(v * v + 2.0 * g * d))


def max_speed_m_s(config: ExperimentConfig, chute: Chute) -> float:
    """The nominal top speed on the chute: the fastest inlet speed plus free fall
    over the chute's length. Collisions can push a few grains past it (oblique
    impacts pass transverse speed on: 4.7 m/s against 4.1 m/s seen at the bent
    chute's exit), so the step bound below keeps a factor 2 margin."""
    f = config.feed
    u_max = f.u_fluctuation_m_s * (1.0 if f.u_distribution == "uniform" else 6.0)
    v_in = f.v_mean_m_s + f.v_fluctuation_m_s
    v_out = math.sqrt(v_in**2 + 2.0 * config.physics.g_along_m_s2 * chute.length_m)
    return math.hypot(u_max, v_out)


def check_feed(config: ExperimentConfig, chute: Chute) -> None:
    """Refuse feeds that cannot work: grains overlapping each other or a wall,
    batches landing on the previous one, or a step long enough to tunnel."""
    f, g = config.feed, config.mixture
    where = f"chutes.{chute.name}"
    across = max(across_m(t) for t in g.types)
    along = max(along_m(t) for t in g.types)
    gap = max(pass_m(t) for t in g.types)
    what = "the grain diameter" if not g.rice else "the widest a released rice grain is across"
    if len(g.types) > 1:
        what = "the widest grain of any type across"
    if f.spacing_m < across:
        raise bad(
            "feed.spacing_m",
            f.spacing_m,
            f">= {what} ({across:.4g} m, largest size) so that grains do not overlap",
        )
    if not 0.5 * along <= f.spawn_y_m < chute.length_m:
        raise bad(
            "feed.spawn_y_m",
            f.spawn_y_m,
            f"between half a grain ({0.5 * along:.4g} m) and {where}.length_m ({chute.length_m})",
        )
    xs = spawn_x(chute, f.spacing_m, f.spawn_y_m)
    if f.count > xs.size:
        raise bad(
            "feed.count",
            f.count,
            f"at most {xs.size}: more grains than fit on the feed line of {where} "
            f"({chute.inlet_width_m:g} m wide at feed.spacing_m = {f.spacing_m:g} m), "
            "or 0 for a full line",
        )
    if xs.size == 0:
        raise bad(
            "feed.spacing_m",
            f.spacing_m,
            f"at most the inlet width of {where} ({chute.inlet_width_m:g} m)",
        )
    # Walls may slope: every grain must clear both walls near the feed line.
    ys = f.spawn_y_m + 0.5 * along * np.array([-1.0, 0.0, 1.0])
    gap_left = xs.min() - np.max(chute.left_x(np.clip(ys, 0, None)))
    gap_right = np.min(chute.right_x(np.clip(ys, 0, None))) - xs.max()
    if min(gap_left, gap_right) < 0.5 * across:
        raise bad(
            "feed.spacing_m",
            f.spacing_m,
            f"a spacing whose feed line keeps every grain clear of the walls of {where}",
        )
    for lo, hi in chute.lanes(f.spawn_y_m):
        if hi - lo < across:
            raise bad(
                f"{where}",
                chute.name,
                f"a lane of {hi - lo:g} m at the feed line is narrower than a grain "
                f"({across:.4g} m)",
            )
    if chute.min_width_m() < gap:
        raise bad(
            f"{where}",
            chute.name,
            f"a chute whose narrowest gap ({chute.min_width_m():g} m) lets a grain "
            f"({gap:.4g} m) reach the exit",
        )
    if f.kind == "continuous":
        # each place on the line takes a grain at most once per clear time
        capacity = xs.size / clear_time_s(config)
        rate = rate_grains_s(config)
        if rate > capacity:
            key, value = (
                ("feed.rate_grains_s", f.rate_grains_s)
                if f.rate_grains_s
                else ("feed.rate_t_h", f.rate_t_h)
            )
            raise bad(
                key,
                value,
                f"at most what the feed line of {where} can take: {capacity:.4g} grains/s "
                f"({xs.size} places, each free again {clear_time_s(config):.3g} s after a "
                f"grain enters at feed.v_mean_m_s = {f.v_mean_m_s}); this is {rate:.4g} "
                "grains/s. A faster inlet speed or a wider chute takes more",
            )
    # thesis ch. 3: a batch enters when the previous one has moved on; all
    # downward speeds are >= v_mean, so the slowest grain has moved this far.
    moved = f.v_mean_m_s * f.delay_s + 0.5 * config.physics.g_along_m_s2 * f.delay_s**2
    if f.kind == "batches" and f.batches > 1 and moved < 1.05 * along:
        if config.physics.g_along_m_s2 > 0:
            need = math.sqrt(2.1 * along / config.physics.g_along_m_s2)
            words = f"at least {need:.3g} s with feed.v_mean_m_s = 0"
        else:  # no gravity along the chute: only the inlet speed moves a batch on
            words = (
                "feed.v_mean_m_s x feed.delay_s at least 1.05 grain lengths, as there is "
                "no gravity along the chute (physics.gravity_m_s2 = 0)"
            )
        raise bad("feed.delay_s", f.delay_s, f"long enough for a batch to clear the next: {words}")
    # A zero-thickness wall is tunnelled when a step moves a grain more than
    # half its thinnest extent; keep a factor 2 margin.
    v = max_speed_m_s(config, chute)
    half_thin = 0.5 * g.thin_m
    dt_max = 0.5 * half_thin / v
    if config.physics.dt_s > dt_max:
        raise bad(
            "physics.dt_s",
            config.physics.dt_s,
            f"at most {dt_max:.3g} s: grains reach {v:.3g} m/s on {where} and must "
            f"move less than half of half their thinnest extent ({0.5 * half_thin:g} m) "
            "per step",
        )
