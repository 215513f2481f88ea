"""Fundamental diagrams: the flux-density law of the kinematic-wave model.

A diagram is the upper (rightward, q = +Q) branch ``Q(rho) >= 0`` on
``[0, rho_max]``; the lower (leftward) branch is ``-Q``. The two branches meet in
cusps at ``rho = 0`` and ``rho = rho_max`` when the diagram is closed
(``Q(0) = Q(rho_max) = 0``), docs/theory.md §5.2. Every diagram here has
exactly one maximum, at ``rho_T``: that is what the closed-form Godunov flux
(demand/supply) needs, and what the thesis postulates. Construction checks it.

Built-in diagrams: :func:`thesis_piecewise` (6.10), :func:`gamma` (6.11) and
:func:`circle` (7.98-7.99). Users build their own with :func:`from_formula` or
:func:`from_table` (e.g. one measured from a simulation).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy import differentiate, optimize
from scipy.interpolate import PchipInterpolator

from ..errors import DiagramError

Array = NDArray[np.float64]
Curve = Callable[[Array], Array]

#: Samples used to check a diagram and to find its maximum and inflexions.
CHECK_SAMPLES = 8193

BRANCHES = (1, -1)


class FundamentalDiagram:
    """The flux-density law ``q = +-Q(rho)`` on ``[0, rho_max]``.

    Parameters
    ----------
    q, dq, d2q : callable
        Vectorised ``Q``, ``Q'`` and ``Q''`` of the upper branch (arrays in,
        arrays out).
    rho_max : float
        Jamming density (``math.inf`` for an open diagram such as (6.11)).
    name : str
        Shown in plots and messages.
    check_max : float, optional
        Upper end of the range that is sampled for the checks when ``rho_max``
        is infinite.

    Raises
    ------
    DiagramError
        If Q is negative, Q(0) != 0, or Q has more than one maximum.

    Examples
    --------
    >>> d = circle(2.0)
    >>> round(d.rho_t, 12), round(d.q_max, 12), d.closed
    (1.0, 1.0, True)
    """

    def __init__(
        self,
        q: Curve,
        dq: Curve,
        d2q: Curve,
        rho_max: float,
        name: str,
        check_max: float | None = None,
        kind: str = "custom",
    ) -> None:
        if not (rho_max > 0):
            raise DiagramError(f"rho_max = {rho_max!r} is not allowed: must be > 0")
        self._q, self._dq, self._d2q = q, dq, d2q
        self.rho_max = float(rho_max)
        self.name = name
        #: "thesis", "gamma", "circle", "formula", "table" or "custom".
        self.kind = kind
        top = self.rho_max if math.isfinite(self.rho_max) else check_max
        if top is None or not (top > 0 and math.isfinite(top)):
            raise DiagramError(
                f"check_max = {check_max!r} is not allowed: an open diagram "
                "(rho_max = inf) needs a finite range to be checked on"
            )
        self._check_top = float(top)
        self.rho_t, self.q_max = self._check_shape()
        self.inflexions = self._find_inflexions()
        self._inflexion_array = np.array(self.inflexions, dtype=float)
        self._inflexion_speeds = (
            np.abs(self.dq(self._inflexion_array)) if self.inflexions else np.zeros(0)
        )
        ends = np.abs(self.dq(np.array([0.0, self._check_top])))
        #: True if abs(Q') is unbounded at a cusp (e.g. the circle): speeds are then
        #: evaluated a little inside the cusps, see :meth:`max_speed`.
        self.infinite_cusp_slope = bool(not np.all(np.isfinite(ends)) or ends.max() > 1e8)

    # -- the curve ---------------------------------------------------------
    @property
    def curve(self) -> Callable[[Array], Array]:
        """``Q`` as it was given (a function of an array, or of one float), which the
        compiled path (:mod:`continuum.wave.compiled`) builds into its loop."""
        return self._q

    def q(self, rho: ArrayLike) -> Array:
        """Upper-branch flux Q(rho) (grains per unit time).

        Parameters
        ----------
        rho : array_like
            Densities in [0, rho_max].

        Returns
        -------
        numpy.ndarray
            Q at each.
        """
        return np.asarray(self._q(np.asarray(rho, dtype=float)), dtype=float)

    def dq(self, rho: ArrayLike) -> Array:
        """Upper-branch wave speed Q'(rho).

        Parameters
        ----------
        rho : array_like
            Densities in [0, rho_max].

        Returns
        -------
        numpy.ndarray
            Q' at each.
        """
        return np.asarray(self._dq(np.asarray(rho, dtype=float)), dtype=float)

    def d2q(self, rho: ArrayLike) -> Array:
        """Q''(rho): its sign changes at the inflexions.

        Parameters
        ----------
        rho : array_like
            Densities in [0, rho_max].

        Returns
        -------
        numpy.ndarray
            Q'' at each.
        """
        return np.asarray(self._d2q(np.asarray(rho, dtype=float)), dtype=float)

    def flux(self, rho: ArrayLike, branch: ArrayLike) -> Array:
        """Signed flux ``branch * Q(rho)`` with branch +1 (rightward) or -1.

        Parameters
        ----------
        rho : array_like
            Densities.
        branch : array_like
            +1 or -1 for each.

        Returns
        -------
        numpy.ndarray
            The signed flux.
        """
        return np.asarray(branch, dtype=float) * self.q(rho)

    def speed(self, rho: ArrayLike, branch: ArrayLike) -> Array:
        """Signed wave speed ``c = branch * Q'(rho)``.

        Parameters
        ----------
        rho : array_like
            Densities.
        branch : array_like
            +1 or -1 for each.

        Returns
        -------
        numpy.ndarray
            The signed wave speed.
        """
        return np.asarray(branch, dtype=float) * self.dq(rho)

    @property
    def closed(self) -> bool:
        """True if both branches meet at rho_max (two-way flow possible)."""
        if not math.isfinite(self.rho_max):
            return False
        return bool(abs(float(self.q(np.array([self.rho_max]))[0])) <= 1e-12 * self.q_max)

    # -- numerics built on it ---------------------------------------------
    def godunov(self, left: ArrayLike, right: ArrayLike, branch: int = 1) -> Array:
        """Godunov flux between states on one branch, in closed form.

        Upper branch (demand/supply): ``min(Q(min(l, rho_T)), Q(max(r, rho_T)))``;
        lower branch ``F-(l, r) = -F+(r, l)``. Exact for a Q with one maximum.

        Examples
        --------

        Parameters
        ----------
        left, right : array_like
            The densities either side of each face.
        branch : int
            +1 or -1.

        Returns
        -------
        numpy.ndarray
            The flux through each face.

        >>> d = circle(2.0)
        >>> float(d.godunov(2.0, 0.0)[()]), float(d.godunov(0.0, 2.0)[()])
        (1.0, 0.0)
        """
        lo, hi = (left, right) if branch == 1 else (right, left)
        lo = np.asarray(lo, dtype=float)
        hi = np.asarray(hi, dtype=float)
        f = np.minimum(self.q(np.minimum(lo, self.rho_t)), self.q(np.maximum(hi, self.rho_t)))
        return f if branch == 1 else -f

    def max_speed(self, a: ArrayLike, b: ArrayLike) -> Array:
        """Largest abs(Q') over each interval between ``a`` and ``b`` (elementwise).

        The extremes of Q' lie at the ends or at inflexions, so both are
        checked (a bound from the end states alone is wrong for a non-convex Q).
        Where abs(Q') is unbounded at a cusp it is evaluated ``1e-4 rho_max``
        inside it; the solvers' positivity limiter covers the rest.

        Parameters
        ----------
        a, b : array_like
            The intervals' ends.

        Returns
        -------
        numpy.ndarray
            The largest speed on each interval.
        """
        lo = np.minimum(a, b).astype(float)
        hi = np.maximum(a, b).astype(float)
        if self.infinite_cusp_slope:
            eps = 1e-4 * self._check_top
            lo = np.clip(lo, eps, self._check_top - eps)
            hi = np.clip(hi, eps, self._check_top - eps)
        s = np.maximum(np.abs(self.dq(lo)), np.abs(self.dq(hi)))
        if self._inflexion_speeds.size:
            p = self._inflexion_array
            inside = (lo[..., None] < p) & (p < hi[..., None])
            s = np.maximum(s, np.max(np.where(inside, self._inflexion_speeds, 0.0), axis=-1))
        return s

    def check_density(self, rho: ArrayLike, where: str) -> Array:
        """Return ``rho`` as floats, or raise naming ``where`` if outside [0, rho_max].

        Parameters
        ----------
        rho : array_like
            Densities.
        where : str
            What the message calls them.

        Returns
        -------
        numpy.ndarray
            ``rho`` as floats.

        Raises
        ------
        DiagramError
            A density outside [0, rho_max] or not finite.
        """
        r = np.asarray(rho, dtype=float)
        bad = ~np.isfinite(r) | (r < 0) | (r > self.rho_max)
        if bad.any():
            value = float(r[bad].flat[0])
            raise DiagramError(
                f"{where} = {value!r} is not allowed: densities must lie in "
                f"[0, {self.rho_max:g}] for the diagram {self.name!r}"
            )
        return r

    # -- construction checks ----------------------------------------------
    def _samples(self) -> tuple[Array, Array]:
        r = np.linspace(0.0, self._check_top, CHECK_SAMPLES)
        return r, self.q(r)

    def _check_shape(self) -> tuple[float, float]:
        r, qs = self._samples()
        if not np.all(np.isfinite(qs)):
            raise DiagramError(f"diagram {self.name!r}: Q is not finite on [0, {self._check_top}]")
        scale = max(float(qs.max()), 1e-300)
        if qs.max() <= 0:
            raise DiagramError(f"diagram {self.name!r}: Q is nowhere positive")
        if abs(qs[0]) > 1e-12 * scale:
            raise DiagramError(f"diagram {self.name!r}: Q(0) = {qs[0]!r}, must be 0 (a cusp)")
        neg = qs < -1e-12 * scale
        if neg.any():
            raise DiagramError(
                f"diagram {self.name!r}: Q(rho) < 0 on the upper branch at rho = "
                f"{r[neg][0]:.6g} (Q = {qs[neg][0]:.6g}); the upper branch must be >= 0"
            )
        rise = np.sign(np.diff(qs))
        rise = rise[rise != 0]
        turns = int(np.count_nonzero(np.diff(rise)))
        if turns != 1 or rise[0] < 0:
            raise DiagramError(
                f"diagram {self.name!r}: Q must rise to exactly one maximum and then fall; "
                f"it changes direction {turns} times on [0, {self._check_top:g}]"
            )
        k = int(np.argmax(qs))
        lo, hi = r[max(k - 1, 0)], r[min(k + 1, r.size - 1)]
        # the maximum is the root of Q' (exact); minimize_scalar only if Q' jumps there
        d_lo, d_hi = (float(v) for v in self.dq(np.array([lo, hi])))
        if d_lo > 0 > d_hi:
            x = optimize.brentq(lambda v: float(self.dq(np.array([v]))[0]), lo, hi, xtol=1e-15)
        else:
            x = optimize.minimize_scalar(
                lambda v: -float(self.q(np.array([v]))[0]), bounds=(lo, hi), method="bounded"
            ).x
        return float(x), float(self.q(np.array([x]))[0])

    def _find_inflexions(self) -> tuple[float, ...]:
        r = np.linspace(0.0, self._check_top, CHECK_SAMPLES)[1:-1]
        s = np.sign(self.d2q(r))
        idx = np.flatnonzero(s[:-1] * s[1:] < 0)
        out = []
        for i in idx:
            try:
                out.append(
                    optimize.brentq(lambda x: float(self.d2q(np.array([x]))[0]), r[i], r[i + 1])
                )
            except ValueError:  # a jump of Q'' (piecewise joint): the joint itself
                out.append(0.5 * (r[i] + r[i + 1]))
        return tuple(float(x) for x in out)

    def __repr__(self) -> str:
        return (
            f"FundamentalDiagram({self.name!r}, rho_max={self.rho_max:g}, "
            f"rho_T={self.rho_t:.6g}, Q_max={self.q_max:.6g})"
        )


# -- the thesis's diagrams -------------------------------------------------
def thesis_coefficients(rho_t: float = 6.0) -> Array:
    """c1..c5 of the quartic in (6.10), highest power first.

    Five conditions: Q and Q' continuous with rho^4 at rho = 1 (Q = 1, Q' = 4)
    and with (15 - rho)^2 at rho = 10 (Q = 25, Q' = -10), and Q'(rho_T) = 0.

    Examples
    --------

    Parameters
    ----------
    rho_t : float
        Where the diagram has its maximum.

    Returns
    -------
    numpy.ndarray
        The five coefficients.

    >>> np.round(thesis_coefficients(6.0), 6)
    array([  0.115432,  -2.679424,  17.80679 , -24.037037,   9.794239])
    """
    rt = float(rho_t)
    a = np.array(
        [
            [1.0, 1.0, 1.0, 1.0, 1.0],
            [4.0, 3.0, 2.0, 1.0, 0.0],
            [1e4, 1e3, 1e2, 10.0, 1.0],
            [4e3, 3e2, 20.0, 1.0, 0.0],
            [4 * rt**3, 3 * rt**2, 2 * rt, 1.0, 0.0],
        ]
    )
    return np.linalg.solve(a, np.array([1.0, 4.0, 25.0, -10.0, 0.0]))


def thesis_piecewise(rho_t: float = 6.0) -> FundamentalDiagram:
    """The thesis's piecewise diagram (6.10), rho_max = 15, maximum at ``rho_t``.

    ``rho^4`` on [0, 1], a quartic on [1, 10], ``(15 - rho)^2`` on [10, 15].
    Not every rho_T gives a valid diagram: for rho_T between about 1.5 and 5
    the quartic has two maxima (docs/theory/continuum.md §5); those are refused.

    Examples
    --------

    Parameters
    ----------
    rho_t : float
        Where the diagram has its maximum.

    Returns
    -------
    FundamentalDiagram
        The closed, two-branch diagram.

    Raises
    ------
    DiagramError
        A ``rho_t`` whose quartic has two maxima or a negative flux.

    >>> d = thesis_piecewise(6.0)
    >>> round(d.q_max, 2), [round(p, 2) for p in d.inflexions]
    (77.46, [2.98, 8.63])
    """
    if not (1.0 < rho_t < 10.0):
        raise DiagramError(f"rho_t = {rho_t!r} is not allowed: the maximum must lie in (1, 10)")
    c = thesis_coefficients(rho_t)
    dc, d2c = np.polyder(c, 1), np.polyder(c, 2)
    rm = 15.0

    def pick(r: Array, low: Array, mid: Array, high: Array) -> Array:
        return np.where(r <= 1.0, low, np.where(r <= 10.0, mid, high))

    def q(r: Array) -> Array:
        return pick(r, r**4, np.asarray(np.polyval(c, r), dtype=float), (rm - r) ** 2)

    def dq(r: Array) -> Array:
        return pick(r, 4 * r**3, np.polyval(dc, r), -2 * (rm - r))

    def d2q(r: Array) -> Array:
        return pick(r, 12 * r**2, np.polyval(d2c, r), 2.0 + 0 * r)

    try:
        return FundamentalDiagram(q, dq, d2q, rm, f"thesis (6.10), rho_T={rho_t:g}", kind="thesis")
    except DiagramError as err:
        raise DiagramError(f"rho_t = {rho_t!r} gives an invalid diagram (6.10): {err}") from None


def gamma(gamma_: float = 1.0, check_max: float = 40.0) -> FundamentalDiagram:
    """(6.11): ``Q = gamma rho^(3/2) exp(-rho)``, one branch, no jamming density.

    Examples
    --------

    Parameters
    ----------
    gamma_ : float
        The factor ``gamma``.
    check_max : float
        Where the checks of the diagram stop.

    Returns
    -------
    FundamentalDiagram
        The open, one-branch diagram.

    >>> d = gamma()
    >>> round(d.rho_t, 9), d.closed
    (1.5, False)
    """
    if not (gamma_ > 0):
        raise DiagramError(f"gamma = {gamma_!r} is not allowed: must be > 0")
    g = float(gamma_)

    def q(r: Array) -> Array:
        return g * r**1.5 * np.exp(-r)

    def dq(r: Array) -> Array:
        return g * np.sqrt(r) * np.exp(-r) * (1.5 - r)

    def d2q(r: Array) -> Array:
        s = np.sqrt(np.maximum(r, 1e-300))
        return g * np.exp(-r) * (0.75 / s - 3.0 * s + r * s)

    return FundamentalDiagram(
        q, dq, d2q, math.inf, f"gamma (6.11), gamma={g:g}", check_max, "gamma"
    )


def circle(rho_max: float = 2.0) -> FundamentalDiagram:
    """The circular diagram (7.98-7.99): ``rho = a(1 + cos t), q = a sin t``.

    ``Q = sqrt(a^2 - (rho - a)^2)`` with ``a = rho_max / 2``; concave, with
    ``Q ~ rho^(1/2)`` at both cusps as the viscous model needs (ch. 7.1).

    Parameters
    ----------
    rho_max : float
        The jamming density.

    Returns
    -------
    FundamentalDiagram
        The closed, two-branch diagram.
    """
    a = 0.5 * float(rho_max)

    def q(r: Array) -> Array:
        return np.sqrt(np.maximum(a * a - (r - a) ** 2, 0.0))

    def dq(r: Array) -> Array:
        with np.errstate(divide="ignore", invalid="ignore"):
            root = np.sqrt(np.maximum(a * a - (r - a) ** 2, 0.0))
            return np.where(root > 0, (a - r) / root, np.copysign(np.inf, a - r))

    def d2q(r: Array) -> Array:
        with np.errstate(divide="ignore"):
            root = np.sqrt(np.maximum(a * a - (r - a) ** 2, 0.0))
            return -(a * a) / root**3

    return FundamentalDiagram(
        q, dq, d2q, float(rho_max), f"circle, rho_max={rho_max:g}", kind="circle"
    )


# -- user diagrams -----------------------------------------------------------
def from_formula(
    q: Curve,
    rho_max: float,
    dq: Curve | None = None,
    d2q: Curve | None = None,
    name: str = "formula",
    check_max: float | None = None,
) -> FundamentalDiagram:
    """A diagram from a vectorised formula for Q; derivatives by scipy if not given.

    Examples
    --------

    Parameters
    ----------
    q : callable
        ``Q(rho)`` on arrays.
    rho_max : float
        The jamming density (``Q = 0`` there), or the end of the range.
    dq, d2q : callable or None
        ``Q'`` and ``Q''``; None for numerical ones.
    name : str
        The diagram's name.
    check_max : float or None
        For a diagram with no jamming density: where the checks stop.

    Returns
    -------
    FundamentalDiagram
        The diagram.

    Raises
    ------
    DiagramError
        A formula that is not finite, negative, or has more than one maximum.

    >>> d = from_formula(lambda r: r * (4.0 - r), 4.0)
    >>> round(d.rho_t, 9), round(float(d.dq(np.array([1.0]))[0]), 6)
    (2.0, 2.0)
    """
    top = rho_max if math.isfinite(rho_max) else check_max

    def _derivative(f: Curve) -> Curve:
        def df(r: Array) -> Array:
            r = np.asarray(r, dtype=float)
            # one-sided at the ends so the formula is never evaluated outside the range
            direction = np.where(r <= 0.0, 1, np.where(r >= (top or np.inf), -1, 0))
            h = 1e-3 * (top or 1.0)
            res = differentiate.derivative(
                f, r, initial_step=h, step_direction=direction, tolerances={"rtol": 1e-10}
            )
            return np.asarray(res.df, dtype=float)

        return df

    dq_ = dq if dq is not None else _derivative(q)
    d2q_ = d2q if d2q is not None else _derivative(dq_)
    return FundamentalDiagram(q, dq_, d2q_, rho_max, name, check_max, "formula")


def from_table(rho: ArrayLike, q: ArrayLike, name: str = "table") -> FundamentalDiagram:
    """A diagram through tabulated points ``(rho, q)``: shape-preserving cubic (PCHIP).

    ``rho`` must start at 0 and increase strictly; its last value is rho_max.
    PCHIP keeps the data's monotone pieces monotone, so a table with one
    maximum gives a curve with one maximum (no spline overshoot).

    Examples
    --------

    Parameters
    ----------
    rho : array_like
        Densities, from 0, strictly increasing.
    q : array_like
        The flux at each, 0 at both ends for a closed diagram.
    name : str
        The diagram's name.

    Returns
    -------
    FundamentalDiagram
        The diagram.

    Raises
    ------
    DiagramError
        A table out of order, negative, or with more than one maximum.

    >>> d = from_table([0, 1, 2, 3, 4], [0, 3, 4, 3, 0])
    >>> round(d.rho_t, 6), round(d.q_max, 6), d.closed
    (2.0, 4.0, True)
    """
    r = np.asarray(rho, dtype=float)
    v = np.asarray(q, dtype=float)
    if r.ndim != 1 or r.shape != v.shape or r.size < 3:
        raise DiagramError(
            f"table shapes rho {r.shape} and q {v.shape} are not allowed: "
            "two 1-D arrays of the same length >= 3"
        )
    if not (np.all(np.isfinite(r)) and np.all(np.isfinite(v))):
        raise DiagramError("table is not allowed: rho and q must be finite numbers")
    if r[0] != 0.0 or np.any(np.diff(r) <= 0):
        raise DiagramError(
            f"table rho = {r.tolist()!r} is not allowed: must start at 0 and increase strictly"
        )
    f = PchipInterpolator(r, v)
    f1, f2 = f.derivative(1), f.derivative(2)

    def wrap(g: PchipInterpolator) -> Curve:
        return lambda x: g(np.clip(x, r[0], r[-1]))

    return FundamentalDiagram(wrap(f), wrap(f1), wrap(f2), float(r[-1]), name, kind="table")


def read_table(path: Path) -> FundamentalDiagram:
    """Read a diagram table from a CSV file with a header ``rho,q``.

    Parameters
    ----------
    path : pathlib.Path
        The CSV file.

    Returns
    -------
    FundamentalDiagram
        The diagram through its rows.

    Raises
    ------
    DiagramError
        A file that cannot be read, or a table refused.
    """
    try:
        data = np.genfromtxt(path, delimiter=",", names=True, dtype=float)
    except (OSError, ValueError) as err:
        raise DiagramError(f"diagram file {str(path)!r} could not be read: {err}") from None
    names = data.dtype.names or ()
    if "rho" not in names or "q" not in names:
        raise DiagramError(
            f"diagram file {str(path)!r} has columns {list(names)!r}: needs a header 'rho,q'"
        )
    return from_table(np.atleast_1d(data["rho"]), np.atleast_1d(data["q"]), name=Path(path).name)


DIAGRAM_KINDS = ("thesis", "gamma", "circle")


def named(kind: str, rho_max: float | None = None, rho_t: float = 6.0) -> FundamentalDiagram:
    """A built-in diagram by name, or a CSV table for any other value (a file path).

    Parameters
    ----------
    kind : str
        ``"thesis"``, ``"circle"``, ``"gamma"``, or the path of a CSV table.
    rho_max : float or None
        The jamming density of the circle (the thesis's is 15); None for the default.
    rho_t : float
        The maximum of the thesis's diagram.

    Returns
    -------
    FundamentalDiagram
        The diagram.

    Raises
    ------
    DiagramError
        An unknown name that is no CSV file either, or a ``rho_max`` the thesis's
        diagram does not have.
    """
    if kind == "thesis":
        if rho_max not in (None, 15.0):
            raise DiagramError(
                f"rho_max = {rho_max!r} is not allowed for the thesis diagram: it is 15"
            )
        return thesis_piecewise(rho_t)
    if kind == "gamma":
        return gamma()
    if kind == "circle":
        return circle(2.0 if rho_max is None else rho_max)
    path = Path(kind)
    if path.suffix.lower() == ".csv" and path.exists():
        return read_table(path)
    raise DiagramError(
        f"diagram = {kind!r} is not allowed: one of {', '.join(DIAGRAM_KINDS)} "
        "or an existing CSV file with columns rho,q"
    )


__all__ = [
    "FundamentalDiagram",
    "circle",
    "from_formula",
    "from_table",
    "gamma",
    "named",
    "read_table",
    "thesis_coefficients",
    "thesis_piecewise",
]
