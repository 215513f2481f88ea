"""The feed line across the top of a chute, and the checks that a feed can work there.

Pure geometry on the configuration's sections (no pymunk): where the grains of one
line sit, how much room a released grain takes, how fast a continuous feed may go,
and the step bound against tunnelling (``docs/theory.md``, "Feed and step"). The
configuration calls :func:`check_feed` for every chute, so a feed that cannot work is
refused before any simulation.

Values resolved from several keys carry the prefix ``resolved_``
(:func:`resolved_rate_grains_s`, :func:`resolved_duration_s`) so that they are not
mistaken for the raw keys ``feed.rate_grains_s`` and ``feed.duration_s``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from ..errors import bad
from ..geometry import Chute
from .mixture import Mixture
from .sections import FeedConfig, GrainConfig, PhysicsConfig


def spawn_x(chute: Chute, spacing_m: float, spawn_y_m: float) -> NDArray[np.float64]:
    """Centres of one batch line at depth ``spawn_y_m`` (metres): in each lane (the
    whole width, or each channel between ridges) ``floor(lane / spacing)`` grains
    ``spacing_m`` apart, centred in the lane.

    >>> from sandbox.geometry import StraightChute
    >>> spawn_x(StraightChute(width_m=0.01), 0.002, 0.002)
    array([0.001, 0.003, 0.005, 0.007, 0.009])
    """
    out = []
    for lo, hi in chute.lanes(spawn_y_m):
        width = hi - lo
        n = int(math.floor(width / spacing_m + 1e-9))
        offset = lo + 0.5 * (width - n * spacing_m) + 0.5 * spacing_m
        out.append(offset + spacing_m * np.arange(n, dtype=np.float64))
    return np.concatenate(out) if out else np.zeros(0)


THROUGHPUT_RULES = {
    "per_chute": "equal grains per second on every chute",
    "per_width": "equal grains per second per metre of inlet width",
    "none": "not made equal: each chute fed as its own inlet takes",
}
"""The equal-throughput rules (``feed.equal_throughput``) and what each means."""


def line_count(feed: FeedConfig, chutes: Sequence[Chute]) -> int:
    """Grains per batch line for an experiment of these chutes: ``feed.count``, or with
    ``feed.equal_throughput = "per_chute"`` and ``count = 0`` (several chutes, batches)
    what the shortest line holds, so that every chute is fed at one rate; 0: the whole
    line. Per chute, under every rule: :func:`line_counts`.

    >>> from sandbox.geometry import thesis_chutes
    >>> line_count(FeedConfig(), thesis_chutes()), line_count(FeedConfig(), thesis_chutes()[:1])
    (75, 0)
    """
    if feed.kind != "batches" or feed.count or feed.throughput_rule != "per_chute":
        return feed.count
    if len(chutes) < 2:
        return feed.count
    return min(spawn_x(c, feed.spacing_m, feed.spawn_y_m).size for c in chutes)


def inlet_width_m(chute: Chute, feed: FeedConfig) -> float:
    """The open width of ``chute``'s inlet line (between its walls, less its ridges)."""
    return float(sum(hi - lo for lo, hi in chute.lanes(feed.spawn_y_m)))


def width_shares(feed: FeedConfig, chutes: Sequence[Chute]) -> list[float]:
    """Each chute's feed against the first chute's: its inlet width over the first's
    under ``equal_throughput = "per_width"``, 1 under the other rules."""
    if feed.throughput_rule != "per_width":
        return [1.0] * len(chutes)
    w0 = inlet_width_m(chutes[0], feed)
    return [inlet_width_m(c, feed) / w0 for c in chutes]


