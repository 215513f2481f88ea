"""When and what to keep: march a problem to its output times.

:func:`march` takes CFL-controlled steps (shortened to land on each output
time), retries a step whose Courant number turned out too large with half the
step, and checks every new state: NaN, or a density outside [0, rho_max] by
more than round-off, raises :class:`~continuum.errors.StateError` naming the
time and the place. Mass and the mass that entered through the ends are kept
at every output time, so conservation is checked, not assumed.
"""

from __future__ import annotations

import math
import time as _time
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import CFLError, ContinuumError, StateError
from ..loop import advance, wave_reached
from .grid import State
from .schemes import Problem, Scheme

Array = NDArray[np.float64]

#: Densities this far (relative to rho_max, or to the largest density of an open
#: diagram) outside the allowed range are round-off and are clipped.
ROUNDOFF = 1e-10
MAX_HALVINGS = 30


@dataclass(frozen=True)
class MarchResult:
    """Profiles at the output times.

    ``rho`` and ``branch`` have shape (len(times), cells); ``mass[k]`` is the
    integral of rho at ``times[k]``, ``mass0`` that of the initial state and
    ``entered[k]`` the mass that came in through the ends since t0 (so
    ``mass - mass0 - entered`` is the scheme's conservation error).
    """

    times: Array
    x: Array
    rho: Array
    branch: NDArray[np.int8]
    mass: Array
    mass0: float
    entered: Array
    steps: int
    retries: int
    wall_s: float
    scheme: str

    @property
    def mass_error(self) -> Array:
        """Relative conservation error at each output time."""
        scale = max(abs(self.mass0), float(np.max(np.abs(self.mass))), 1e-300)
        return (self.mass - self.mass0 - self.entered) / scale


def initial_state(problem: Problem, rho: ArrayLike, branch: ArrayLike | int = 1) -> State:
    """Check and package an initial condition: densities in range, labels +-1.

    Parameters
    ----------
    problem : Problem
        The problem.
    rho : array_like
        The density of each cell.
    branch : array_like or int
        Each cell's branch, +1 or -1, or one for all.

    Returns
    -------
    State
        The state at ``t = 0``.

    Raises
    ------
    ContinuumError
        A shape that does not fit the grid, a density out of range, or a label that is
        not +-1.
    """
    n = problem.grid.cells
    r = np.broadcast_to(np.asarray(rho, dtype=float), (n,)).copy()
    problem.diagram.check_density(r, "initial rho")
    b = np.broadcast_to(np.asarray(branch), (n,)).astype(np.int8)
    if not np.all((b == 1) | (b == -1)):
        raise ContinuumError("initial branch labels must all be +1 or -1")
    return State(r, b.copy(), 0.0)


def check_state(problem: Problem, st: State) -> tuple[State, bool]:
    """Raise on NaN or densities out of range beyond round-off; clip round-off.

    Returns the state and whether clipping changed it.

    Parameters
    ----------
    problem : Problem
        The problem (its diagram's density range).
    st : State
        The state to check.

    Returns
    -------
    tuple of (State, bool)
        The state and whether clipping changed it.

    Raises
    ------
    StateError
        A density that is not finite, or out of range beyond round-off.
    """
    rho = st.rho
    top = problem.diagram.rho_max
    scale = top if math.isfinite(top) else max(float(np.max(np.abs(rho))), 1.0)
    tol = ROUNDOFF * scale
    x = problem.grid.centres
    bad = ~np.isfinite(rho)
    if bad.any():
        i = int(np.flatnonzero(bad)[0])
        raise StateError(f"density became NaN/inf at t = {st.t:.6g}, x = {x[i]:.6g}")
    low, high = rho < -tol, rho > top + tol
    if low.any() or high.any():
        i = int(np.flatnonzero(low | high)[0])
        raise StateError(
            f"density {rho[i]:.6g} left [0, {top:g}] at t = {st.t:.6g}, x = {x[i]:.6g}: "
            "the scheme is unstable here (lower the CFL number or refine the grid)"
        )
    if rho.min() < 0.0 or rho.max() > top:
        st.rho = np.clip(rho, 0.0, top)
        return st, True
    return st, False


