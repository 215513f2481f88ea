"""Steady states of ``rho_t + q_x = nu rho_xx``, computed without time marching.

They are the oracles for the marching schemes (and the thesis's "density
profile near the end of the chute", 6.5):

* :func:`linear_steady`: nearly equal boundary values, c ~ c0 constant,
  ``rho = A + B exp(c0 x / nu)`` (6.84-6.87);
* :func:`one_way_steady`: any boundary values on one branch. Integrating once,
  ``nu rho_x = q(rho) - J`` with a constant total flux J; the profile is
  monotone and ``x(rho) = x_L + int nu / (q - J) d rho``; J is the root of
  "that integral equals the chute width" (scipy quad + brentq). Where the
  root is beyond floating point (an exponentially thin layer) J is the
  limit value and the profile is a plateau with boundary layers, which is
  the case the thesis's scheme got wrong (6.5.2);
* :func:`two_way_steady`: the circle between walls, zero flux,
  ``rho = a(1 + cos((x - x_wall)/nu))`` over one period 2 pi nu (7.102-7.117).
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Callable

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy import integrate, optimize

from ..errors import ContinuumError
from .diagrams import FundamentalDiagram

Array = NDArray[np.float64]


def linear_steady(
    c0: float, nu: float, x_l: float, x_r: float, rho_l: float, rho_r: float
) -> Callable[[ArrayLike], Array]:
    """(6.85)-(6.87): ``rho = A + B exp(c0 x / nu)`` through both boundary values.

    Examples
    --------

    Parameters
    ----------
    c0 : float
        The wave speed.
    nu : float
        The viscosity.
    x_l, x_r : float
        The boundaries.
    rho_l, rho_r : float
        The densities there.

    Returns
    -------
    callable
        ``rho(x)``.

    >>> f = linear_steady(-1.0, 1.0, 0.0, 1.0, 2.0, 3.0)
    >>> [round(float(v), 12) for v in f([0.0, 1.0])]
    [2.0, 3.0]
    """
    if not (nu > 0):
        raise ContinuumError(f"nu = {nu!r} is not allowed: must be > 0")
    k = c0 / nu

    def rho(x: ArrayLike) -> Array:
        xx = np.asarray(x, dtype=float)
        # each form keeps its exponent <= 0, so nothing overflows
        if k > 0:
            e = (np.exp(k * (xx - x_r)) - math.exp(k * (x_l - x_r))) / -math.expm1(k * (x_l - x_r))
        elif k < 0:
            e = np.expm1(k * (xx - x_l)) / math.expm1(k * (x_r - x_l))
        else:
            e = (xx - x_l) / (x_r - x_l)
        return rho_l + (rho_r - rho_l) * e

    return rho


def one_way_steady(
    diagram: FundamentalDiagram,
    branch: int,
    rho_l: float,
    rho_r: float,
    nu: float,
    x_l: float,
    x_r: float,
    samples: int = 2001,
) -> tuple[float, Array, Array]:
    """The steady viscous profile between two boundary values on one branch.

    Returns ``(J, x, rho)``: the total flux ``q - nu rho_x`` and the profile
    sampled at ``samples`` densities from rho_l to rho_r (x increasing).

    Parameters
    ----------
    diagram : FundamentalDiagram
        The flux law.
    branch : int
        +1 or -1.
    rho_l, rho_r : float
        The boundary densities.
    nu : float
        The viscosity.
    x_l, x_r : float
        The boundaries.
    samples : int
        Densities sampled.

    Returns
    -------
    tuple
        ``J``, the positions and the densities.

    Raises
    ------
    ContinuumError
        A ``nu`` not above 0, or a boundary density out of the diagram's range.
    """
    d = diagram
    if not (nu > 0):
        raise ContinuumError(f"nu = {nu!r} is not allowed: must be > 0")
    for name, v in (("rho_l", rho_l), ("rho_r", rho_r)):
        d.check_density(v, name)
    width = x_r - x_l
    if rho_l == rho_r:
        return (
            float(branch * d.q(np.array([rho_l]))[0]),
            np.array([x_l, x_r]),
            np.array([rho_l] * 2),
        )
    up = rho_r > rho_l
    lo, hi = min(rho_l, rho_r), max(rho_l, rho_r)
    r = np.linspace(lo, hi, 20001)
    q = branch * d.q(r)
    # J must keep q - J of one sign on [lo, hi]: below min q if rising, above max q if falling
    lim = float(q.min() if up else q.max())
    k = int(np.argmin(q) if up else np.argmax(q))
    bracket = (r[max(k - 1, 0)], r[min(k + 1, r.size - 1)])
    res = optimize.minimize_scalar(
        lambda x: (1 if up else -1) * float(branch * d.q(np.array([x]))[0]),
        bounds=bracket,
        method="bounded",
        options={"xatol": 1e-14 * max(hi, 1.0)},
    )
    lim = min(lim, float(res.fun)) if up else max(lim, -float(res.fun))
    rho_star = float(res.x) if 0 < k < r.size - 1 else float(r[k])
    scale = max(float(np.max(np.abs(q))), 1e-300)
    pts = [p for p in d.inflexions if lo < p < hi]

    def span(j: float, a: float, b: float) -> float:
        # near a plateau the integrand is nearly singular: quad's accuracy
        # warnings there are expected and the value is still the one needed
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", integrate.IntegrationWarning)
            return _span(j, a, b)

    def _span(j: float, a: float, b: float) -> float:
        val, _ = integrate.quad(
            lambda s: nu / (branch * float(d.q(np.array([s]))[0]) - j),
            a,
            b,
            points=[p for p in pts if a < p < b] or None,
            limit=400,
        )
        return abs(val)

    sign = 1.0 if up else -1.0
    j_far = lim - sign * 10 * scale
    j_near = lim - sign * 1e-12 * scale
    f_near = span(j_near, lo, hi) - width
    if f_near > 0:  # the root is representable
        j = optimize.brentq(lambda jj: span(jj, lo, hi) - width, j_far, j_near, xtol=1e-14 * scale)
        dens = np.linspace(rho_l, rho_r, samples)
        xs = x_l + np.array([span(j, min(rho_l, v), max(rho_l, v)) for v in dens])
        return float(j), xs, dens
    # exponentially thin layers: J at its limit, plateau at rho_star
    j = lim
    left = np.linspace(rho_l, rho_star, samples // 2)[:-1]
    right = np.linspace(rho_star, rho_r, samples - samples // 2)[1:]
    xl = x_l + np.array([span(j_near, min(rho_l, v), max(rho_l, v)) for v in left])
    xr = x_r - np.array([span(j_near, min(v, rho_r), max(v, rho_r)) for v in right])
    return float(j), np.concatenate((xl, xr)), np.concatenate((left, right))


def two_way_steady(
    rho_max: float, nu: float, x_wall: float, x: ArrayLike
) -> tuple[Array, NDArray[np.int8]]:
    """(7.107) between walls at x_wall and x_wall + 2 pi nu (circle diagram).

    ``rho = a(1 + cos((x - x_wall)/nu))``: jammed at both walls, empty in the
    middle; grains move left (lower branch) in the left half, right in the
    right half, and the total flux ``q - nu rho_x`` is zero everywhere.

    Parameters
    ----------
    rho_max : float
        The circle diagram's jamming density.
    nu : float
        The viscosity.
    x_wall : float
        The left wall.
    x : array_like
        Where to evaluate the profile.

    Returns
    -------
    tuple of numpy.ndarray
        The density and the branch at each point.
    """
    a = 0.5 * rho_max
    u = (np.asarray(x, dtype=float) - x_wall) / nu
    rho = a * (1.0 + np.cos(u))
    branch = np.where(np.sin(u) > 0, -1, 1).astype(np.int8)
    return rho, branch


__all__ = [
    "linear_steady",
    "one_way_steady",
    "two_way_steady",
]
