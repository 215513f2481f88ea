"""The hard-disk gas: frictionless inelastic disks of one diameter in the chute plane,
between its walls, collision by collision (docs/theory.md §9.9).

Within a step every disk flies on a straight line in the frame that falls with the
chute's acceleration ``g_along`` (in the lab, ``y`` gains ``g t^2 / 2``), from its
last collision. The next collision of the whole gas, a pair's touch or a disk's
strike on a wall, is taken from a queue ordered by time; after it the struck disks'
contacts with their neighbours and with the walls are found again from their new
lines. So a collision that an earlier one caused is done within the step too, and the
gas does not depend on how a time is cut into steps (to round-off, within the
neighbour window of :func:`disk_step`).

- **Disks**: two disks touch when their centres are ``d`` apart and approaching, the
  first root of ``|r + w s| = d`` along their lines; the relative velocity's part along
  the line of centres ``n`` is reversed and scaled by ``e``, ``(u, v)_i -= (1 + e)/2
  (w . n) n`` and the opposite for ``j``: momentum kept, energy never raised.
- **Walls** ``x = left(y)`` and ``x = right(y)`` (for disks, the lines their centres
  may not cross): a disk's line crosses one at the root of ``x(t) = wall(y(t))``
  (Brent's method, to 1e-15 s), where a disk moving into it is sent back by the 2-D
  law ``(u, v) -= (1 + e_w) (u - s v) / (1 + s^2) (1, -s)``, ``s = dx/dy`` of the wall
  there, with ``v`` the lab's down-chute speed.

Validation: ``tests/continuum/kinetic/test_particles.py`` (closed forms, an independent
brute-force event-driven gas, the same gas in one step and in many).
"""

from __future__ import annotations

import heapq
import math
from collections.abc import Callable

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import brentq

Array = NDArray[np.float64]
Wall = Callable[[Array], Array]
"""Depth ``y`` (m down the chute) -> the wall's ``x`` (m)."""

__all__ = ["Wall", "disk_step", "wall_kick", "wall_slope", "window_pairs"]


def window_pairs(xs: Array, reach: float) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
    """Every pair ``a < b`` of the ascending ``xs`` with ``xs[b] <= xs[a] + reach``: their
    indices, by ``a`` then ``b``.

    Parameters
    ----------
    xs : numpy.ndarray
        Positions, ascending.
    reach : float
        The greatest distance of a pair.

    Returns
    -------
    tuple of numpy.ndarray
        The indices ``a`` and ``b`` of each pair.
    """
    n = xs.size
    ahead = np.searchsorted(xs, xs + reach, side="right") - np.arange(n) - 1
    total = int(ahead.sum())
    if total == 0:
        return np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64)
    first = np.repeat(np.arange(n), ahead)
    start = np.repeat(np.cumsum(ahead) - ahead, ahead)
    return first, first + 1 + (np.arange(total) - start)


def wall_slope(wall: Wall, y: Array) -> Array:
    """``dx/dy`` of a wall at depths ``y``, by a central difference 10 um each side.

    Parameters
    ----------
    wall : Wall
        A wall's across position as a function of depth.
    y : numpy.ndarray
        The depths.

    Returns
    -------
    numpy.ndarray
        The slope at each depth.
    """
    h = 1e-5
    return (np.asarray(wall(y + h), dtype=float) - np.asarray(wall(y - h), dtype=float)) / (2 * h)


def disk_step(
    x: Array, y: Array, u: Array, v: Array, dt: float, d: float, e: float,
    walls: tuple[Wall, Wall] | None = None, e_w: float = 1.0, g_along: float = 0.0,
    max_events: int | None = None,
) -> None:  # fmt: skip
    """The gas of disks of diameter ``d`` at ``(x, y)`` moving at ``(u, v)`` over ``dt``
    (in place), every collision in the order it happens: pairs by the restitution ``e``,
    and, if ``walls = (left, right)`` is given, the walls by ``e_w``; ``y`` accelerated
    by ``g_along`` (module docstring). Pairs that overlap at the step's start and
    approach are struck at once. The neighbours searched are the pairs within ``d + 2
    sqrt 2 dt (max|(u, v)| + |g_along| dt)`` in ``x`` at the start (no collision raises
    a pair's energy, so a disk struck once is at most ``sqrt 2`` times as fast as the
    fastest); a pair beyond it, or one past ``max_events`` collisions in the step (by
    default 100 a disk: a guard against inelastic collapse, an infinity of ever closer
    collisions), is found at the next step, overlapping and approaching.

    Parameters
    ----------
    x, y : numpy.ndarray
        The disks' positions across and along the chute, changed in place.
    u, v : numpy.ndarray
        Their velocities, changed in place.
    dt : float
        The step.
    d : float
        The disks' diameter.
    e : float
        The restitution between disks.
    walls : tuple of (Wall, Wall) or None
        The left and right walls as functions of depth; None for none.
    e_w : float
        The walls' restitution.
    g_along : float
        The acceleration along the chute.
    max_events : int or None
        The most collisions in the step; None for 100 a disk.
    """
    gas = _Gas(x, y, u, v, dt, d, walls, float(g_along))
    gas.predict_pairs(np.arange(gas.i.size))
    gas.predict_walls(np.arange(x.size))
    k = 0.5 * (1.0 + e)
    budget = 100 * x.size if max_events is None else max_events
    while gas.events and budget > 0:
        tc, kind, which, sa, sb = heapq.heappop(gas.events)
        struck = gas.wall(tc, which, sa, e_w) if kind == 1 else gas.pair(tc, which, sa, sb, k)
        if struck:
            budget -= 1
            near = [gas.by_disk[gas.bounds[m] : gas.bounds[m + 1]] for m in struck]
            gas.predict_pairs(np.unique(np.concatenate(near)))
            gas.predict_walls(np.array(struck))
    x[:] = gas.x0 + u * dt
    y[:] = gas.y0 + v * dt + 0.5 * gas.g * dt * dt
    v += gas.g * dt