def march(
    problem: Problem,
    scheme: Scheme,
    state: State,
    times: Sequence[float],
    dt_max: float | None = None,
    progress: Callable[[float, float], None] | None = None,
) -> MarchResult:
    """March ``state`` to each of ``times`` (increasing, >= state.t) with ``scheme``.

    Examples
    --------
    A closed box conserves mass to round-off:

    Parameters
    ----------
    problem : Problem
        The problem.
    scheme : Scheme
        The scheme.
    state : State
        The initial state.
    times : sequence of float
        The output times.
    dt_max : float or None
        The longest step; None for the scheme's CFL step alone.
    progress : callable or None
        Told ``(t, t_end)`` as the march goes.

    Returns
    -------
    MarchResult
        The profiles at the output times, and the mass balance.

    Raises
    ------
    ContinuumError
        Times out of order or a ``dt_max`` refused.
    StateError
        A state that breaks its checks on the way.

    >>> from continuum.wave.diagrams import thesis_piecewise
    >>> from continuum.wave.grid import Grid, Wall
    >>> from continuum.wave.schemes import GodunovScheme
    >>> p = Problem(thesis_piecewise(), Grid(x_left=0, x_right=1, cells=50), 1e-3, Wall(), Wall())
    >>> s0 = initial_state(p, 5 + 4 * np.sin(6 * p.grid.centres))
    >>> res = march(p, GodunovScheme(), s0, [0.0, 0.01])
    >>> bool(abs(res.mass_error[-1]) < 1e-12)
    True
    """
    out_t = np.asarray(times, dtype=float)
    if out_t.ndim != 1 or out_t.size == 0 or np.any(np.diff(out_t) < 0) or out_t[0] < state.t:
        raise ContinuumError(
            f"times = {list(out_t)!r} is not allowed: an increasing list starting at or after "
            f"t0 = {state.t}"
        )
    if dt_max is not None and not (dt_max > 0):
        raise ContinuumError(f"dt_max = {dt_max!r} is not allowed: must be > 0")
    dx = problem.grid.dx
    st = scheme.prepare(problem, state.copy())
    mass0 = float(np.sum(st.rho) * dx)
    t0 = _time.perf_counter()
    stepper = _Stepper(problem, scheme, dt_max, progress, float(out_t[-1]))

    def keep(s: State) -> tuple[Array, NDArray[np.int8], float, float]:
        return s.rho.copy(), s.branch.copy(), float(np.sum(s.rho) * dx), stepper.total_in

    kept = [k for _, k in advance(st, st.t, [float(x) for x in out_t], stepper.step, keep,
                                  wave_reached)]  # fmt: skip
    rhos, brs, mass, entered = zip(*kept, strict=True)
    steps, retries = stepper.steps, stepper.retries
    return MarchResult(
        times=out_t,
        x=problem.grid.centres,
        rho=np.array(rhos),
        branch=np.array(brs, dtype=np.int8),
        mass=np.array(mass),
        mass0=mass0,
        entered=np.array(entered),
        steps=steps,
        retries=retries,
        wall_s=_time.perf_counter() - t0,
        scheme=scheme.name,
    )


class _Stepper:
    """One step of :func:`march` for :func:`continuum.loop.advance`: CFL-limited and
    shortened to land on the output time; retried at half the length while the new
    state's Courant number is above 1; the new state checked (NaN, range)."""

    def __init__(
        self, problem: Problem, scheme: Scheme, dt_max: float | None,
        progress: Callable[[float, float], None] | None, t_end: float,
    ) -> None:  # fmt: skip
        self.problem, self.scheme, self.dt_max = problem, scheme, dt_max
        self.progress, self.t_end = progress, t_end
        self.known: float | None = None  # max_dt of the state, when the last step found it
        self.total_in = 0.0
        self.steps = self.retries = 0

    def step(self, st: State, t: float, target: float) -> tuple[State, float]:
        problem, scheme = self.problem, self.scheme
        allowed = scheme.max_dt(problem, st) if self.known is None else self.known
        dt = min(allowed, target - st.t, self.dt_max or math.inf)
        self.known = None
        for _ in range(MAX_HALVINGS):
            new, came = scheme.step(problem, st, dt)
            if not scheme.explicit:
                break
            # the step is accepted if the new state's Courant number is within 1
            new_allowed = scheme.max_dt(problem, new)
            limit = new_allowed / scheme.cfl
            if dt <= limit * (1 + 1e-12) or not math.isfinite(limit):
                break
            dt *= 0.5
            self.retries += 1
        else:
            raise CFLError(
                f"at t = {st.t:.6g} no step down to dt = {dt:.3g} kept the Courant number "
                f"below 1 (dx = {problem.grid.dx:.3g})"
            )
        st, clipped = check_state(problem, new)
        if scheme.explicit and not clipped:
            self.known = new_allowed  # the accepted state is the one just measured
        if abs(target - st.t) < 1e-12 * max(1.0, abs(target)):
            st.t = float(target)
        self.total_in += came
        self.steps += 1
        if self.progress is not None:
            self.progress(st.t, self.t_end)
        return st, st.t


__all__ = [
    "MarchResult",
    "check_state",
    "initial_state",
    "march",
]