def line_counts(feed: FeedConfig, chutes: Sequence[Chute]) -> list[int]:
    """Grains per batch line of each chute (0: its whole line): :func:`line_count` for
    every chute, but under ``"per_width"`` the first chute's count (``feed.count``, or
    its whole line) scaled by each chute's inlet width and rounded.

    >>> from sandbox.geometry import StraightChute
    >>> chutes = [StraightChute(name="a", width_m=0.3), StraightChute(name="b", width_m=0.04)]
    >>> line_counts(FeedConfig(equal_throughput="per_width"), chutes)
    [0, 20]
    >>> line_counts(FeedConfig(), chutes)
    [20, 20]
    """
    if feed.kind != "batches" or feed.throughput_rule != "per_width":
        return [line_count(feed, chutes)] * len(chutes)
    first = feed.count or spawn_x(chutes[0], feed.spacing_m, feed.spawn_y_m).size
    shares = width_shares(feed, chutes)
    return [feed.count] + [max(1, int(round(first * k))) for k in shares[1:]]


def line_x(chute: Chute, feed: FeedConfig, count: int | None = None) -> NDArray[np.float64]:
    """Centres of one batch line: the whole line at ``feed.spacing_m``
    (:func:`spawn_x`), or with ``feed.count > 0`` that many grains: spread evenly over
    the whole inlet with ``feed.equal_throughput`` (as a vibrating tray covers it;
    never closer than ``spacing_m``), else ``spacing_m`` apart in the middle. The count
    is checked to fit by :func:`check_feed`; ``count`` (default ``feed.count``) is the
    experiment's :func:`line_count`.

    >>> from sandbox.geometry import StraightChute
    >>> line_x(StraightChute(width_m=0.01), FeedConfig(count=2)).tolist()
    [0.0025, 0.0075]
    >>> line_x(StraightChute(width_m=0.01), FeedConfig(count=2, equal_throughput=False)).tolist()
    [0.003, 0.005]
    """
    n = feed.count if count is None else count
    xs = spawn_x(chute, feed.spacing_m, feed.spawn_y_m)
    if n == 0 or n >= xs.size:
        return xs
    if feed.equal_throughput:
        return _spread(chute.lanes(feed.spawn_y_m), n, feed.spacing_m)
    first = (xs.size - n) // 2
    return xs[first : first + n]


def _spread(lanes: list[tuple[float, float]], count: int, spacing_m: float) -> NDArray[np.float64]:
    """``count`` centres over the lanes, each lane's share by its width (at most what it
    holds at ``spacing_m``), evenly spaced within it."""
    widths = np.array([hi - lo for lo, hi in lanes])
    room = np.floor(widths / spacing_m + 1e-9).astype(int)
    share = np.minimum(np.floor(count * widths / widths.sum()).astype(int), room)
    for k in np.argsort(-(count * widths / widths.sum() - share)):  # the rest, largest first
        if share.sum() == count:
            break
        if share[k] < room[k]:
            share[k] += 1
    out = [
        lo + (hi - lo) / n * (np.arange(n) + 0.5)
        for (lo, hi), n in zip(lanes, share, strict=True)
        if n
    ]
    return np.concatenate(out) if out else np.zeros(0)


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


def resolved_rate_grains_s(feed: FeedConfig, mixture: Mixture) -> float:
    """A continuous feed's rate in grains per second (``feed.rate_t_h`` turned into
    grains through the mean grain mass).

    >>> from sandbox.config import ExperimentConfig, FeedConfig
    >>> c = ExperimentConfig(feed=FeedConfig(kind="continuous", rate_t_h=0.0036))
    >>> round(resolved_rate_grains_s(c.feed, c.mixture))  # 1 g/s of 0.785 mg disks
    1273
    """
    if feed.rate_grains_s > 0:
        return feed.rate_grains_s
    return feed.rate_t_h * 1000.0 / 3600.0 / mixture.mass_mean_kg


def feed_rate_grains_s(
    feed: FeedConfig, mixture: Mixture, chute: Chute, count: int | None = None,
    share: float = 1.0,
) -> float:  # fmt: skip
    """The rate grains are fed onto ``chute`` (grains per second): a continuous feed's
    rate (times the chute's ``share`` of it, :func:`width_shares`), or a batch line's
    grains every ``delay_s``.

    >>> from sandbox.config import ExperimentConfig
    >>> c = ExperimentConfig()
    >>> [round(feed_rate_grains_s(c.feed, c.mixture, ch, c.line_count)) for ch in c.chutes]
    [3750, 3750, 3750, 3750]
    """
    if feed.kind == "continuous":
        return resolved_rate_grains_s(feed, mixture) * share
    return line_x(chute, feed, count).size / feed.delay_s


