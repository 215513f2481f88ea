"""Exact entropy solutions of the Riemann problem, on one branch or across both.

On one branch with flux ``f = s Q`` (s = +1 upper, -1 lower) the entropy
solution of ``rho_t + f(rho)_x = 0`` with states ``l | r`` follows the convex
hull construction (Oleinik; thesis 5.21-5.23): for ``l < r`` the lower convex
envelope of f on [l, r], for ``l > r`` the upper concave envelope on [r, l].
Where the envelope follows f the solution is a fan (rho(x/t) with f'(rho) = x/t);
where it is a chord it is a shock with the Rankine-Hugoniot speed (5.13).
Tangent points of the chords are solved for (brentq, or a 2x2 root for a chord
tangent at both ends), never placed by hand.

Across branches (both states away from the cusps):

* clashing, left state on the upper branch (moving right) and right state on
  the lower (moving left): the solution passes through the jamming cusp,
  ``R+(l, rho_max)`` then ``R-(rho_max, r)`` (thesis 5.1.2-5.1.3, Figs. 5.10-5.15);
* separating, left on the lower and right on the upper branch: through the
  empty cusp, ``R-(l, 0)`` then ``R+(0, r)`` (Figs. 5.6-5.9, 5.16-5.18).

The first half's speeds are <= 0 and the second's >= 0, so the halves always
fit together; fans meeting at the cusp with equal speed are reported as one fan
through the cusp, otherwise the cusp state (a jam or a void) fills the gap. A
state exactly at a cusp belongs to both branches: it is put on the other
state's branch, the solution that switches branch least.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy import optimize
from scipy.optimize import elementwise

from ..errors import ContinuumError
from .diagrams import FundamentalDiagram
from .problem import CUSP_TOL

Array = NDArray[np.float64]

#: Samples of the flux used to locate the hull before its corners are refined.
HULL_SAMPLES = 4097


class RiemannState(NamedTuple):
    """A density and its branch (+1 moving right, -1 moving left)."""

    rho: float
    branch: int

    def label(self) -> str:
        """The state as ``chute riemann`` takes it, e.g. ``"2.5+"``.

        Returns
        -------
        str
            The density and the branch's sign.
        """
        return f"{self.rho:g}{'+' if self.branch > 0 else '-'}"


@dataclass(frozen=True)
class Wave:
    """One wave of a Riemann solution, left to right.

    ``kind`` is ``"shock"`` (``speed`` set) or ``"fan"`` (``speeds = (min, max)``).
    ``through`` names the cusp a branch-switching fan passes ("rho_max" or "zero").
    """

    kind: str
    left: RiemannState
    right: RiemannState
    speed: float | None = None
    speeds: tuple[float, float] | None = None
    through: str | None = None

    @property
    def speed_range(self) -> tuple[float, float]:
        """(slowest, fastest) speed: equal for a shock."""
        if self.speeds is not None:
            return self.speeds
        assert self.speed is not None  # a shock always has its speed (internal invariant)
        return (self.speed, self.speed)

    def to_dict(self) -> dict[str, object]:
        """The wave as ``chute riemann --json`` prints it.

        Returns
        -------
        dict
            Its kind, and its speed or the speeds of its ends.
        """
        out: dict[str, object] = {"kind": self.kind}
        if self.speed is not None:
            out["speed"] = _finite_or_str(self.speed)
        if self.speeds is not None:
            out["speeds"] = [_finite_or_str(s) for s in self.speeds]
        out["left"] = {"rho": self.left.rho, "branch": "+" if self.left.branch > 0 else "-"}
        out["right"] = {"rho": self.right.rho, "branch": "+" if self.right.branch > 0 else "-"}
        if self.through is not None:
            out["through"] = self.through
        return out


def _finite_or_str(x: float) -> float | str:
    return x if math.isfinite(x) else ("inf" if x > 0 else "-inf")


@dataclass(frozen=True)
class _Piece:
    """A single-branch piece used to evaluate rho(x/t): fan or shock."""

    kind: str
    branch: int
    rho_a: float  # left end (in x)
    rho_b: float  # right end
    s_a: float  # speed at the left end (= s_b for a shock)
    s_b: float


@dataclass(frozen=True)
class RiemannSolution:
    """The exact self-similar solution rho(x/t) of one Riemann problem."""

    diagram: FundamentalDiagram
    left: RiemannState
    right: RiemannState
    waves: tuple[Wave, ...]
    pieces: tuple[_Piece, ...]

    def density(self, xi: ArrayLike) -> tuple[Array, NDArray[np.int8]]:
        """Density and branch at similarity coordinates ``xi = x / t``.

        Parameters
        ----------
        xi : array_like
            Similarity coordinates.

        Returns
        -------
        tuple of numpy.ndarray
            The density and the branch at each.
        """
        x = np.asarray(xi, dtype=float)
        rho = np.full(x.shape, self.left.rho)
        br = np.full(x.shape, self.left.branch, dtype=np.int8)
        for p in self.pieces:
            if p.kind == "shock":
                right = x > p.s_a
                rho[right] = p.rho_b
                br[right] = p.branch
                continue
            inside = (x > p.s_a) & (x < p.s_b)
            rho[x >= p.s_b] = p.rho_b
            br[x >= p.s_b] = p.branch
            if inside.any():
                rho[inside] = self._invert(p, x[inside])
                br[inside] = p.branch
        # states after the last piece are the right state
        if self.pieces:
            last = self.pieces[-1]
            beyond = x > (last.s_b if last.kind == "fan" else last.s_a)
            rho[beyond] = self.right.rho
            br[beyond] = self.right.branch
        return rho, br

    def profile(self, x: ArrayLike, t: float, x0: float = 0.0) -> tuple[Array, NDArray[np.int8]]:
        """rho(x, t) for a jump at ``x0`` at t = 0.

        Parameters
        ----------
        x : array_like
            Positions.
        t : float
            The time, > 0.
        x0 : float
            Where the jump was.

        Returns
        -------
        tuple of numpy.ndarray
            The density and the branch at each position.
        """
        if not (t > 0):
            raise ContinuumError(f"t = {t!r} is not allowed: must be > 0")
        return self.density((np.asarray(x, dtype=float) - x0) / t)

    def flux(self, xi: ArrayLike) -> Array:
        """Signed flux at ``x / t`` (the Godunov flux is ``flux(0)``).

        Parameters
        ----------
        xi : array_like
            Similarity coordinates.

        Returns
        -------
        numpy.ndarray
            The signed flux at each.
        """
        rho, br = self.density(xi)
        return self.diagram.flux(rho, br)

    def _invert(self, p: _Piece, xi: Array) -> Array:
        lo, hi = min(p.rho_a, p.rho_b), max(p.rho_a, p.rho_b)
        d = self.diagram

        def g(r: Array, target: Array) -> Array:
            return p.branch * d.dq(r) - target

        res = elementwise.find_root(g, (np.full_like(xi, lo), np.full_like(xi, hi)), args=(xi,))
        return np.asarray(res.x, dtype=float)

    def to_dict(self) -> dict[str, object]:
        """The solution as ``chute riemann --json`` prints it.

        Returns
        -------
        dict
            The diagram's name, both states and every wave.
        """
        return {
            "diagram": self.diagram.name,
            "left": self.left.label(),
            "right": self.right.label(),
            "waves": [w.to_dict() for w in self.waves],
        }

    def verify(self, samples: int = 2001) -> list[str]:
        """Check every wave; return a list of problems (empty if none).

        Checks: states continuous from wave to wave, speeds non-decreasing,
        shock speeds equal to Rankine-Hugoniot (5.13), the Oleinik chord
        condition for every shock (5.21-5.23), fan end speeds equal to the
        wave speed of their end states.

        Parameters
        ----------
        samples : int
            Points sampled in each fan.

        Returns
        -------
        list of str
            The problems found.
        """
        d = self.diagram
        problems: list[str] = []
        prev = self.left
        last_speed = -math.inf
        for w in self.waves:
            if abs(w.left.rho - prev.rho) > 1e-9 * d.q_max:
                problems.append(f"{w.kind}: left state {w.left} does not follow {prev}")
            prev = w.right
            lo_s, hi_s = w.speed_range
            if lo_s < last_speed - 1e-9 * max(1.0, abs(last_speed)):
                problems.append(f"{w.kind} at speed {lo_s} is left of a faster wave")
            last_speed = hi_s
        if abs(prev.rho - self.right.rho) > 1e-9 * d.q_max:
            problems.append(f"the last wave ends at {prev}, not the right state {self.right}")
        for p in self.pieces:
            f = lambda r, b=p.branch: b * d.q(np.asarray(r, dtype=float))  # noqa: E731
            fa, fb = float(f(p.rho_a)), float(f(p.rho_b))
            if p.kind == "shock":
                u = (fb - fa) / (p.rho_b - p.rho_a)
                if abs(u - p.s_a) > 1e-9 * max(1.0, abs(u)):
                    problems.append(f"shock speed {p.s_a} != Rankine-Hugoniot {u}")
                r = np.linspace(p.rho_a, p.rho_b, samples)[1:-1]
                chord = fa + u * (r - p.rho_a)
                gap = f(r) - chord
                # l < r: chord below the curve; l > r: chord above (Oleinik)
                sign = 1.0 if p.rho_b > p.rho_a else -1.0
                worst = float(np.min(sign * gap)) if r.size else 0.0
                if worst < -1e-9 * d.q_max:
                    problems.append(
                        f"shock {p.rho_a:g}->{p.rho_b:g} violates the entropy condition by {worst}"
                    )
            else:
                ca, cb = p.branch * d.dq(np.array([p.rho_a, p.rho_b]))
                for got, want in ((p.s_a, ca), (p.s_b, cb)):
                    if math.isfinite(want) and abs(got - want) > 1e-7 * max(1.0, abs(want)):
                        problems.append(f"fan end speed {got} != wave speed {want}")
                if p.s_b < p.s_a:
                    problems.append(f"fan speeds decrease ({p.s_a} > {p.s_b})")
        return problems


# -- the hull construction ---------------------------------------------------
def _lower_hull(x: Array, y: Array) -> list[int]:
    """Indices of the lower convex hull of points sorted by x (Andrew's chain).

    Written out because Qhull (scipy.spatial.ConvexHull) rejects the collinear
    points a linear piece of a flux gives, and only the lower chain is needed.
    """
    hull: list[int] = []
    for i in range(x.size):
        while len(hull) >= 2:
            o, a = hull[-2], hull[-1]
            cross = (x[a] - x[o]) * (y[i] - y[o]) - (y[a] - y[o]) * (x[i] - x[o])
            if cross <= 0.0:
                hull.pop()
            else:
                break
        hull.append(i)
    return hull


def _segments(
    d: FundamentalDiagram, sign: float, lo: float, hi: float
) -> list[tuple[str, float, float]]:
    """Lower convex envelope of ``sign * Q`` on [lo, hi] as fan/shock segments."""

    def f(r: Array | float) -> Array:
        return sign * d.q(np.asarray(r, dtype=float))

    def fp(r: Array | float) -> Array:
        return sign * d.dq(np.asarray(r, dtype=float))

    x = np.linspace(lo, hi, HULL_SAMPLES)
    x = np.union1d(x, [p for p in d.inflexions if lo < p < hi])
    y = f(x)
    h = _lower_hull(x, y)
    raw: list[tuple[str, int, int]] = []
    for a, b in zip(h[:-1], h[1:], strict=True):
        kind = "fan" if b - a == 1 else "shock"
        if raw and raw[-1][0] == kind == "fan":
            raw[-1] = ("fan", raw[-1][1], b)
        else:
            raw.append((kind, a, b))
    # refine the chords' tangent points
    out: list[tuple[str, float, float]] = []
    ends = {0: lo, x.size - 1: hi}
    for kind, a, b in raw:
        if kind == "fan":
            out.append(("fan", float(x[a]), float(x[b])))
            continue
        ra, rb = ends.get(a), ends.get(b)
        ra, rb = _tangent_chord(f, fp, x, a, b, ra, rb)
        out.append(("shock", ra, rb))
    # fan ends follow the refined chord ends
    for i, (kind, a_, b_) in enumerate(out):
        if kind != "fan":
            continue
        a2 = out[i - 1][2] if i > 0 else a_
        b2 = out[i + 1][1] if i + 1 < len(out) else b_
        out[i] = ("fan", a2, b2)
    return [s for s in out if s[2] > s[1] or s[0] == "shock"]


def _tangent_chord(
    f, fp, x: Array, a: int, b: int, ra: float | None, rb: float | None
) -> tuple[float, float]:
    """Ends of a chord of the envelope: fixed where given, else tangent points."""

    def slope(p: float, q: float) -> float:
        if q == p:
            return float(fp(p))
        return float((f(q) - f(p)) / (q - p))

    lo_a, hi_a = x[max(a - 1, 0)], x[min(a + 1, x.size - 1)]
    lo_b, hi_b = x[max(b - 1, 0)], x[min(b + 1, x.size - 1)]
    if ra is not None and rb is not None:
        return ra, rb
    if ra is not None:  # tangent at the right end: f'(b) = slope(a, b)
        fixed_a = ra
        rb = _root1(lambda q: float(fp(q)) - slope(fixed_a, q), lo_b, hi_b, float(x[b]))
        return ra, rb
    if rb is not None:
        fixed_b = rb
        ra = _root1(lambda p: float(fp(p)) - slope(p, fixed_b), lo_a, hi_a, float(x[a]))
        return ra, rb

    def both(v: Array) -> list[float]:
        p, q = float(v[0]), float(v[1])
        s = slope(p, q)
        return [float(fp(p)) - s, float(fp(q)) - s]

    sol = optimize.root(both, [x[a], x[b]], method="hybr", options={"xtol": 1e-14})
    if sol.success and lo_a <= sol.x[0] <= hi_a and lo_b <= sol.x[1] <= hi_b:
        return float(sol.x[0]), float(sol.x[1])
    return float(x[a]), float(x[b])


def _root1(g: Callable[[float], float], lo: float, hi: float, guess: float) -> float:
    try:
        glo, ghi = g(lo), g(hi)
        if math.isfinite(glo) and math.isfinite(ghi) and glo * ghi <= 0:
            return float(optimize.brentq(g, lo, hi, xtol=1e-15, rtol=1e-15))
    except (ValueError, ZeroDivisionError):
        pass
    return guess


def _one_branch(d: FundamentalDiagram, rho_l: float, rho_r: float, branch: int) -> list[_Piece]:
    """Pieces of the single-branch solution, left to right."""
    if rho_l == rho_r:
        return []
    s = float(branch)
    if rho_l < rho_r:  # lower convex envelope of s Q, traversed upward
        segs = _segments(d, s, rho_l, rho_r)
        ordered = [(k, a, b) for k, a, b in segs]
    else:  # upper concave envelope of s Q = -(lower envelope of -s Q), traversed downward
        segs = _segments(d, -s, rho_r, rho_l)
        ordered = [(k, b, a) for k, a, b in reversed(segs)]
    pieces = []
    for kind, a, b in ordered:
        if kind == "shock":
            u = float((s * d.q(np.array([b]))[0] - s * d.q(np.array([a]))[0]) / (b - a))
            pieces.append(_Piece("shock", branch, a, b, u, u))
        else:
            ca, cb = (float(v) for v in s * d.dq(np.array([a, b])))
            pieces.append(_Piece("fan", branch, a, b, ca, cb))
    return pieces


def solve(
    diagram: FundamentalDiagram,
    left: RiemannState | tuple[float, int],
    right: RiemannState | tuple[float, int],
) -> RiemannSolution:
    """The exact entropy solution of the Riemann problem ``left | right``.

    Examples
    --------
    A clash of two jammed-ish states on the thesis diagram goes through rho_max
    as one fan (Q'(15) = 0 on both branches):

    Parameters
    ----------
    diagram : FundamentalDiagram
        The flux law.
    left, right : RiemannState or tuple of (float, int)
        The two states, each a density and a branch.

    Returns
    -------
    RiemannSolution
        The waves and the pieces between them.

    Raises
    ------
    ContinuumError
        A density out of the diagram's range, or a branch that is not +-1.

    >>> from continuum.wave.diagrams import thesis_piecewise
    >>> sol = solve(thesis_piecewise(6.0), (12.0, +1), (13.0, -1))
    >>> [w.kind for w in sol.waves], sol.waves[0].through
    (['fan'], 'rho_max')
    >>> sol.verify()
    []
    """
    d = diagram
    lt, rt = (
        RiemannState(float(left[0]), int(left[1])),
        RiemannState(float(right[0]), int(right[1])),
    )
    for name, st in (("left", lt), ("right", rt)):
        d.check_density(st.rho, f"{name} density")
        if st.branch not in (1, -1):
            raise ContinuumError(f"{name} branch = {st.branch!r} is not allowed: +1 or -1")
    # a density within CUSP_TOL of a cusp is at it, as in the schemes: near a cusp of
    # unbounded slope (the circle's) the hull of a sliver of density has no resolvable
    # waves (1e-10+ | 0+ gave 778 waves that failed their checks)
    cusp_tol = CUSP_TOL * (d.rho_max if math.isfinite(d.rho_max) else 1.0)
    lt, rt = (_snap(d, lt, cusp_tol), _snap(d, rt, cusp_tol))

    def at_cusp(st: RiemannState) -> bool:
        return st.rho <= cusp_tol or (math.isfinite(d.rho_max) and st.rho >= d.rho_max - cusp_tol)

    lb, rb = lt.branch, rt.branch
    if at_cusp(lt) and not at_cusp(rt):
        lb = rb
    elif at_cusp(rt) and not at_cusp(lt):
        rb = lb
    elif at_cusp(lt) and at_cusp(rt):
        rb = lb
    if lb == rb:
        pieces = _one_branch(d, lt.rho, rt.rho, lb)
        through = None
    else:
        if not d.closed and lb == 1:
            raise ContinuumError(
                f"a clash ({lt.label()} | {rt.label()}) needs a closed diagram; "
                f"{d.name!r} has no jamming density"
            )
        cusp = d.rho_max if lb == 1 else 0.0
        through = "rho_max" if lb == 1 else "zero"
        pieces = _one_branch(d, lt.rho, cusp, lb) + _one_branch(d, cusp, rt.rho, rb)
    waves = _waves(d, pieces, through)
    return RiemannSolution(
        d, RiemannState(lt.rho, lb), RiemannState(rt.rho, rb), tuple(waves), tuple(pieces)
    )


def _snap(d: FundamentalDiagram, st: RiemannState, tol: float) -> RiemannState:
    """The state with a density within ``tol`` of a cusp put on the cusp."""
    if st.rho <= tol:
        return RiemannState(0.0, st.branch)
    if math.isfinite(d.rho_max) and st.rho >= d.rho_max - tol:
        return RiemannState(float(d.rho_max), st.branch)
    return st


def _waves(d: FundamentalDiagram, pieces: list[_Piece], through: str | None) -> list[Wave]:
    waves: list[Wave] = []
    for p in pieces:
        a, b = RiemannState(p.rho_a, p.branch), RiemannState(p.rho_b, p.branch)
        if p.kind == "shock":
            waves.append(Wave("shock", a, b, speed=p.s_a))
            continue
        prev = waves[-1] if waves else None
        joins = (
            prev is not None
            and prev.kind == "fan"
            and prev.right.branch != p.branch
            and prev.speeds is not None
            and abs(prev.speeds[1] - p.s_a) <= 1e-9 * max(1.0, d.q_max)
        )
        if joins and prev is not None and prev.speeds is not None:
            waves[-1] = Wave("fan", prev.left, b, speeds=(prev.speeds[0], p.s_b), through=through)
        else:
            waves.append(Wave("fan", a, b, speeds=(p.s_a, p.s_b)))
    return waves


def parse_state(text: str) -> RiemannState:
    """Parse ``"2.5+"`` / ``"13-"`` / ``"4"`` (upper branch by default).

    Parameters
    ----------
    text : str
        A density, with ``+`` or ``-`` for its branch.

    Returns
    -------
    RiemannState
        The density and branch.

    Raises
    ------
    ContinuumError
        Text that is not a density with an optional branch.
    """
    t = text.strip()
    branch = 1
    if t.endswith(("+", "-")):
        branch = 1 if t[-1] == "+" else -1
        t = t[:-1]
    try:
        rho = float(t)
    except ValueError:
        raise ContinuumError(
            f"state = {text!r} is not allowed: a density with an optional branch sign, "
            "e.g. 2.5+ (moving right) or 13- (moving left)"
        ) from None
    return RiemannState(rho, branch)


__all__ = [
    "RiemannSolution",
    "RiemannState",
    "Wave",
    "parse_state",
    "solve",
]
