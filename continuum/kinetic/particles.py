"""A particle (Monte Carlo) solution of the kinetic equation that carries each grain's
down-chute speed and depth.

The class model (``continuum.kinetic``) keeps one depth per batch: the frame of the
walls at the batch's mean depth. A wall of slope ``s`` in the chute plane changes the
down-chute speed ``v`` of a grain it strikes, so on a bent chute the struck grains fall
behind the batch and see other walls (docs/theory.md §9.4). Here the same equation,
``f_t + u f_x = P(t) Q_e[f, f]``, is solved with particles that each carry ``(x, y, u,
v)`` (docs/theory.md §9.7):

- **free flight** in the chute plane, ``y`` accelerated by ``g_along``;
- **walls** ``x = left(y)`` and ``x = right(y)``: a particle past one is mirrored back
  across it in ``x`` (its distance past scaled by ``e_w`` if it struck the wall), and
  if it was moving into it its velocity follows the 2-D law
  ``(u, v) -= (1 + e_w) (u - s v) / (1 + s^2) (1, -s)``, ``s = dx/dy`` of the wall at
  its depth;
- **collisions**: each grain is ``copies`` particles of weight ``1/copies``; two
  particles that cross in ``x`` within a step collide with probability ``P(t) /
  copies`` (Bird's weighting: each grain then meets each other grain it crosses
  ``P`` times on average), by the inelastic law of hard rods, ``u' = u - (1+e)(u -
  u_o)/2``. Crossings are found exactly (every pair whose order in ``x`` changed over
  the step), and the pairs drawn are done one after another, each if its two still
  approach; the two leave from the point where they met at their new speeds, so that
  a struck pair separates (left where the flight put them, past each other, it would
  approach again and could collide again: a spurious recollision).

With ``contact = "disks"`` the grains collide in the plane instead, as frictionless
inelastic disks wherever two touch, and strike the walls where they do
(``continuum.kinetic.disks``, docs/theory.md §9.9): a hard-disk gas, the many-body system the
kinetic equation averages.

Number is kept exactly, momentum by every collision to round-off, and no collision
raises the energy. Validation: ``tests/continuum/kinetic/test_particles.py``.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ..errors import bad
from ..loop import advance, output_times
from .disks import Wall, disk_step, wall_kick, wall_slope, window_pairs

Array = NDArray[np.float64]

__all__ = ["ParticleKinetic", "ParticleState", "crossings"]


@dataclass(frozen=True)
class ParticleState:
    """Every particle's position, depth and velocity; each is ``1 / copies`` grain."""

    x: Array
    y: Array
    u: Array
    v: Array
    copies: int


