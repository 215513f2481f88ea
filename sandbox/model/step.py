"""The adaptive time step: chosen as the run goes from what the grains do
(``docs/theory.md`` §3.5).

At reads of the bodies a *target* step is set, the smallest of

- the *tunnelling bound*: the fastest grain moves at most half of half the thinnest
  grain extent in one step (a wall has no thickness; the factor 2 is the margin for
  collisions that pass speed on, as for a fixed step);
- the *overlap bound*: a contact that forms overlaps by about ``w dt`` in its first
  step, ``w`` its normal approach speed, so ``w dt <= f d`` for every pair of grains,
  every grain and wall, and every new grain of the feed, that will meet within the
  horizon, at their present speeds; a pair's approach adds the kick of a wall either
  grain strikes within the horizon, along their line of centres;

clamped to ``[dt_min_s, dt_max_s]``. The step taken moves towards the target by at
most 2% per step up and 5% down (:data:`RAMP`, :data:`RAMP_DOWN`), and the horizon
(:data:`HORIZON_STEPS`) is the time the fall needs, counted in steps of the size the run
would take without any approach. The
target is a function of the read state (positions and velocities, through maxima that
do not depend on the order of the bodies) and the step of the step before, so the same
configuration and seed give the same step sequence.

"Meet within the horizon": the gap between the two outlines (centre distance less the
two reaches, a disk round each grain) closes within the horizon at the present closing
speed, with a slack of a tenth of the thinnest extent. Pairs of grains are looked at
when closer than their reaches plus :data:`PAIR_RADIUS` thinnest extents (binned on a
grid, :func:`sandbox.model.pairs.close_pairs`); walls and ridges for every grain.
The schedules that take these steps are :mod:`sandbox.model.schedule`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ..config import ExperimentConfig, FeedConfig
from ..geometry import Chute
from .pairs import close_pairs

TUNNEL_FRACTION = 0.25
"""The fastest grain moves at most this fraction of the thinnest extent per step
(half of half: the fixed step's bound)."""
READ_FRACTION = 0.5
"""Between two reads no grain moves more than this fraction of the thinnest extent at
its speed at the read, over the steps to be taken (:func:`steps_within`)."""
MAX_READ_STEPS = 64
"""The most steps between two reads (slow grains would allow more)."""
RAMP = 1.02
"""The step grows by at most 2% from one step to the next. (Sharp changes used to pump
energy into the contacts through Chipmunk's warm start, which the restitution handler
now makes exact, ``sandbox.model.world._exact_warm_start``: on the bent chute a fixed
step alternating 10 and 20 us had gained 11.7 J/kg. With exact warm starts, instant
falls and a horizon of 8 steps took 26% fewer steps there but only 6% less wall time,
and overlapped 0.0100 d; the ramp is kept.)"""
RAMP_DOWN = 1.05
"""The step falls by at most 5% from one step to the next: a ramp down by any factor
then takes at most ``RAMP_DOWN / (RAMP_DOWN - 1) = 21`` steps of time, so that an
approach first seen a few millimetres away is met with the step it needs; falls are
rare, and each costs little (see :data:`RAMP`). With a horizon in present steps (see
:data:`HORIZON_STEPS`), falls of 10% left one bent-chute run in five at an energy
gain of 1.2e-4 relative, and 5% at 7e-5; with the horizon as it is, 1e-14."""
HORIZON_STEPS = 64
"""The horizon, in steps of the size the run would take without any approach (the
tunnelling bound or ``dt_max``): a fall from that size takes at most 21 such steps of
time and the rise back about 51, so an approach seen within it is not met on the way
up."""
APPROACH_EVERY = 4
"""The approach speeds of the contacts that will form are found at every 4th read (and
at each release); the reads between keep them (the pair search costs most of a
pymunk step)."""
PAIR_RADIUS = 4.0
"""Pairs of grains are looked at up to their reaches plus 4 thinnest extents apart."""
SLACK_FRACTION = 0.1
"""A pair counts as meeting when its gap closes within the horizon, give or take this
fraction of the thinnest extent."""


def ramp(dt: float, target: float) -> float:
    """The step after ``dt``: moved towards ``target`` by at most :data:`RAMP` up and
    :data:`RAMP_DOWN` down."""
    return min(max(target, dt / RAMP_DOWN), dt * RAMP)


def steps_within(dt: float, target: float, budget: float) -> int:
    """How many of the steps taken after ``dt`` on the way to ``target`` (:func:`ramp`)
    fit in ``budget`` seconds, to a relative 1e-12 for rounding: at least 1, at most
    :data:`MAX_READ_STEPS`. Counting the steps to be taken, not steps of the present
    size: at the tunnelling bound of a grain that sped up since the last read, the
    present step is longer than the next ones, and its count (2 v_before / v_now)
    floored to one read a step."""
    n, total, h = 0, 0.0, dt
    limit = budget * (1.0 + 1e-12)
    while n < MAX_READ_STEPS:
        h = ramp(h, target)
        total += h
        if total > limit:
            break
        n += 1
    return max(1, n)


@dataclass(frozen=True)
class Choice:
    """The target step, the steps until the next read, which bound set the target, and
    the approach speed the overlap bound used."""

    target: float
    read_every: int
    bound: str  # "tunnel", "overlap", "dt_max" or "dt_min"
    approach: float  # m/s


@dataclass(frozen=True)
class StepRule:
    """The adaptive step of one chute (see the module docstring)."""

    dt_min: float
    dt_max: float
    overlap: float  # f
    thin: float  # the thinnest grain extent d (m)
    reach: float  # the largest grain half extent (m): the outline is a disk of it
    spins: bool  # rice: a turning grain's ends approach faster than its centre
    segments: NDArray[np.float64]  # (k, 4): x0, y0, x1, y1 of every wall and ridge piece
    inlet_m_s: float  # how fast a new grain of the feed may approach a neighbour
    rebound: float  # 1 + the largest grain-wall restitution
    tips: NDArray[np.float64]  # (k, 2): the top end of every ridge

    def choose(
        self,
        state: NDArray[np.float64],
        dt: float,
        approach: float | None = None,
        release_in: float = math.inf,
    ) -> Choice:
        """The target after a read of ``state`` (n, 6: x, y, vx, vy, angle, omega)
        with the present step ``dt``; ``approach``: the approach speed found at an
        earlier read (None: find it now); ``release_in``: how far (s) the nearest
        release of grains is, ahead or behind (0: a feed is entering)."""
        speed = np.hypot(state[:, 2], state[:, 3])
        v_max = float(speed.max()) if len(speed) else 0.0
        if self.spins and len(state):
            v_max += float(np.abs(state[:, 5]).max()) * self.reach
        budget = READ_FRACTION * self.thin / v_max if v_max > 0 else math.inf
        tunnel = TUNNEL_FRACTION * self.thin / v_max if v_max > 0 else math.inf
        # the horizon runs in steps of the size the run would rise to without any
        # approach (not of the present one, which an approach has made small: its
        # horizon would shrink until the approach fell out of it and the step rose)
        free = min(self.dt_max, tunnel)
        # the time to the next read: within the budget, and at most MAX_READ_STEPS
        # steps, none longer than the present step or the longest target
        between = min(budget, MAX_READ_STEPS * max(dt, free, self.dt_min))
        horizon = self.horizon(free, between)
        if approach is None:
            wall, kick = self.wall_approach(state, horizon)
            approach = max(self.pair_approach(state, horizon, kick), wall)
        if release_in <= horizon:
            approach = max(approach, self.inlet_m_s)
        bounds = {"dt_max": self.dt_max, "tunnel": tunnel, "overlap": self.overlap_bound(approach)}
        bound = min(bounds, key=lambda k: bounds[k])
        target = bounds[bound]
        if target < self.dt_min:
            target, bound = self.dt_min, "dt_min"
        return Choice(target, steps_within(dt, target, budget), bound, approach)

    def overlap_bound(self, approach: float) -> float:
        """The longest step that lets a contact forming at normal speed ``approach``
        overlap at most ``f d`` before it is resolved: ``f d / approach``."""
        return self.overlap * self.thin / approach if approach > 0 else math.inf

    def contact_step(self, approach: float) -> float:
        """The step a contact forming at ``approach`` gets from this rule, away from any
        other bound: the overlap bound within ``[dt_min, dt_max]``."""
        return max(self.dt_min, min(self.dt_max, self.overlap_bound(approach)))

    def horizon(self, dt: float, between: float) -> float:
        """How far ahead (s) the overlap bound looks for steps ``dt`` with at most
        ``between`` seconds from one read to the next: the ramp's time and the reads
        until the approach speeds are found again."""
        return HORIZON_STEPS * dt + APPROACH_EVERY * between

    def _spin(self, state: NDArray[np.float64], i: NDArray[np.intp]) -> NDArray[np.float64]:
        return np.abs(state[i, 5]) * self.reach if self.spins else np.zeros(len(i))

    def pair_approach(
        self, state: NDArray[np.float64], horizon: float, kick: NDArray[np.float64]
    ) -> float:
        """The fastest normal approach of two grains that meet within ``horizon``.

        ``kick`` (n, 2): the velocity each grain may gain from the wall it strikes
        within the horizon (:meth:`wall_approach`). A pair's approach counts each kick's part
        along their line of centres that drives them together: a grain slowed by a
        wall is caught by its follower faster than either speed showed at the read
        (on the bent chute, 1.87 m/s against the 1.62 m/s a search had found, and an
        overlap of 0.0105 d at f = 0.01)."""
        if len(state) < 2:
            return 0.0
        pos = state[:, :2]
        a, b = close_pairs(pos, 2.0 * self.reach + PAIR_RADIUS * self.thin)
        if not len(a):
            return 0.0
        r = pos[b] - pos[a]
        dist = np.hypot(r[:, 0], r[:, 1])
        dv = state[b, 2:4] - state[a, 2:4]
        w = -(r[:, 0] * dv[:, 0] + r[:, 1] * dv[:, 1]) / np.maximum(dist, 1e-300)
        w = w + self._spin(state, a) + self._spin(state, b)
        ux, uy = r[:, 0] / np.maximum(dist, 1e-300), r[:, 1] / np.maximum(dist, 1e-300)
        w = w + np.maximum(0.0, kick[a, 0] * ux + kick[a, 1] * uy)  # a pushed towards b
        w = w + np.maximum(0.0, -(kick[b, 0] * ux + kick[b, 1] * uy))  # b towards a
        gap = dist - 2.0 * self.reach
        return _fastest_meeting(w, gap, horizon, self.thin)

    def wall_approach(
        self, state: NDArray[np.float64], horizon: float
    ) -> tuple[float, NDArray[np.float64]]:
        """The fastest normal approach of a grain to a wall or ridge piece it meets
        within ``horizon``, times ``rebound``: a grain that strikes a wall at
        ``w`` leaves at up to ``e w`` and may meet its neighbours at ``(1 + e) w``;
        and each grain's *kick* (n, 2), the velocity ``(1 + e) w`` away from the
        fastest piece or tip it meets within the horizon (zero for the others).

        A piece is met where the grain's path at its normal speed to the piece's line
        reaches that line within the piece (a grain sliding along a wall towards a
        bend meets the next piece, which its distance to the corner would not show);
        a ridge's tip is met along the line from it.

        Only the (grain, piece) pairs whose gap the grain's whole speed could close
        within the horizon are looked at further: a normal speed is at most the
        speed, so the others cannot meet (the figure is the same as over all pairs)."""
        if not len(state) or not len(self.segments):
            return 0.0, np.zeros((len(state), 2))
        spin = float(np.abs(state[:, 5]).max()) * self.reach if self.spins else 0.0
        reach_out = (np.hypot(state[:, 2], state[:, 3]) + spin) * horizon * (1.0 + 1e-9)
        reach_out += SLACK_FRACTION * self.thin
        seg = self.segments
        ab_x, ab_y = seg[:, 2] - seg[:, 0], seg[:, 3] - seg[:, 1]
        length = np.maximum(np.hypot(ab_x, ab_y), 1e-300)
        tx, ty = ab_x / length, ab_y / length
        nx, ny = -ty, tx
        dx = state[:, 0, None] - seg[None, :, 0]
        dy = state[:, 1, None] - seg[None, :, 1]
        side = dx * nx + dy * ny  # (grains, pieces)
        gap_all = np.abs(side) - self.reach
        i, j = np.nonzero(gap_all <= reach_out[:, None])
        vx, vy = state[i, 2], state[i, 3]
        s, gap = side[i, j], gap_all[i, j]
        towards = -np.sign(s) * (vx * nx[j] + vy * ny[j])  # normal speed towards the line
        when = np.clip(gap, 0.0, None) / np.maximum(towards, 1e-300)
        along = (dx[i, j] * tx[j] + dy[i, j] * ty[j]) + (vx * tx[j] + vy * ty[j]) * when
        within = (along >= -self.reach) & (along <= length[j] + self.reach)
        w_line = np.where(within, towards, 0.0)
        # the ridges' tips: along the line from the tip to the centre (the walls' ends
        # are the chute's top and exit, which no grain meets)
        p, v = state[:, None, :2], state[:, None, 2:4]
        r = p - self.tips[None, :, :]
        dist = np.maximum(np.hypot(r[..., 0], r[..., 1]), 1e-300)
        w_tip = -(r * v).sum(-1) / dist
        w = np.concatenate([w_line, w_tip.ravel()])
        gaps = np.concatenate([gap, (dist - self.reach).ravel()])
        if self.spins:
            w = w + spin
        # which grain each candidate is, and the direction it is pushed off in
        grain = np.concatenate([i, np.repeat(np.arange(len(state)), len(self.tips))])
        sign = np.sign(s)
        out = np.concatenate(
            [
                np.column_stack([sign * nx[j], sign * ny[j]]),
                (r / dist[..., None]).reshape(-1, 2),
            ]
        )
        meet = _meeting(w, gaps, horizon, self.thin)
        kick = np.zeros((len(state), 2))
        if not meet.any():
            return 0.0, kick
        # each grain's fastest meeting: the last of its run, sorted by grain then speed
        g, k, o = grain[meet], self.rebound * w[meet], out[meet]
        order = np.lexsort((k, g))
        g, k, o = g[order], k[order], o[order]
        last = np.append(g[1:] != g[:-1], True)
        kick[g[last]] = k[last, None] * o[last]
        return float(k.max()), kick


def _meeting(
    w: NDArray[np.float64], gap: NDArray[np.float64], horizon: float, thin: float
) -> NDArray[np.bool_]:
    """Which pairs, approaching at ``w`` across ``gap``, meet within ``horizon`` (with
    the slack)."""
    return (w > 0) & (gap <= w * horizon + SLACK_FRACTION * thin)


def _fastest_meeting(
    w: NDArray[np.float64], gap: NDArray[np.float64], horizon: float, thin: float
) -> float:
    """The largest approach speed ``w`` among pairs whose ``gap`` closes within
    ``horizon`` (with the slack)."""
    meet = _meeting(w, gap, horizon, thin)
    return float(w[meet].max()) if meet.any() else 0.0


def step_rule(config: ExperimentConfig, chute: Chute) -> StepRule | None:
    """The adaptive step of ``config`` on ``chute``; None for a fixed step."""
    ph, mix, fd = config.physics, config.mixture, config.feed
    if not ph.adaptive:
        return None
    pieces = [np.column_stack([line[:-1], line[1:]]) for line in (*chute.walls(), *chute.ridges())]
    return StepRule(
        dt_min=ph.dt_min_s,
        dt_max=ph.dt_max_s,
        overlap=ph.overlap_fraction,
        thin=mix.thin_m,
        reach=mix.reach_m,
        spins=mix.rice,
        segments=np.concatenate(pieces) if pieces else np.zeros((0, 4)),
        inlet_m_s=_inlet_approach(fd),
        tips=np.array([r[0] for r in chute.ridges()]).reshape(-1, 2),
        rebound=1.0 + max(mix.restitution(name, "wall") for name in mix.names),
    )


def _inlet_approach(feed: FeedConfig) -> float:
    """The fastest a new grain may approach a neighbour that entered with it or before
    it: the full spread of the inlet speeds, across (6 standard deviations of a normal
    draw) and down."""
    a = feed.u_fluctuation_m_s
    across = 6.0 * a if feed.u_distribution == "normal" else 2.0 * a
    return math.hypot(across, feed.v_fluctuation_m_s)
