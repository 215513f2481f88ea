"""The thesis's own schemes, kept as the reference users know: its non-conservative
implicit upwind scheme (6.3-6.9), and its two-way scheme for the circle (7.100)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.linalg import solve_banded

from ..errors import ContinuumError, bad
from .grid import Dirichlet, State, Wall
from .problem import Array, Problem, Scheme


# -- the thesis's scheme -------------------------------------------------------
def _upwind_matrix(c: Array, dx: float, dt: float, nu: float) -> tuple[Array, Array, Array]:
    """Banded M of (6.6): lower (6.7), diagonal (6.8), upper (6.9), upwind by sign(c).

    Interior rows are the thesis's uniform ones. The boundary values sit on
    the end faces, half a station from the first and last centres, so those
    two rows use the same differences on the uneven spacing (dx/2, dx).
    """
    n = c.size
    hl = np.full(n, dx)
    hr = np.full(n, dx)
    hl[0] = hr[-1] = 0.5 * dx
    pos = c > 0
    kl = 2 * nu / (hl * (hl + hr))
    kr = 2 * nu / (hr * (hl + hr))
    lower = np.where(pos, -c / hl, 0.0) - kl
    upper = np.where(pos, 0.0, c / hr) - kr
    diag = 1.0 / dt + np.where(pos, c / hl, -c / hr) + kl + kr
    ab = np.zeros((3, n))
    ab[0, 1:] = upper[:-1]
    ab[1] = diag
    ab[2, :-1] = lower[1:]
    return ab, lower, upper


@dataclass(frozen=True, kw_only=True)
class ThesisScheme(Scheme):
    """The thesis's non-conservative scheme, exactly as (6.3-6.9).

    Stations are the cell centres; the boundary values sit on the end faces
    (Dirichlet; a wall is rho = rho_max there). One branch only, as in the
    thesis (6.3.3). Implicit, so ``dt`` may be fixed (the thesis took it well
    below dx); otherwise it follows ``cfl``.
    """

    cfl: float = 0.9
    dt: float | None = None
    name: str = "thesis"
    explicit = False

    def __post_init__(self) -> None:
        if not (self.cfl > 0 and math.isfinite(self.cfl)):
            raise bad("scheme.cfl", self.cfl, "a positive number")

    def _ends(self, problem: Problem) -> tuple[float, float]:
        out = []
        for side in ("left", "right"):
            bc = getattr(problem, side)
            if isinstance(bc, Dirichlet):
                out.append(bc.rho)
            elif isinstance(bc, Wall):
                out.append(problem.diagram.rho_max)
            else:
                raise ContinuumError(
                    f"{side} boundary = {bc!r} is not allowed for the thesis scheme: "
                    "Dirichlet or Wall (it has no flux form)"
                )
        return out[0], out[1]

    def prepare(self, problem: Problem, state: State) -> State:
        if np.unique(state.branch).size != 1:
            raise ContinuumError(
                "the thesis scheme solves one branch only (thesis 6.3.3): give every cell "
                "the same branch, or use the godunov scheme"
            )
        self._ends(problem)
        return state

    def max_dt(self, problem: Problem, state: State) -> float:
        if self.dt is not None:
            return self.dt
        s = float(np.max(np.abs(problem.diagram.dq(state.rho))))
        return math.inf if s == 0 else self.cfl * problem.grid.dx / s

    def step(self, problem: Problem, state: State, dt: float) -> tuple[State, float]:
        d, dx, nu = problem.diagram, problem.grid.dx, problem.nu
        s = int(state.branch[0])
        rl, rr = self._ends(problem)
        c = s * d.dq(state.rho)  # thesis (6.4): c at the known level
        ab, lower, upper = _upwind_matrix(c, dx, dt, nu)
        rhs = state.rho / dt
        rhs[0] -= lower[0] * rl
        rhs[-1] -= upper[-1] * rr
        new = solve_banded((1, 1), ab, rhs, check_finite=False)
        # what a conservative balance would credit: boundary q - nu rho_x
        ql = s * float(d.q(np.array([rl]))[0]) - nu * (new[0] - rl) / (0.5 * dx)
        qr = s * float(d.q(np.array([rr]))[0]) - nu * (rr - new[-1]) / (0.5 * dx)
        return State(new, state.branch, state.t + dt), dt * (ql - qr)


# -- the thesis's polar scheme (two-way flow, circle) --------------------------
@dataclass(frozen=True, kw_only=True)
class PolarScheme(Scheme):
    """The thesis's two-way scheme for the circular diagram (7.98-7.101).

    Solves ``theta_t - cot(theta) theta_x = nu theta_xx + nu cot(theta) theta_x^2``
    with cot and theta_x^2 at the known level, upwinding by the sign of
    ``-cot(theta)``, one tridiagonal solve per step. rho = a(1 + cos theta),
    branch = sign(sin theta). Walls are theta = 2 pi m (rho = rho_max).
    Branch switches need theta_x = -1/nu where sin theta = 0 (7.101); the
    initial state must satisfy it. Not conservative.
    """

    cfl: float = 0.5
    dt: float | None = None
    name: str = "polar"
    explicit = False

    def prepare(self, problem: Problem, state: State) -> State:
        if problem.diagram.kind != "circle":
            raise ContinuumError(
                f"diagram = {problem.diagram.name!r} is not allowed for the polar scheme: "
                "it needs the circle (7.98-7.99)"
            )
        if problem.nu <= 0:
            raise bad("nu", problem.nu, "> 0 for the polar scheme")
        a = 0.5 * problem.diagram.rho_max
        cos = np.clip(state.rho / a - 1.0, -1.0, 1.0)
        theta = np.unwrap(state.branch * np.arccos(cos))
        # (7.101): where sin(theta) changes sign inside the chute, theta_x = -1/nu
        k = np.flatnonzero(np.diff(np.floor(theta / math.pi)) != 0)
        if k.size:
            slope = (theta[k + 1] - theta[k]) / problem.grid.dx
            worst = float(np.max(np.abs(slope * problem.nu + 1.0)))
            if worst > 0.2:
                x = problem.grid.centres[k[int(np.argmax(np.abs(slope * problem.nu + 1.0)))]]
                raise ContinuumError(
                    f"initial state is not allowed for the polar scheme: at the branch switch "
                    f"near x = {x:.6g}, nu * theta_x = {worst - 1.0:+.3g} - 1 differs from -1 "
                    "(7.101 needs theta_x = -1/nu where the density reaches 0 or rho_max)"
                )
        out = state.copy()
        out.extra["theta"] = theta
        return out

    def _wall_theta(self, problem: Problem, side: str, inner: float) -> float:
        bc = getattr(problem, side)
        a = 0.5 * problem.diagram.rho_max
        if isinstance(bc, Wall):
            return 2 * math.pi * round(inner / (2 * math.pi))
        if isinstance(bc, Dirichlet):
            base = bc.branch * math.acos(max(-1.0, min(1.0, bc.rho / a - 1.0)))
            return base + 2 * math.pi * round((inner - base) / (2 * math.pi))
        raise ContinuumError(f"{side} boundary = {bc!r} is not allowed for the polar scheme")

    def max_dt(self, problem: Problem, state: State) -> float:
        if self.dt is not None:
            return self.dt
        th = state.extra["theta"]
        s = float(np.max(np.abs(np.cos(th) / np.sin(th))))
        return math.inf if s == 0 else self.cfl * problem.grid.dx / s

    def step(self, problem: Problem, state: State, dt: float) -> tuple[State, float]:
        th = state.extra["theta"]
        dx, nu = problem.grid.dx, problem.nu
        tl = self._wall_theta(problem, "left", float(th[0]))
        tr = self._wall_theta(problem, "right", float(th[-1]))
        cot = np.cos(th) / np.sin(th)
        tx = np.gradient(th, dx)
        tx[0] = (th[1] - tl) / (1.5 * dx)
        tx[-1] = (tr - th[-2]) / (1.5 * dx)
        ab, lower, upper = _upwind_matrix(-cot, dx, dt, nu)
        rhs = th / dt + nu * cot * tx**2
        rhs[0] -= lower[0] * tl
        rhs[-1] -= upper[-1] * tr
        new = solve_banded((1, 1), ab, rhs, check_finite=False)
        a = 0.5 * problem.diagram.rho_max
        rho = a * (1.0 + np.cos(new))
        branch = np.where(np.sin(new) >= 0, 1, -1).astype(np.int8)
        out = State(rho, branch, state.t + dt, {"theta": new})
        return out, 0.0