def resolved_duration_s(feed: FeedConfig, physics: PhysicsConfig) -> float:
    """How long a continuous feed runs (``feed.duration_s``, 0 meaning until
    ``physics.t_max_s``)."""
    return feed.duration_s or physics.t_max_s


def clear_time_s(feed: FeedConfig, mixture: Mixture, physics: PhysicsConfig) -> float:
    """Time for a grain released at the slowest inlet speed to move 1.05 times its length
    down the chute (a diameter for disks), clearing its place on the feed line:
    v t + g t^2 / 2 = 1.05 d."""
    v, g = feed.v_mean_m_s, physics.g_along_m_s2
    d = 1.05 * max(along_m(t) for t in mixture.types)
    if g == 0:
        return d / v if v > 0 else math.inf
    return 2.0 * d / (v + math.sqrt(v * v + 2.0 * g * d))


def transit_s(feed: FeedConfig, physics: PhysicsConfig, chute: Chute) -> float:
    """About how long a grain of the feed takes down ``chute``: free fall from the mean
    inlet speed over its length (inf when nothing moves it)."""
    v0, g = feed.v_mean_m_s, physics.g_along_m_s2
    v1 = math.sqrt(max(0.0, v0 * v0 + 2.0 * g * chute.length_m))
    return 2.0 * chute.length_m / (v0 + v1) if v0 + v1 > 0 else math.inf


def max_speed_m_s(feed: FeedConfig, physics: PhysicsConfig, chute: Chute) -> float:
    """The nominal top speed on the chute: the fastest inlet speed plus free fall
    over the chute's length. Collisions can push a few grains past it (oblique
    impacts pass transverse speed on: 4.7 m/s against 4.1 m/s seen at the bent
    chute's exit), so the step bound keeps a factor 2 margin."""
    u_max = feed.u_fluctuation_m_s * (1.0 if feed.u_distribution == "uniform" else 6.0)
    v_in = feed.v_mean_m_s + feed.v_fluctuation_m_s
    v_out = math.sqrt(v_in**2 + 2.0 * physics.g_along_m_s2 * chute.length_m)
    return math.hypot(u_max, v_out)


def check_feed(
    feed: FeedConfig, mixture: Mixture, physics: PhysicsConfig, chute: Chute, share: float = 1.0
) -> None:
    """Refuse a feed that cannot work on ``chute``: grains overlapping each other or a
    wall, a line that does not fit, a lane or a gap narrower than a grain, a continuous
    feed faster than its line takes (at the chute's ``share`` of the rate,
    :func:`width_shares`), batches landing on the previous one, or a step long enough
    to tunnel (a fixed step; an adaptive one keeps to the bound as the run goes). Each
    check raises a :class:`ConfigError` naming its key."""
    where = f"chutes.{chute.name}"
    across = max(across_m(t) for t in mixture.types)
    along = max(along_m(t) for t in mixture.types)
    _check_spacing(feed, mixture, across)
    _check_depth(feed, chute, along, where)
    _check_inlet(feed, chute, across, where)
    xs = spawn_x(chute, feed.spacing_m, feed.spawn_y_m)
    _check_line_fits(feed, chute, xs, where)
    _check_wall_clearance(feed, chute, xs, across, along, where)
    _check_lanes(feed, chute, mixture, across, where)
    if feed.kind == "continuous":
        _check_rate(feed, mixture, physics, xs.size, where, share)
    elif feed.batches > 1:
        _check_delay(feed, physics, along)
    _check_total(feed, mixture, physics, xs.size, where)
    _check_step(feed, mixture, physics, chute, where)


