"""The thesis's own hard-disk model (ch. 3), independently of pymunk, in numpy.

Equal disks of diameter ``d``, no friction, no rotation, in a straight chute of width
``W`` (walls at x = 0 and x = W) and length ``L``, gravity ``g`` along +y. A fixed
step ``dt``: every disk moves ``x += v dt`` and falls ``v_y += g dt``; then overlaps are
detected (centres closer than ``d``, found with ``scipy.spatial.cKDTree``) and every
overlapping pair that is still approaching gets the impact law (3.9)-(3.12), with
``n`` the unit vector from j to i and ``w = v_i - v_j``:

    v_i' = v_i - (1 + e)/2 (w.n) n,   v_j' = v_j + (1 + e)/2 (w.n) n,

pairs in index order; a disk overlapping a wall and moving into it has its normal
speed reversed and multiplied by the wall's restitution. Disks whose centre passes
y = L are recorded (time, x, velocity) and removed. Positions are never corrected:
as in the thesis's code, overlaps are only stopped from growing.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray
from scipy.spatial import cKDTree


class ReferenceExits(NamedTuple):
    """The disks that left, in the order they left."""

    t: NDArray[np.float64]
    x: NDArray[np.float64]
    vx: NDArray[np.float64]
    vy: NDArray[np.float64]
    remaining: int


def hard_disks(
    x0: NDArray[np.float64],
    u0: NDArray[np.float64],
    v0: NDArray[np.float64],
    *,
    y0: float,
    diameter: float,
    width: float,
    length: float,
    g: float,
    e: float,
    e_wall: float,
    dt: float,
    t_max: float,
) -> ReferenceExits:
    """One batch line (centres ``x0`` at depth ``y0`` with speeds ``u0``, ``v0``) down the
    chute; see the module docstring."""
    pos = np.column_stack([np.asarray(x0, float), np.full(len(x0), float(y0))])
    vel = np.column_stack([np.asarray(u0, float), np.asarray(v0, float)])
    alive = np.ones(len(pos), dtype=bool)
    r = 0.5 * diameter
    half = 0.5 * (1.0 + e)
    out_t: list[float] = []
    out_rows: list[NDArray[np.float64]] = []
    steps = int(round(t_max / dt))
    for k in range(1, steps + 1):
        idx = np.flatnonzero(alive)
        if idx.size == 0:
            break
        p = pos[idx]
        v = vel[idx]
        p += v * dt
        v[:, 1] += g * dt
        # walls: reverse the normal speed of a disk overlapping a wall and moving into it
        left = (p[:, 0] < r) & (v[:, 0] < 0)
        right = (p[:, 0] > width - r) & (v[:, 0] > 0)
        v[left | right, 0] *= -e_wall
        # pairs: overlapping and approaching, in index order
        if idx.size > 1:
            pairs = cKDTree(p).query_pairs(diameter, output_type="ndarray")
            for i, j in pairs:
                dx = p[i] - p[j]
                dist = float(np.hypot(dx[0], dx[1]))
                if dist == 0.0:
                    continue
                n = dx / dist
                wn = float(np.dot(v[i] - v[j], n))
                if wn < 0.0:
                    v[i] -= half * wn * n
                    v[j] += half * wn * n
        pos[idx], vel[idx] = p, v
        gone = idx[p[:, 1] >= length]
        for i in gone:
            out_t.append(k * dt)
            out_rows.append(np.array([pos[i, 0], vel[i, 0], vel[i, 1]]))
        alive[gone] = False
    rows = np.array(out_rows) if out_rows else np.empty((0, 3))
    return ReferenceExits(np.array(out_t), rows[:, 0], rows[:, 1], rows[:, 2], int(alive.sum()))