class _Gas:
    """The state of :func:`disk_step` within its step: each disk's line in the falling
    frame, ``x = x0 + u t``, ``y = y0 + v t``, kept as its place at ``t = 0``, its speed
    (``u``, ``v``: the caller's arrays, changed in place) and the time of its last
    collision; the neighbour pairs ``(i, j)``, and the queue of predicted collisions
    ``(time, kind, which, stamp, stamp)`` (kind 0 a pair, 1 a wall)."""

    def __init__(
        self, x: Array, y: Array, u: Array, v: Array, dt: float, d: float,
        walls: tuple[Wall, Wall] | None, g: float,
    ) -> None:  # fmt: skip
        n = x.size
        self.u, self.v, self.dt, self.d, self.walls, self.g = u, v, dt, d, walls, g
        top = float(np.sqrt(u * u + v * v).max()) if n else 0.0
        reach = d + 2.0 * math.sqrt(2.0) * dt * (top + abs(g) * dt)
        order = np.argsort(x, kind="stable")
        first, second = window_pairs(x[order], reach)
        self.i, self.j = order[first], order[second]
        self.x0, self.y0, self.last = x.copy(), y.copy(), np.zeros(n)
        self.stamp = [0] * n  # collisions of each disk: a prediction made before is stale
        ends = np.concatenate([self.i, self.j])
        self.by_disk = np.concatenate([np.arange(self.i.size)] * 2)[np.argsort(ends, kind="stable")]
        self.bounds = np.searchsorted(np.sort(ends, kind="stable"), np.arange(n + 1)).tolist()
        self.events: list[tuple[float, int, int, int, int]] = []

    def predict_pairs(self, q: NDArray[np.int64]) -> None:
        """The next touch within the step of each of the pairs ``q``, queued."""
        a, b = self.i[q], self.j[q]
        x0, y0, u, v = self.x0, self.y0, self.u, self.v
        after = np.maximum(self.last[a], self.last[b])
        when = touch_time(x0[a] - x0[b], y0[a] - y0[b], u[a] - u[b], v[a] - v[b], self.d, after)
        for k in np.flatnonzero(when <= self.dt).tolist():
            pa, pb = int(a[k]), int(b[k])
            item = (float(when[k]), 0, int(q[k]), self.stamp[pa], self.stamp[pb])
            heapq.heappush(self.events, item)

    def predict_walls(self, ms: NDArray[np.int64]) -> None:
        """When each of the disks ``ms`` that ends the step past a wall reaches it, queued."""
        if self.walls is None or ms.size == 0:
            return
        x0, y0, u, v, g, dt = self.x0, self.y0, self.u, self.v, self.g, self.dt
        for side, (wall, sign) in enumerate(((self.walls[0], 1.0), (self.walls[1], -1.0))):
            past = sign * (x0[ms] + u[ms] * dt - wall(y0[ms] + v[ms] * dt + 0.5 * g * dt * dt))
            for m in ms[past < 0].tolist():
                tw = _wall_time(wall, sign, x0[m], y0[m], u[m], v[m], g, float(self.last[m]), dt)
                if tw is not None:
                    heapq.heappush(self.events, (tw, 1, 2 * m + side, self.stamp[m], 0))

    def _moved(self, m: int, tc: float, xm: float, ym: float) -> None:
        """Disk ``m``, struck at ``tc`` at ``(xm, ym)``, on its new line."""
        self.x0[m], self.y0[m] = xm - self.u[m] * tc, ym - self.v[m] * tc
        self.last[m] = tc
        self.stamp[m] += 1

    def wall(self, tc: float, which: int, sa: int, e_w: float) -> list[int]:
        """Disk ``which // 2`` on wall ``which % 2`` at ``tc``, by the 2-D law if it moves
        into it and the prediction is not stale: the disks struck."""
        m, side = divmod(which, 2)
        if self.stamp[m] != sa or self.walls is None:
            return []
        wall, sign = (self.walls[0], 1.0) if side == 0 else (self.walls[1], -1.0)
        u, v, g = self.u, self.v, self.g
        xm, ym = self.x0[m] + u[m] * tc, self.y0[m] + v[m] * tc
        s, normal = _across(wall, tc, self.y0[m], u[m], v[m], g)
        if sign * normal >= 0:
            return []  # moving away from it, or along it
        du = wall_kick(normal, s, e_w)
        u[m] -= du
        v[m] += s * du
        self._moved(m, tc, xm, ym)
        return [m]

    def pair(self, tc: float, q: int, sa: int, sb: int, k: float) -> list[int]:
        """Pair ``q`` at ``tc`` by the disks' law (``k = (1 + e)/2``) if it approaches
        and the prediction is not stale: the disks struck."""
        p, r = int(self.i[q]), int(self.j[q])
        if self.stamp[p] != sa or self.stamp[r] != sb:
            return []  # one of the two has collided since this was predicted
        u, v = self.u, self.v
        xp, yp = self.x0[p] + u[p] * tc, self.y0[p] + v[p] * tc
        xr, yr = self.x0[r] + u[r] * tc, self.y0[r] + v[r] * tc
        nx, ny = xp - xr, yp - yr
        size = math.hypot(nx, ny)
        if size == 0.0:
            return []
        nx, ny = nx / size, ny / size
        wn = (u[p] - u[r]) * nx + (v[p] - v[r]) * ny
        if wn >= 0:
            return []
        u[p] -= k * wn * nx
        v[p] -= k * wn * ny
        u[r] += k * wn * nx
        v[r] += k * wn * ny
        self._moved(p, tc, xp, yp)
        self._moved(r, tc, xr, yr)
        return [p, r]