@dataclass
class ParticleKinetic:
    """Particles between walls ``left(y)`` and ``right(y)``; grain-grain restitution
    ``e``, grain-wall ``e_w``; ``g_along`` the acceleration down the chute; ``p_of_t``
    the collision fraction ``P(t)``; ``copies`` particles per grain; steps of ``dt``;
    ``seed`` for the collisions' random numbers (the same seed, the same result).

    ``depth_m``: if set, two crossing particles collide (with probability ``1 /
    copies``) when their depths at the crossing are within it, and ``p_of_t`` is not
    used: the collision kernel resolved in depth, of which ``P(t)`` is the batch's
    average (docs/theory.md §9.8).

    ``contact = "disks"`` (with ``depth_m`` the diameter, one particle a grain): every
    pair that touches in the chute plane within a step collides as frictionless
    inelastic disks, along the line of centres, so that the down-chute speeds change
    too: a hard-disk gas, the kinetic equation's many-body limit (docs/theory.md §9.9)."""

    left: Wall
    right: Wall
    e: float
    e_w: float
    g_along: float = 0.0
    p_of_t: Callable[[float], float] = lambda t: 1.0
    copies: int = 20
    dt: float = 2.5e-4
    seed: int = 0
    depth_m: float | None = None
    contact: str = "rods"

    def __post_init__(self) -> None:
        for name in ("e", "e_w"):
            value = getattr(self, name)
            if not (math.isfinite(value) and 0.0 <= value <= 1.0):
                raise bad(name, value, "a restitution coefficient from 0 to 1")
        if isinstance(self.copies, bool) or not isinstance(self.copies, int):
            raise bad("copies", self.copies, "a whole number from 1 to 1000")
        if not 1 <= self.copies <= 1000:
            raise bad("copies", self.copies, "a whole number from 1 to 1000")
        if not (math.isfinite(self.dt) and 0 < self.dt <= 1e-2):
            raise bad("dt", self.dt, "a step above 0 and at most 0.01 s")
        if not math.isfinite(self.g_along):
            raise bad("g_along", self.g_along, "a finite acceleration (m/s^2)")
        if self.depth_m is not None and not (math.isfinite(self.depth_m) and self.depth_m > 0):
            raise bad("depth_m", self.depth_m, "a depth above 0 (m), or None for P(t)")
        if self.contact not in ("rods", "disks"):
            raise bad("contact", self.contact, "'rods' (collisions in x) or 'disks' (in the plane)")
        if self.contact == "disks" and (self.depth_m is None or self.copies != 1):
            raise bad("contact", self.contact, "'disks' with depth_m the diameter and copies = 1")

    def start(self, x: Array, y: Array, u: Array, v: Array) -> ParticleState:
        """``copies`` particles at each grain's place and velocity.

        Parameters
        ----------
        x, y : numpy.ndarray
            The grains' positions across and along the chute.
        u, v : numpy.ndarray
            Their velocities.

        Returns
        -------
        ParticleState
            The particles.
        """
        arrays = [np.asarray(a, dtype=float) for a in (x, y, u, v)]
        if len({a.shape for a in arrays}) != 1 or arrays[0].ndim != 1:
            raise bad("grains", [a.shape for a in arrays], "x, y, u, v of one length each")
        if not all(np.all(np.isfinite(a)) for a in arrays):
            raise bad("grains", "not finite", "finite positions and velocities")
        k = self.copies
        xs, ys, us, vs = (np.repeat(a, k) for a in arrays)
        return ParticleState(xs, ys, us, vs, k)

    def run(
        self, x: Array, y: Array, u: Array, v: Array, times: Sequence[float], t0: float
    ) -> dict[float, ParticleState]:
        """The particles at each of ``times`` (s, increasing, >= ``t0``) from the grains
        ``(x, y, u, v)`` at ``t0``.

        Parameters
        ----------
        x, y : numpy.ndarray
            The grains' positions across and along the chute at ``t0``.
        u, v : numpy.ndarray
            Their velocities.
        times : sequence of float
            The output times.
        t0 : float
            The start.

        Returns
        -------
        dict
            Output time to the particles' state.
        """
        s = self.start(x, y, u, v)
        px, py, pu, pv = s.x.copy(), s.y.copy(), s.u.copy(), s.v.copy()
        rng = np.random.default_rng(self.seed)

        def step(st: ParticleState, t: float, target: float) -> tuple[ParticleState, float]:
            dt = min(self.dt, target - t)
            self._step(px, py, pu, pv, t, dt, rng)
            return st, t + dt

        def keep(st: ParticleState) -> ParticleState:
            return ParticleState(px.copy(), py.copy(), pu.copy(), pv.copy(), self.copies)

        return dict(advance(s, t0, output_times(times, t0), step, keep))

    def _step(
        self, px: Array, py: Array, pu: Array, pv: Array, t: float, dt: float,
        rng: np.random.Generator,
    ) -> None:  # fmt: skip
        """One step ``dt`` from ``t`` of the particles (in place): free flight, the
        walls and the crossings; for disks, every collision within the step in the
        order it happens."""
        t1 = t + dt
        if self.contact == "disks":  # the walls within the step, and after it
            disk_step(px, py, pu, pv, dt, float(self.depth_m or 0.0), self.e,
                      (self.left, self.right), self.e_w, self.g_along)  # fmt: skip
            self._walls(px, py, pu, pv)  # a disk the step could not hold
            return
        order = np.argsort(px, kind="stable")
        x_old = px[order]
        before = px.copy()
        px += pu * dt
        py += pv * dt + 0.5 * self.g_along * dt * dt
        pv += self.g_along * dt
        self._walls(px, py, pu, pv)
        if self.depth_m is not None:
            p = 1.0 / self.copies
        else:
            p = min(1.0, max(0.0, float(self.p_of_t(t1 - 0.5 * dt)))) / self.copies
        if p > 0:
            # two particles that crossed were at most their two moves apart (a
            # wall that pushes can move one further than its own flight)
            reach = 2.0 * float(np.abs(px - before).max())
            moved = self._collide(order, x_old, px, py, pu, pv, p, reach, dt, rng)
            if moved.size:  # a pair struck near a wall may have been moved past it
                sub = [a[moved] for a in (px, py, pu, pv)]
                self._walls(*sub)
                px[moved], py[moved], pu[moved], pv[moved] = sub

    def _walls(self, x: Array, y: Array, u: Array, v: Array) -> None:
        """Particles past a wall mirrored back across it in ``x``, and sent back by the
        2-D law if they were moving into it (in place)."""
        for wall, sign in ((self.left, 1.0), (self.right, -1.0)):
            wx = np.asarray(wall(y), dtype=float)
            past = np.flatnonzero(sign * (x - wx) < 0)
            if past.size == 0:
                continue
            s = wall_slope(wall, y[past])
            normal = u[past] - s * v[past]  # across the wall, times sqrt(1 + s^2)
            into = sign * normal < 0
            du = np.where(into, wall_kick(normal, s, self.e_w), 0.0)
            u[past] -= du
            v[past] += s * du
            # mirrored back, the distance past the wall scaled as the speed across it:
            # a grain that struck it at ``tau`` before the step's end is ``e_w w tau``
            # inside, not ``w tau`` (exact for a wall along the chute)
            x[past] = wx[past] + np.where(into, self.e_w, 1.0) * (wx[past] - x[past])
        lo, hi = np.asarray(self.left(y), dtype=float), np.asarray(self.right(y), dtype=float)
        np.clip(x, lo, hi, out=x)  # a particle mirrored past the other wall (a narrow spot)

    def _collide(
        self, order: NDArray[np.int64], x_old: Array, x: Array, y: Array, u: Array, v: Array,
        p: float, reach: float, dt: float, rng: np.random.Generator,
    ) -> NDArray[np.int64]:  # fmt: skip
        """Every pair that crossed over the step ``dt`` (``order``: the particles sorted
        by ``x`` before it, at ``x_old``) collides with probability ``p``, in place; the
        pairs drawn are done one after another, each if its two met within the step at
        the places and speeds the pairs before left them, and each pair struck is moved
        to where its new speeds take it from the point where the two met. Returns the
        particles struck."""
        first, second = crossings(x_old, x[order], reach)
        if first.size == 0:
            return np.zeros(0, dtype=np.int64)
        hit = rng.random(first.size) < p
        if self.depth_m is not None:
            hit &= self._near_in_depth(order[first], order[second], x, y, u, v, dt)
        k = 0.5 * (1.0 + self.e)
        struck: set[int] = set()
        for i, j in zip(order[first[hit]].tolist(), order[second[hit]].tolist(), strict=True):
            rel, gap = u[i] - u[j], x[i] - x[j]
            # the one behind is faster and, at the speeds and places the pairs done
            # before left them, the two met within the step: a pair those collisions
            # took apart, or whose lines met only before the step, did not (moved to
            # "where they met" it would be put on one point, or jump)
            if rel > 0 and 0.0 < gap <= rel * dt * (1.0 + 1e-12):
                struck.update((i, j))
                # they crossed ``ago`` before the step's end, at ``meet``; from there
                # they leave at their new speeds (left where the flight put them,
                # the struck pair would still approach and cross again)
                ago = min(gap / rel, dt)
                meet = x[j] - u[j] * ago
                u[i] -= k * rel
                u[j] += k * rel
                x[i], x[j] = meet + u[i] * ago, meet + u[j] * ago
        return np.array(sorted(struck), dtype=np.int64)

    def _near_in_depth(
        self, a: NDArray[np.int64], b: NDArray[np.int64], x: Array, y: Array, u: Array,
        v: Array, dt: float,
    ) -> NDArray[np.bool_]:  # fmt: skip
        """Whether the crossing pairs ``(a, b)`` (``a`` behind at the step's start) were
        within ``depth_m`` of each other in depth when they crossed: ``ago`` before the
        step's end, back along their flight (gravity moves both alike). A pair that
        crossed without approaching (a wall's mirror) is taken at the step's end."""
        rel = u[a] - u[b]
        ago = np.clip((x[a] - x[b]) / np.where(rel > 0, rel, np.inf), 0.0, dt)
        dy = (y[a] - y[b]) - (v[a] - v[b]) * ago
        return np.abs(dy) < float(self.depth_m or 0.0)


def crossings(
    x_old: Array, x_new: Array, reach: float
) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
    """Every pair ``a < b`` of particles sorted by ``x_old`` (ascending) whose order the
    step reversed, ``x_new[a] > x_new[b]``, given that no two were more than ``reach``
    apart if they did (twice the largest move): their indices, by ``a`` then ``b``.

    Parameters
    ----------
    x_old : numpy.ndarray
        Positions before the step, ascending.
    x_new : numpy.ndarray
        The same particles' positions after it.
    reach : float
        The greatest distance apart of a pair that can have crossed.

    Returns
    -------
    tuple of numpy.ndarray
        The indices ``a`` and ``b`` of each pair that crossed.
    """
    first, second = window_pairs(x_old, reach)
    crossed = x_new[first] > x_new[second]
    return first[crossed], second[crossed]
