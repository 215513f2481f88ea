"""What the adaptive step looks ahead at (``docs/theory.md`` §3.5): which pairs meet
within the horizon, and what the grains of a continuous disk feed that have not entered
yet can meet.

A grain that has not entered is not in the state the step is chosen from, so the step
must already suit whatever it may meet. A batch line enters at once, and within a
horizon of a release the step takes the full spread of the inlet speeds
(``StepRule.inlet_m_s``). A continuous feed is always releasing, and that worst case
held its step at ``f d / 0.22 m/s`` for the whole run; for disks (whose contacts are
along the line of centres) the feed line's places and the grains near them bound the
approach better (:class:`FeedLine`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

PAIR_RADIUS = 4.0
"""Pairs of grains are looked at up to their reaches plus 4 thinnest extents apart."""
SLACK_FRACTION = 0.1
"""A pair counts as meeting when its gap closes within the horizon, give or take this
fraction of the thinnest extent."""


def fastest_meeting(
    w: NDArray[np.float64], gap: NDArray[np.float64], horizon: float, thin: float
) -> float:
    """The largest approach speed ``w`` among pairs whose ``gap`` closes within
    ``horizon`` (with the slack)."""
    meet = (w > 0) & (gap <= w * horizon + SLACK_FRACTION * thin)
    return float(w[meet].max()) if meet.any() else 0.0


@dataclass(frozen=True)
class FeedLine:
    """How fast a disk that enters a continuous feed's line may approach what it meets.

    A new grain enters at one of the places ``xs`` of the line at depth ``y``, with a
    velocity ``c`` in the box ``u`` in ``[-u_half, u_half]``, ``v`` in ``[v_lo, v_hi]``,
    and only where no grain lies within a reach of the place's centre (its gap to every
    grain is >= 0). Its approach to a disk ``j`` along the line of centres ``n`` (from
    the place to ``j``) is ``(c - v_j) . n``, largest at a corner of the box:
    ``u_half |n_x| + (v_hi if n_y > 0 else v_lo) n_y - v_j . n``. The bound is the
    largest of

    - :meth:`near`: each place against each grain near the line now, at their present
      speeds, kept if they meet within the horizon as pairs of grains are (found with
      the pairs, at every ``APPROACH_EVERY``-th read). A grain within two reaches of a
      place occupies it, and a new grain can only follow it there (``follow``);
    - ``follow``: a grain entering at the place another left. The leader, in free
      flight, has moved down by at least ``v_lo t`` and across by at most
      ``u_half t``, so their line of centres is within ``atan(u_half / v_lo)`` of
      down the chute; the relative velocity has ``|du| <= 2 u_half`` and ``dv <= v_hi
      - v_lo``, so the approach is at most the largest of ``(v_hi - v_lo) cos a + 2
      u_half sin a`` over that cone (the whole half-plane when something may slow
      the grains, ``slows``);
    - two grains entering at neighbouring places before a search sees them: the full
      spread ``hypot(2 u_half, v_hi - v_lo)`` if their gap (the closest places'
      distance less two reaches, ``side_gap``) can close within the window (below);
    - a new grain at a place near a wall or ridge piece: the corner approaches
      ``wall_w`` over gaps ``wall_gap`` (precomputed), times ``rebound``, within the
      window.

    The last three are not in the state and hold while the feed runs (:meth:`floor`);
    their window is the time until a search sees a new grain plus the time the step
    takes to fall to what it needs (see ``StepRule.choose``)."""

    xs: NDArray[np.float64]  # the places' centres across (m)
    y: float  # the line's depth (m)
    u_half: float
    v_lo: float
    v_hi: float
    reach: float  # the largest disk radius (m)
    thin: float  # the thinnest grain extent (m)
    rebound: float  # 1 + the largest grain-wall restitution
    wall_w: NDArray[np.float64]
    wall_gap: NDArray[np.float64]
    slows: bool = False  # something may slow the grains (base friction, drag, uphill)

    @property
    def full(self) -> float:
        """The full spread of two new grains' relative velocity."""
        return math.hypot(2.0 * self.u_half, self.v_hi - self.v_lo)

    @property
    def follow(self) -> float:
        """The fastest approach of a grain entering behind one that left its place."""
        du, dv = 2.0 * self.u_half, self.v_hi - self.v_lo
        slow = self.slows or self.v_lo <= 0
        cone = 0.5 * math.pi if slow else math.atan2(self.u_half, self.v_lo)
        if math.atan2(du, dv) <= cone:  # the largest projection lies within the cone
            return math.hypot(du, dv)
        return dv * math.cos(cone) + du * math.sin(cone)

    @property
    def side_gap(self) -> float:
        """The closest two places' distance less two reaches (inf: one place)."""
        xs = np.sort(self.xs)
        return float(np.diff(xs).min()) - 2.0 * self.reach if xs.size > 1 else math.inf

    def near(self, state: NDArray[np.float64], horizon: float) -> float:
        """The fastest approach of a new grain at any place to a grain of ``state``
        (n, 6: x, y, vx, vy, angle, omega) near the line that it meets within
        ``horizon``."""
        band = 2.0 * self.reach + PAIR_RADIUS * self.thin
        rows = np.nonzero(np.abs(state[:, 1] - self.y) <= band)[0]
        if not rows.size:
            return 0.0
        s = state[rows]
        dx = s[:, 0, None] - self.xs[None, :]
        dy = np.broadcast_to((s[:, 1] - self.y)[:, None], dx.shape)
        dist = np.hypot(dx, dy)
        keep = (dist >= 2.0 * self.reach) & (np.abs(dx) <= band)
        dx, dy, dist = dx[keep], dy[keep], dist[keep]
        j = np.nonzero(keep)[0]
        nx, ny = dx / dist, dy / dist
        corner = self.u_half * np.abs(nx) + np.where(ny > 0, self.v_hi, self.v_lo) * ny
        w = corner - (s[j, 2] * nx + s[j, 3] * ny)
        return fastest_meeting(w, dist - 2.0 * self.reach, horizon, self.thin)

    def floor(self, window: float) -> float:
        """What the grains still to enter may meet before a search sees them, within
        ``window`` (s)."""
        side = (
            self.full if self.side_gap <= self.full * window + SLACK_FRACTION * self.thin else 0.0
        )
        wall = self.rebound * fastest_meeting(self.wall_w, self.wall_gap, window, self.thin)
        return max(self.follow, side, wall)


def corner_states(line: FeedLine) -> NDArray[np.float64]:
    """A state (n, 6) with a grain at every place of ``line`` at every corner of its
    velocity box (to find the places' approaches to the walls)."""
    corners = [(su * line.u_half, v) for su in (-1.0, 1.0) for v in (line.v_lo, line.v_hi)]
    out = np.zeros((line.xs.size * len(corners), 6))
    for k, (u, v) in enumerate(corners):
        rows = slice(k * line.xs.size, (k + 1) * line.xs.size)
        out[rows, 0], out[rows, 1], out[rows, 2], out[rows, 3] = line.xs, line.y, u, v
    return out
