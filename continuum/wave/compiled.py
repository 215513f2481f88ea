"""The compiled path of the Godunov fluxes of
:class:`continuum.wave.godunov.GodunovScheme` (the policy: :mod:`continuum.jit`).

With numba installed, the face fluxes of the common case (one branch in every cell, the
MUSCL-Hancock or first-order scheme, no positivity limiting) are computed in one
compiled loop instead of some twenty numpy passes; the loop repeats the numpy path's
operations in their order, so the two give the same numbers bit for bit. The
diagram's ``Q`` is compiled into the loop; a curve numba cannot compile (a table, a
Python branch it does not know), or whose compiled values differ from numpy's in any
bit at :data:`continuum.jit.PROBES` densities (``exp``, powers), keeps the numpy path.

:func:`path` says which path a diagram gets ("numba" or "numpy").
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from .. import jit

Array = NDArray[np.float64]

_COMPILED: dict[int, tuple[Any, Any]] = {}  # id of a curve -> (its flux loop or None, it)


def compiled(curve: Any, top: float) -> Any:
    """The flux loop compiled for ``curve`` (``Q`` of one float), or None if ``Q``
    does not compile, or does not give numpy's values bit for bit on ``[0, top]``.
    ``Q`` is built into the loop, so a call passes only arrays and numbers (a compiled
    function passed as an argument is type-checked at every call, which at 10^3 cells
    costs more than the loop)."""
    key = id(curve)
    if key not in _COMPILED:
        kernel = None
        try:
            q = jit.compile_loop(curve, cache=False)
            if _same_values(q, curve, top):
                kernel = jit.compile_loop(_loop(q), cache=False)
                kernel(np.array([0.1, 0.2, 0.3]), 0.1, 0.3, 2, False, 0.1, 1.0, 0.5, 1.0)
        except Exception:  # noqa: BLE001  # any failure to compile: the numpy path
            kernel = None
        _COMPILED[key] = (kernel, curve)  # keep the curve alive: its id stays its own
    return _COMPILED[key][0]


def _same_values(q: Any, curve: Any, top: float) -> bool:
    """The compiled ``q`` gives the numpy ``curve``'s values bit for bit at
    :data:`continuum.jit.PROBES` densities over ``[0, top]``."""
    probes = np.linspace(0.0, top if np.isfinite(top) else 50.0, jit.PROBES)
    ref = np.asarray(curve(probes), dtype=float)
    got = np.array([q(float(r)) for r in probes])
    return bool(np.array_equal(ref, got, equal_nan=True))


def path(diagram: Any) -> str:
    """Which path the fluxes of ``diagram`` take: "numba" or "numpy".

    Parameters
    ----------
    diagram : FundamentalDiagram
        The flux law.

    Returns
    -------
    str
        ``"numba"`` or ``"numpy"``.
    """
    if not jit.enabled():
        return "numpy"
    return "numba" if compiled(diagram.curve, diagram.rho_max) is not None else "numpy"


def fluxes(
    diagram: Any,
    rho: Array,
    left: float,
    right: float,
    order: int,
    mc: bool,
    hancock_k: float,
    sign: int,
) -> Array | None:
    """Face fluxes (n+1) of the numpy path's ``_face_states`` + ``godunov`` for one
    branch ``sign``; ``left``/``right`` the ghost densities, ``hancock_k`` =
    ``dt / (2 dx)`` for MUSCL-Hancock (0: no half step). None: use the numpy path.

    Parameters
    ----------
    diagram : FundamentalDiagram
        The flux law.
    rho : numpy.ndarray
        The cells' densities.
    left, right : float
        The ghost densities.
    order : int
        1 (Godunov) or 2 (MUSCL).
    mc : bool
        The monotonised-central limiter instead of minmod.
    hancock_k : float
        ``dt / (2 dx)``, or 0.
    sign : int
        The branch, +1 or -1.

    Returns
    -------
    numpy.ndarray or None
        The face fluxes, or None.
    """
    if not jit.enabled():
        return None
    kernel = compiled(diagram.curve, diagram.rho_max)
    if kernel is None:
        return None
    top = diagram.rho_max
    return kernel(rho, left, right, order, mc, hancock_k, float(sign), diagram.rho_t, top)


def _loop(q: Any) -> Any:
    """The flux loop with ``q`` built in (compiled by the caller)."""

    def fluxes(
        rho: Array,
        left: float,
        right: float,
        order: int,
        mc: bool,
        k: float,
        sign: float,
        rho_t: float,
        top: float,
    ) -> Array:  # pragma: no cover - runs compiled
        n = rho.size
        rl = np.empty(n + 1)
        rr = np.empty(n + 1)
        rl[0] = left
        rr[n] = right
        if order == 2 and n >= 3:
            rl[1] = rho[0]
            rr[0] = rho[0]
            rl[n] = rho[n - 1]
            rr[n - 1] = rho[n - 1]
            for i in range(1, n - 1):
                a = rho[i] - rho[i - 1]
                b = rho[i + 1] - rho[i]
                if mc:
                    c = 0.5 * (a + b)
                    lo = min(min(2 * a, 2 * b), c)
                    hi = max(max(2 * a, 2 * b), c)
                    s = max(0.0, lo) + min(0.0, hi)
                else:
                    s = max(0.0, min(a, b)) + min(0.0, max(a, b))
                s *= 0.5
                east = rho[i] + s
                west = rho[i] - s
                if k != 0.0:
                    move = q(east)
                    move -= q(west)
                    move *= k * sign
                    east = min(max(east - move, 0.0), top)
                    west = min(max(west - move, 0.0), top)
                rl[i + 1] = east
                rr[i] = west
        else:
            for i in range(n):
                rl[i + 1] = rho[i]
                rr[i] = rho[i]
        f = np.empty(n + 1)
        for j in range(n + 1):
            lo, hi = (rl[j], rr[j]) if sign > 0 else (rr[j], rl[j])
            g = min(q(min(lo, rho_t)), q(max(hi, rho_t)))
            f[j] = g if sign > 0 else -g
        return f

    return fluxes


__all__ = ["fluxes", "path"]