def _check_spacing(feed: FeedConfig, mixture: Mixture, across: float) -> None:
    """Grains of one line must not overlap."""
    what = (
        "the grain diameter" if not mixture.rice else "the widest a released rice grain is across"
    )
    if len(mixture.types) > 1:
        what = "the widest grain of any type across"
    if feed.spacing_m < across:
        raise bad(
            "feed.spacing_m",
            feed.spacing_m,
            f">= {what} ({across:.4g} m, largest size) so that grains do not overlap",
        )


def _check_depth(feed: FeedConfig, chute: Chute, along: float, where: str) -> None:
    """The line lies on the chute, at least half a grain below its top."""
    if not 0.5 * along <= feed.spawn_y_m < chute.length_m:
        raise bad(
            "feed.spawn_y_m",
            feed.spawn_y_m,
            f"between half a grain ({0.5 * along:.4g} m) and {where}.length_m ({chute.length_m})",
        )


MAX_LINE_GRAINS = 100_000
"""The most grains one feed line may hold (a 0.3 m chute at 2 mm holds 150)."""


def _check_inlet(feed: FeedConfig, chute: Chute, across: float, where: str) -> None:
    """The inlet takes a grain, named by the chute's own width key (a width given in
    millimetres is caught here, not as a spacing), and the line stays a line."""
    inlet = chute.inlet_width_m
    if inlet < across and not chute.ridges():
        key = "top_width_m" if hasattr(chute, "top_width_m") else "width_m"
        raise bad(
            f"{where}.{key}",
            getattr(chute, key, inlet),
            f"wider than a grain ({across:.4g} m) at the feed line: widths are in metres",
        )
    if inlet / feed.spacing_m > MAX_LINE_GRAINS:
        raise bad(
            "feed.spacing_m",
            feed.spacing_m,
            f"at least {inlet / MAX_LINE_GRAINS:.3g} m on {where} ({inlet:g} m wide): at most "
            f"{MAX_LINE_GRAINS} grains on a feed line",
        )


def _check_line_fits(feed: FeedConfig, chute: Chute, xs: NDArray[np.float64], where: str) -> None:
    """At least one grain, and ``feed.count`` grains, fit on the line."""
    if feed.count > xs.size:
        raise bad(
            "feed.count",
            feed.count,
            f"at most {xs.size}: more grains than fit on the feed line of {where} "
            f"({chute.inlet_width_m:g} m wide at feed.spacing_m = {feed.spacing_m:g} m), "
            "or 0 for a full line",
        )
    if xs.size == 0:
        raise bad(
            "feed.spacing_m",
            feed.spacing_m,
            f"at most the inlet width of {where} ({chute.inlet_width_m:g} m)",
        )


def _check_wall_clearance(
    feed: FeedConfig,
    chute: Chute,
    xs: NDArray[np.float64],
    across: float,
    along: float,
    where: str,
) -> None:
    """Walls may slope: every grain of the line must clear both walls near it."""
    ys = np.clip(feed.spawn_y_m + 0.5 * along * np.array([-1.0, 0.0, 1.0]), 0, None)
    gap_left = xs.min() - np.max(chute.left_x(ys))
    gap_right = np.min(chute.right_x(ys)) - xs.max()
    if min(gap_left, gap_right) < 0.5 * across:
        raise bad(
            "feed.spacing_m",
            feed.spacing_m,
            f"a spacing whose feed line keeps every grain clear of the walls of {where}",
        )


def _check_lanes(
    feed: FeedConfig, chute: Chute, mixture: Mixture, across: float, where: str
) -> None:
    """Every lane at the feed line takes a grain, and the narrowest gap lets one pass."""
    for lo, hi in chute.lanes(feed.spawn_y_m):
        if hi - lo < across:
            raise bad(
                f"{where}",
                chute.name,
                f"a lane of {hi - lo:g} m at the feed line is narrower than a grain "
                f"({across:.4g} m)",
            )
    gap = max(pass_m(t) for t in mixture.types)
    if chute.min_width_m() < gap:
        raise bad(
            f"{where}",
            chute.name,
            f"a chute whose narrowest gap ({chute.min_width_m():g} m) lets a grain "
            f"({gap:.4g} m) reach the exit",
        )


