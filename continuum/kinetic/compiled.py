"""Compiled loops for the class model (:mod:`continuum.kinetic.classes`,
:mod:`continuum.kinetic.frame`), under the policy of :mod:`continuum.jit`.

Two loops: a Heun step of the streaming between moving walls (the MUSCL fluxes, the
walls' rebounds and both stages), and the collision term at ``P = 1``. In numpy a step
on the default comparison's 300 cells and 32 classes is some forty passes over small
arrays, each costing more in overhead than in arithmetic; here it is one loop. Each
loop repeats the numpy path's arithmetic operation for operation and sums in its
order, so the two paths give the same numbers bit for bit, not only to round-off
(``tests/continuum/kinetic/test_compiled.py`` asserts equality): a comparison reads
the same with and without numba.
"""

from __future__ import annotations

import pickle
import warnings
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .. import jit

Array = NDArray[np.float64]
Ints = NDArray[np.int64]


_compile = jit.compile_loop


_DAMAGED: list[str] = []
"""The loops whose cache numba could not read (in this process): the numpy path runs."""

_CACHE_ERRORS = (pickle.UnpicklingError, EOFError)
"""What numba raises where its cache files on disk are damaged."""


def enabled() -> bool:
    """The policy of :mod:`continuum.jit`: numba installed, not switched off, and its
    cache of these loops readable (a damaged one turns them off for the process).

    Returns
    -------
    bool
        Whether the compiled loops are used.
    """
    return jit.enabled() and not _DAMAGED


def _call(loop: Any, *args: Any) -> Any:
    """``loop(*args)``, or None where numba cannot read its cache: the numpy path then
    computes the same numbers, and a warning says so once."""
    try:
        return loop(*args)
    except _CACHE_ERRORS as exc:
        if not _DAMAGED:
            warnings.warn(
                f"numba's cache of the class model's loops is damaged ({type(exc).__name__}); "
                "the numpy path runs, with the same numbers (delete the __pycache__ folder "
                "of continuum/kinetic, or NUMBA_CACHE_DIR, to compile them afresh)",
                RuntimeWarning,
                stacklevel=3,
            )
        _DAMAGED.append(type(exc).__name__)
        return None


def cached_on_disk() -> bool:
    """Whether numba caches these loops on disk (False without numba, and where it
    found no writable folder: the loops are then compiled in every process)."""
    cache = getattr(_heun, "_cache", None)
    return cache is not None and type(cache).__name__ != "NullCache"


def heun_step(
    r: Array,
    u: Array,
    xi_faces: Array,
    at_t: tuple[float, float, float, float],
    at_end: tuple[float, float, float, float],
    dt: float,
    e_w: float,
) -> Array | None:
    """:meth:`continuum.kinetic.frame.FrameKinetic.transport_at` compiled: ``r`` after
    one Heun step ``dt`` between the walls of frame ``at_t`` (its first stage) and
    ``at_end`` (its second); each frame ``(l, w, l', w')``. None if a wall outruns
    every class (the numpy path then says so).

    Parameters
    ----------
    r : numpy.ndarray
        Shape (cells, classes), the density in the chute's frame.
    u : numpy.ndarray
        The classes' speeds.
    xi_faces : numpy.ndarray
        The cells' faces in the frame's coordinate, in [0, 1].
    at_t, at_end : tuple of float
        The frame at the step's start and end: left wall, width and their speeds.
    dt : float
        The step.
    e_w : float
        The walls' restitution.

    Returns
    -------
    numpy.ndarray or None
        ``r`` after the step.
    """
    _, w0, dl0, dw0 = at_t
    _, w1, dl1, dw1 = at_end
    got = _call(_heun, r, u, xi_faces, w0, dl0, dw0, w1, dl1, dw1, dt, e_w)
    if got is None:
        return None
    out, ok = got
    return out if ok else None


def collision_rate(f: Array, j: Ints, k: Ints, g: Array, gain: Any) -> Array | None:
    """:meth:`continuum.kinetic.classes.KineticModel.collision_rate` compiled; ``gain``
    the CSR matrix. None where numba's cache is damaged (the numpy path then runs).

    Parameters
    ----------
    f : numpy.ndarray
        Shape (cells, classes).
    j, k : numpy.ndarray
        The colliding pairs' classes.
    g : numpy.ndarray
        Each pair's relative speed.
    gain : scipy.sparse.csr_matrix
        Per pair, the gain of each class.

    Returns
    -------
    numpy.ndarray or None
        The rate of change of ``f`` by collisions, shape (cells, classes).
    """
    got = _call(_collision_rate, f, j, k, g, gain.indptr, gain.indices, gain.data)
    return None if got is None else np.asarray(got, dtype=float)


# the loops, compiled by numba at their first call