def wall_kick(normal: Array | float, s: Array | float, e_w: float) -> Array | float:
    """The 2-D wall law for a wall of slope ``s = dx/dy`` (docs/theory.md §9.7): a grain
    moving into it with ``normal = u - s v`` (its speed across the wall times
    ``sqrt(1 + s^2)``) leaves with ``u - du`` and ``v + s du``, ``du`` returned here; its
    speed along the wall is kept and its speed across it reversed and scaled by
    ``e_w``.

    Parameters
    ----------
    normal : numpy.ndarray or float
        ``u - s v`` of each grain moving into the wall.
    s : numpy.ndarray or float
        The wall's slope ``dx/dy`` there.
    e_w : float
        The wall's restitution.

    Returns
    -------
    numpy.ndarray or float
        ``du``.
    """
    return (1.0 + e_w) * normal / (1.0 + s * s)


def _wall_time(
    wall: Wall, sign: float, x0: float, y0: float, u: float, v: float, g: float, lo: float,
    hi: float,
) -> float | None:  # fmt: skip
    """When the line ``(x0 + u t, y0 + v t + g t^2 / 2)`` from ``lo`` reaches ``wall``,
    given that it is past it at ``hi`` (``sign``: +1 a left wall, -1 a right one): the
    root of Brent's method. A disk on or past the wall at ``lo`` (it struck it there)
    strikes it at once if it moves into it, and else where it comes back to it (the
    fall turns it back to a wall it left), found on 16 points of the step; None if it
    does not leave it by them."""

    def inside(t: float) -> float:
        return sign * (x0 + u * t - float(wall(np.array([y0 + v * t + 0.5 * g * t * t]))[0]))

    if inside(lo) <= 0.0:
        if sign * _across(wall, lo, y0, u, v, g)[1] < 0:
            return lo
        times = np.linspace(lo, hi, 17)[1:-1]
        away = [t for t in times.tolist() if inside(t) > 0.0]
        if not away:
            return None
        lo = away[-1]
    return float(brentq(inside, lo, hi, xtol=1e-15))


def _across(wall: Wall, t: float, y0: float, u: float, v: float, g: float) -> tuple[float, float]:
    """The wall's slope ``s`` where the line ``(x0 + u t, y0 + v t + g t^2 / 2)`` is at
    ``t``, and the line's speed across the wall there times ``sqrt(1 + s^2)``, ``u - s
    v_lab`` with the lab's down-chute speed ``v_lab = v + g t``."""
    s = float(wall_slope(wall, np.array([y0 + v * t + 0.5 * g * t * t]))[0])
    return s, u - s * (v + g * t)


def touch_time(dx: Array, dy: Array, du: Array, dv: Array, d: float, after: Array | float) -> Array:
    """The first time ``>= after`` at which two disks ``d`` across, at relative place
    ``(dx, dy)`` at time 0 and relative velocity ``(du, dv)``, are ``d`` apart and
    approaching (``after`` if they overlap and approach then); ``inf`` if never."""
    rx, ry = dx + du * after, dy + dv * after
    aa = du * du + dv * dv
    bb = rx * du + ry * dv  # half the linear coefficient
    cc = rx * rx + ry * ry - d * d
    disc = bb * bb - aa * cc
    with np.errstate(divide="ignore", invalid="ignore"):
        ahead = (-bb - np.sqrt(np.maximum(disc, 0.0))) / aa
    out = np.where((bb < 0) & (disc >= 0) & (aa > 0), after + np.maximum(ahead, 0.0), np.inf)
    return np.where((cc < 0) & (bb < 0), after, out)