def _check_rate(
    feed: FeedConfig, mixture: Mixture, physics: PhysicsConfig, places: int, where: str,
    share: float = 1.0,
) -> None:  # fmt: skip
    """Each place on the line takes a grain at most once per clear time."""
    clear = clear_time_s(feed, mixture, physics)
    capacity = places / clear
    rate = resolved_rate_grains_s(feed, mixture) * share
    if rate > capacity:
        key, value = (
            ("feed.rate_grains_s", feed.rate_grains_s)
            if feed.rate_grains_s
            else ("feed.rate_t_h", feed.rate_t_h)
        )
        raise bad(
            key,
            value,
            f"at most what the feed line of {where} can take: {capacity:.4g} grains/s "
            f"({places} places, each free again {clear:.3g} s after a "
            f"grain enters at feed.v_mean_m_s = {feed.v_mean_m_s}); this is {rate:.4g} "
            "grains/s. A faster inlet speed or a wider chute takes more",
        )


MAX_GRAINS = 10_000_000
"""The most grains one chute's feed may release (a default chute takes 2400)."""


def _check_total(
    feed: FeedConfig, mixture: Mixture, physics: PhysicsConfig, places: int, where: str
) -> None:
    """The grains a feed releases stay countable (a continuous feed of 1e8 grains/s for
    an hour overflowed the world's 32-bit counts)."""
    if feed.kind == "continuous":
        total = resolved_rate_grains_s(feed, mixture) * resolved_duration_s(feed, physics)
        key, value = (
            ("feed.rate_grains_s", feed.rate_grains_s)
            if feed.rate_grains_s
            else ("feed.rate_t_h", feed.rate_t_h)
        )
    else:
        count = feed.count or places
        total, key, value = float(feed.batches * count), "feed.batches", feed.batches
    if total > MAX_GRAINS:
        raise bad(
            key,
            value,
            f"a feed of at most {MAX_GRAINS:.0e} grains on {where}; this one releases {total:.3g}",
        )


def _check_delay(feed: FeedConfig, physics: PhysicsConfig, along: float) -> None:
    """Thesis ch. 3: a batch enters when the previous one has moved on; all downward
    speeds are >= v_mean, so the slowest grain has moved this far."""
    g = physics.g_along_m_s2
    moved = feed.v_mean_m_s * feed.delay_s + 0.5 * g * feed.delay_s**2
    if moved >= 1.05 * along:
        return
    if g > 0:
        need = math.sqrt(2.1 * along / g)
        words = f"at least {need:.3g} s with feed.v_mean_m_s = 0"
        if physics.incline_deg < 5:  # the likely mistake: an angle in radians
            raise bad(
                "physics.incline_deg",
                physics.incline_deg,
                "an angle in degrees from the horizontal (was it given in radians?): so flat "
                f"a chute needs feed.delay_s >= {need:.3g} s for a batch to clear the next",
            )
    else:  # no gravity along the chute: only the inlet speed moves a batch on
        words = (
            "feed.v_mean_m_s x feed.delay_s at least 1.05 grain lengths, as there is "
            "no gravity along the chute (physics.gravity_m_s2 = 0)"
        )
    raise bad("feed.delay_s", feed.delay_s, f"long enough for a batch to clear the next: {words}")


def _check_step(
    feed: FeedConfig, mixture: Mixture, physics: PhysicsConfig, chute: Chute, where: str
) -> None:
    """A zero-thickness wall is tunnelled when a step moves a grain more than half its
    thinnest extent; keep a factor 2 margin."""
    if physics.adaptive:
        return
    v = max_speed_m_s(feed, physics, chute)
    half_thin = 0.5 * mixture.thin_m
    dt_max = 0.5 * half_thin / v
    if physics.dt_s > dt_max:
        raise bad(
            "physics.dt_s",
            physics.dt_s,
            f"at most {dt_max:.3g} s: grains reach {v:.3g} m/s on {where} and must "
            f"move less than half of half their thinnest extent ({0.5 * half_thin:g} m) "
            "per step",
        )