@_compile
def _split(u, e_w, v, sign, lo, hi, wgt):  # pragma: no cover
    """``wall_split`` into ``lo``, ``hi``, ``wgt`` (per class; -1 in ``lo`` for a class
    not moving into the wall). Returns False if no class moves away from the wall."""
    m = u.size
    n_into = 0
    n_away = 0
    for i in range(m):
        rel = sign * (u[i] - v)
        if rel < 0:
            n_into += 1
        elif rel > 0:
            n_away += 1
        lo[i] = -1
    if n_into == 0:
        return True
    if n_away == 0:
        return False
    away = np.empty(n_away, dtype=np.int64)
    speeds = np.empty(n_away)
    n = 0
    for step in range(m):  # slowest away from the wall first
        i = step if sign > 0 else m - 1 - step
        rel = sign * (u[i] - v)
        if rel > 0:
            away[n] = i
            speeds[n] = rel
            n += 1
    for i in range(m):
        rel = sign * (u[i] - v)
        if not rel < 0:
            continue
        if n_away == 1:
            lo[i], hi[i], wgt[i] = away[0], away[0], 1.0
            continue
        speed = e_w * -rel
        up = 0
        while up < n_away and speeds[up] < speed:  # searchsorted, side "left"
            up += 1
        up = min(max(up, 1), n_away - 1)
        s_lo, s_hi = speeds[up - 1], speeds[up]
        w = min(max((s_hi * s_hi - speed * speed) / (s_hi * s_hi - s_lo * s_lo), 0.0), 1.0)
        if speed <= speeds[0]:
            w = 1.0
        elif speed >= speeds[n_away - 1]:
            w = 0.0
        lo[i], hi[i], wgt[i] = away[up - 1], away[up], w
    return True


@_compile
def _rate(r, u, xi_faces, width, dl, dw, e_w, rate):  # pragma: no cover
    """``FrameKinetic._rate_at`` into ``rate``; False if a wall outruns every class."""
    n, m = r.shape
    dxi = 1.0 / n
    lo_face = np.empty((n, m))
    hi_face = np.empty((n, m))
    for i in range(n):
        for c in range(m):
            a = r[i, c] - r[max(i - 1, 0), c]
            b = r[min(i + 1, n - 1), c] - r[i, c]
            s = 0.0
            if a * b > 0:
                s = (1.0 if a > 0 else -1.0) * min(abs(a), abs(b))
            lo_face[i, c] = r[i, c] - 0.5 * s
            hi_face[i, c] = r[i, c] + 0.5 * s
    flux = np.zeros((n + 1, m))
    for f in range(1, n):
        for c in range(m):
            a = (u[c] - dl - xi_faces[f] * dw) / width
            flux[f, c] = (hi_face[f - 1, c] if a > 0 else lo_face[f, c]) * a
    lo = np.empty(m, dtype=np.int64)
    hi = np.empty(m, dtype=np.int64)
    wgt = np.empty(m)
    for side in range(2):
        face, cell, sign, v = (0, 0, 1.0, dl) if side == 0 else (n, n - 1, -1.0, dl + dw)
        if not _split(u, e_w, v, sign, lo, hi, wgt):
            return False
        out = np.empty(m)
        for c in range(m):
            a = (u[c] - dl - xi_faces[face] * dw) / width
            leaving = a < 0 if side == 0 else a > 0
            out[c] = (lo_face[cell, c] if side == 0 else hi_face[cell, c]) * a if leaving else 0.0
        back = np.zeros(m)
        for c in range(m):  # in the order of reflect(): every lo share, then every hi share
            if lo[c] >= 0:
                back[lo[c]] += wgt[c] * out[c]
        for c in range(m):
            if lo[c] >= 0:
                back[hi[c]] += (1.0 - wgt[c]) * out[c]
        for c in range(m):
            flux[face, c] = out[c] - back[c]
    for i in range(n):
        for c in range(m):
            rate[i, c] = -(flux[i + 1, c] - flux[i, c]) / dxi
    return True


@_compile
def _heun(r, u, xi_faces, w0, dl0, dw0, w1, dl1, dw1, dt, e_w):  # pragma: no cover
    rate = np.empty(r.shape)
    if not _rate(r, u, xi_faces, w0, dl0, dw0, e_w, rate):
        return r, False
    r1 = r + dt * rate
    if not _rate(r1, u, xi_faces, w1, dl1, dw1, e_w, rate):
        return r, False
    r2 = r1 + dt * rate
    return 0.5 * (r + r2), True


@_compile
def _collision_rate(f, j, k, g, indptr, indices, data):  # pragma: no cover
    """``(gain @ (g f_j f_k).T).T``, each row of the CSR ``gain`` summed in its order:
    scipy's loop, a pair's rates over all cells at a time."""
    cells, m = f.shape
    ft = np.ascontiguousarray(f.T)
    pairs = np.empty((j.size, cells))
    for p in range(j.size):
        for c in range(cells):
            pairs[p, c] = g[p] * ft[j[p], c] * ft[k[p], c]
    out = np.zeros((m, cells))
    for i in range(m):
        for q in range(indptr[i], indptr[i + 1]):
            a = data[q]
            col = indices[q]
            for c in range(cells):
                out[i, c] += a * pairs[col, c]
    return out.T


__all__ = ["collision_rate", "enabled", "heun_step"]
