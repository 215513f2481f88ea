"""The thesis's model between walls that move and change their distance.

The walls at the batch's depth are at ``x = l(t)`` and ``x = l(t) + w(t)``. With
``xi = (x - l) / w`` on ``[0, 1]`` and ``R = w rho`` (grains per unit ``xi``), the lab
equation ``rho_t + q(rho)_x = nu rho_xx`` becomes (docs/theory.md §9.5)

    R_t + d_xi[ q(R / w) - (l' + xi w') / w  R ] = (nu / w^2) R_xixi,

with no flux through ``xi = 0`` and ``xi = 1``. It is solved by splitting, each step
``dt`` (Strang): the frame term over ``dt / 2``, the lab equation over ``dt`` between
walls held ``w(t + dt / 2)`` apart (the conservative scheme of the fixed chute, on
cells ``w dxi`` wide), the frame term over ``dt / 2``.

The frame term alone says that the lab density does not change while the walls move:
its exact solution carries the grains' lab positions into the new frame. That is
done as a conservative remap: the cumulative number of grains ``M(xi)`` of the old
frame, with a piecewise-linear density in each cell (minmod slopes, so never
negative), is read at the new cells' faces mapped into the old frame. Grains a wall
moves past are swept along by it into the end cell: nothing crosses a wall. Grains
and positivity are kept to round-off, and the remap needs no CFL limit.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ..errors import bad
from ..frame import Frame
from .diagrams import FundamentalDiagram
from .grid import Grid, State, Wall
from .march import march
from .schemes import Problem, Scheme

Array = NDArray[np.float64]

MAX_SUBSTEP_S = 5e-3
"""The longest step between two remaps (the walls move little in it)."""


def _minmod_slopes(r: Array, dxi: float) -> Array:
    """Limited slopes of the cell averages ``r`` (0 at the end cells)."""
    s = np.zeros_like(r)
    a, b = r[1:-1] - r[:-2], r[2:] - r[1:-1]
    s[1:-1] = np.where(a * b > 0, np.sign(a) * np.minimum(np.abs(a), np.abs(b)), 0.0) / dxi
    return s


def cumulative(r: Array, xi: Array) -> Array:
    """The grains in ``[0, xi]`` of the cell averages ``r`` (per unit xi) on ``len(r)``
    equal cells of ``[0, 1]``, each with its minmod-limited linear profile; ``xi`` is
    clipped to ``[0, 1]``."""
    n = r.size
    dxi = 1.0 / n
    s = _minmod_slopes(r, dxi)
    edges = np.concatenate([[0.0], np.cumsum(r) * dxi])
    x = np.clip(xi, 0.0, 1.0)
    i = np.minimum((x * n).astype(int), n - 1)
    left = i * dxi
    d = x - left  # into cell i
    # int_left^x [r_i + s_i (z - c_i)] dz, c_i = left + dxi / 2
    return np.asarray(edges[i] + r[i] * d + 0.5 * s[i] * d * (d - dxi), dtype=float)


def remap(r: Array, old: tuple[float, float], new: tuple[float, float]) -> Array:
    """Cell averages per unit xi in the frame ``new = (l, w)`` of the grains whose cell
    averages are ``r`` in the frame ``old``, each grain keeping its lab position; those
    outside the new walls are put in the end cells."""
    (l0, w0), (l1, w1) = old, new
    if l0 == l1 and w0 == w1:
        return r.copy()
    n = r.size
    faces = np.arange(n + 1) / n
    m = cumulative(r, (l1 + faces * w1 - l0) / w0)
    m[0], m[-1] = 0.0, float(np.sum(r)) / n  # swept along by the walls
    m = np.maximum.accumulate(m)  # round-off only: M never falls
    return np.asarray(np.diff(m) * n, dtype=float)


@dataclass(frozen=True)
class FrameMarch:
    """``R`` (per unit xi, shape (times, cells)) at each output time, the walls
    ``(l, w)`` there, and the grains the density cap took out (fraction of all)."""

    times: Array
    R: Array
    walls: Array  # (times, 2)
    clipped: float
    steps: int


def march_frame(
    diagram: FundamentalDiagram,
    nu: float,
    frame: Frame,
    R0: Array,
    branch0: NDArray[np.int8] | Array,
    times: Sequence[float],
    scheme: Scheme,
    max_substep_s: float = MAX_SUBSTEP_S,
) -> FrameMarch:
    """March ``R0`` (per unit xi at ``times[0]``) to every time of ``times`` between the
    walls of ``frame`` (the kinetic model's frame: the remap needs only the walls'
    places ``l`` and ``w``, not their rates; see the module docstring). A lab density
    above the diagram's ``rho_max`` (walls closing on a dense batch) is capped there; the
    grains taken out are counted in ``clipped``."""
    ts = np.asarray(times, dtype=float)
    if ts.ndim != 1 or ts.size == 0 or np.any(np.diff(ts) < 0):
        raise bad("times", list(ts), "an increasing list of times")
    if not (max_substep_s > 0):
        raise bad("max_substep_s", max_substep_s, "> 0 (seconds)")
    r = np.asarray(R0, dtype=float).copy()
    if r.ndim != 1 or r.size < 3 or not np.all(np.isfinite(r)) or r.min() < 0:
        raise bad("R0", "an array", "finite densities >= 0 on at least 3 cells")
    n = r.size
    branch = np.broadcast_to(np.asarray(branch0), (n,)).astype(np.int8).copy()
    top = diagram.rho_max * (1.0 - 1e-9)
    total = float(np.sum(r)) / n
    lost = 0.0
    steps = 0

    def walls(t: float) -> tuple[float, float]:
        left, width, _, _ = frame(t)
        return left, width

    out, out_walls = [r.copy()], [walls(float(ts[0]))]
    t = float(ts[0])
    for target in ts[1:]:
        while t < target - 1e-14 * max(1.0, abs(target)):
            dt = min(max_substep_s, float(target) - t)
            here, mid, end = walls(t), walls(t + 0.5 * dt), walls(t + dt)
            r = remap(r, here, mid)
            w = mid[1]
            rho = r / w
            over = rho > top
            if over.any():
                lost += float(np.sum(rho[over] - top)) * w / n
                rho = np.minimum(rho, top)
            p = Problem(diagram, Grid(x_left=0.0, x_right=w, cells=n), nu, Wall(), Wall())
            res = march(p, scheme, State(rho, branch, t), [t + dt])
            r = remap(np.asarray(res.rho[-1], dtype=float) * w, mid, end)
            branch = np.asarray(res.branch[-1], dtype=np.int8)
            t += dt
            steps += res.steps
        t = float(target)
        out.append(r.copy())
        out_walls.append(walls(t))
    return FrameMarch(
        times=ts,
        R=np.array(out),
        walls=np.array(out_walls, dtype=float),
        clipped=lost / total if total > 0 else 0.0,
        steps=steps,
    )
