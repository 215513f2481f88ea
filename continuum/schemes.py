"""How: the numerical schemes for ``rho_t + q(rho)_x = nu rho_xx``.

Three schemes share one interface (``max_dt(state)``, ``step(state, dt)``):

* :class:`GodunovScheme`, conservative finite volumes: closed-form Godunov
  flux on each branch (exact at sonic points for a non-convex Q), MUSCL
  reconstruction for second order, SSP-RK2 in time, viscosity implicit by a
  banded solve (Strang splitting), and a branch label per cell for two-way flow.
* :class:`ThesisScheme`, the thesis's finite differences exactly (6.3-6.9):
  backward Euler, upwinding by the sign of c at the known level, one
  tridiagonal solve per step. Not conservative; kept as the reference users know.
* :class:`PolarScheme`, the thesis's two-way scheme for the circle (7.100),
  solving for the angle theta with the cot terms at the known level.

Two-branch model of :class:`GodunovScheme` (a modelling decision, stated):
each cell carries a label +1 (grains moving right, q = +Q) or -1. A face
between equal labels carries that branch's Godunov flux; a face between
opposite labels carries zero advective flux, which is the exact Riemann
solution's flux there (a clash passes through rho_max, a separation through 0,
both with q = 0 at x/t = 0; see :mod:`continuum.riemann`). A cell at a cusp
(within ``CUSP_TOL * rho_max`` of 0 or rho_max) belongs to both branches and
takes its neighbour's label at each face (an empty cell defers first: it holds
no grains; then a jammed one). Labels change only in cusp cells:
after a step, a cell that started it at a cusp takes the direction of the
grains that moved it, the sign of the sum of its two face fluxes (a jam
releasing to the left turns -1, one filling from the left turns +1).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol

import numpy as np
from numpy.typing import NDArray
from scipy.linalg import solve_banded

from .diagrams import FundamentalDiagram
from .errors import ContinuumError, bad
from .grid import Boundary, Dirichlet, Flux, Grid, State, Wall

Array = NDArray[np.float64]

#: A density within this fraction of rho_max of a cusp is at the cusp.
CUSP_TOL = 1e-6
LIMITERS = ("minmod", "mc")
DIFFUSION = ("backward-euler", "crank-nicolson")
TIME_STEPPING = ("hancock", "ssp-rk2")


@dataclass(frozen=True)
class Problem:
    """What is solved: diagram, grid, viscosity and the two boundary conditions."""

    diagram: FundamentalDiagram
    grid: Grid
    nu: float
    left: Boundary
    right: Boundary

    def __post_init__(self) -> None:
        if not (math.isfinite(self.nu) and self.nu >= 0):
            raise bad("nu", self.nu, "a finite viscosity >= 0")
        for side in ("left", "right"):
            bc = getattr(self, side)
            if isinstance(bc, Dirichlet):
                self.diagram.check_density(bc.rho, f"{side} boundary rho")


class Scheme(Protocol):
    """The interface the march drives."""

    @property
    def name(self) -> str: ...

    @property
    def cfl(self) -> float: ...

    @property
    def explicit(self) -> bool: ...

    def max_dt(self, problem: Problem, state: State) -> float: ...

    def step(self, problem: Problem, state: State, dt: float) -> tuple[State, float]:
        """Advance by dt; return the new state and the mass that entered (boundary flux)."""
        ...

    def prepare(self, problem: Problem, state: State) -> State:
        """Check the initial state suits the scheme; add scheme variables."""
        ...


# -- shared pieces -----------------------------------------------------------
def _ghost(bc: Boundary, inner: float, branch: int) -> tuple[float, int]:
    if isinstance(bc, Dirichlet):
        return bc.rho, bc.branch
    return inner, branch


def _diffusion_matrix(problem: Problem, coef: float) -> tuple[Array, Array]:
    """Banded ``I - coef * L`` (coef = theta nu dt / dx^2) and the Dirichlet weights.

    L is the cell-centred Laplacian; a Dirichlet value sits on the face, half
    a cell from the first centre (weight 2), a wall or flux boundary has zero
    viscous flux.
    """
    n = problem.grid.cells
    ab = np.zeros((3, n))
    ab[0, 1:] = -coef
    ab[2, :-1] = -coef
    diag = np.full(n, 1.0 + 2.0 * coef)
    wl = 2.0 if isinstance(problem.left, Dirichlet) else 0.0
    wr = 2.0 if isinstance(problem.right, Dirichlet) else 0.0
    diag[0] = 1.0 + coef * (1.0 + wl)
    diag[-1] = 1.0 + coef * (1.0 + wr)
    ab[1] = diag
    return ab, np.array([wl, wr])


def _laplacian(problem: Problem, rho: Array) -> tuple[Array, float, float]:
    """dx^2 * L rho, and dx^2 * the boundary viscous fluxes / nu (in through each end)."""
    lap = np.empty_like(rho)
    lap[1:-1] = rho[:-2] - 2.0 * rho[1:-1] + rho[2:]
    fl = 2.0 * (problem.left.rho - rho[0]) if isinstance(problem.left, Dirichlet) else 0.0
    fr = 2.0 * (problem.right.rho - rho[-1]) if isinstance(problem.right, Dirichlet) else 0.0
    lap[0] = rho[1] - rho[0] + fl
    lap[-1] = rho[-2] - rho[-1] + fr
    return lap, fl, fr


def diffuse(problem: Problem, rho: Array, dt: float, theta: float) -> tuple[Array, float]:
    """One theta-method step of ``rho_t = nu rho_xx``; returns new rho and mass in.

    theta = 1 is backward Euler (monotone, keeps 0 <= rho <= rho_max), 1/2 is
    Crank-Nicolson (second order). One banded solve: O(N).
    """
    if problem.nu == 0 or dt == 0:
        return rho, 0.0
    dx = problem.grid.dx
    c = problem.nu * dt / dx**2
    ab, w = _diffusion_matrix(problem, theta * c)
    lap, fl0, fr0 = _laplacian(problem, rho)
    rhs = rho + (1.0 - theta) * c * lap
    if isinstance(problem.left, Dirichlet):
        rhs[0] += theta * c * w[0] * problem.left.rho
    if isinstance(problem.right, Dirichlet):
        rhs[-1] += theta * c * w[1] * problem.right.rho
    new = solve_banded((1, 1), ab, rhs, overwrite_ab=True, check_finite=False)
    _, fl1, fr1 = _laplacian(problem, new)
    entered = (problem.nu * dt / dx) * ((1 - theta) * (fl0 + fr0) + theta * (fl1 + fr1))
    return new, float(entered)


# -- the conservative scheme ---------------------------------------------------
@dataclass(frozen=True, kw_only=True)
class GodunovScheme:
    """Conservative finite volumes with the Godunov flux; one or two branches.

    Parameters
    ----------
    order : 1 or 2
        1: piecewise-constant states, forward Euler, viscosity after
        (Lie splitting). 2: MUSCL slopes with ``limiter``, ``time`` stepping,
        Strang splitting of the viscous half steps.
    limiter : "minmod" or "mc"
    diffusion : "backward-euler" or "crank-nicolson"
        Default: backward Euler for order 1, Crank-Nicolson for order 2.
    time : "hancock" or "ssp-rk2"
        Second-order time stepping: MUSCL-Hancock (one Riemann solve per step:
        each cell's edge values move half a step first) or the two-stage
        SSP Runge-Kutta (Heun).
    cfl : float
        Courant number for the explicit part, in (0, 1].
    positivity : bool
        Scale face fluxes so no cell empties below 0 or fills above rho_max in
        a step (only ever active where |Q'| is unbounded, as for the circle).
    """

    order: int = 2
    limiter: str = "minmod"
    diffusion: str | None = None
    cfl: float = 0.5
    positivity: bool = True
    time: str = "hancock"
    name: str = "godunov"
    explicit = True

    def __post_init__(self) -> None:
        if self.order not in (1, 2):
            raise bad("scheme.order", self.order, "1 or 2")
        if self.limiter not in LIMITERS:
            raise bad("scheme.limiter", self.limiter, f"one of {', '.join(LIMITERS)}")
        if self.diffusion is not None and self.diffusion not in DIFFUSION:
            raise bad("scheme.diffusion", self.diffusion, f"one of {', '.join(DIFFUSION)}")
        if not (0 < self.cfl <= 1):
            raise bad("scheme.cfl", self.cfl, "a Courant number in (0, 1]")
        if self.time not in TIME_STEPPING:
            raise bad("scheme.time", self.time, f"one of {', '.join(TIME_STEPPING)}")

    @property
    def theta(self) -> float:
        kind = self.diffusion or ("backward-euler" if self.order == 1 else "crank-nicolson")
        return 1.0 if kind == "backward-euler" else 0.5

    def prepare(self, problem: Problem, state: State) -> State:
        if np.any(state.branch == -1) and not problem.diagram.closed:
            raise ContinuumError(
                f"the lower branch needs a closed diagram; {problem.diagram.name!r} is not"
            )
        return state

    def _empty(self, problem: Problem, rho: Array) -> NDArray[np.bool_]:
        d = problem.diagram
        return rho <= (CUSP_TOL * d.rho_max if math.isfinite(d.rho_max) else 0.0)

    def _jammed(self, problem: Problem, rho: Array) -> NDArray[np.bool_]:
        d = problem.diagram
        return rho >= d.rho_max * (1.0 - CUSP_TOL)

    def _cusp(self, problem: Problem, rho: Array) -> NDArray[np.bool_]:
        return self._empty(problem, rho) | self._jammed(problem, rho)

    def _one_branch(self, problem: Problem, st: State) -> int:
        """The common branch of every cell and ghost state, or 0 if they differ."""
        br = st.branch
        b = int(br[0])
        if br.min() != br.max():
            return 0
        for bc in (problem.left, problem.right):
            if isinstance(bc, Dirichlet) and bc.branch != b:
                return 0
        return b

    def _face_states(
        self, problem: Problem, st: State, dt: float | None = None
    ) -> tuple[Array, Array]:
        """Density left and right of each of the n+1 faces (MUSCL slopes for order 2).

        With ``dt`` (MUSCL-Hancock) the two edge values of each cell are first
        moved half a step by the cell's own flux difference.
        """
        rho = st.rho
        n = rho.size
        rl = np.empty(n + 1)
        rr = np.empty(n + 1)
        rl[0] = _ghost(problem.left, rho[0], 1)[0]
        rr[-1] = _ghost(problem.right, rho[-1], 1)[0]
        if self.order == 2:
            d = np.diff(rho)
            a, b = d[:-1], d[1:]
            if self.limiter == "minmod":  # minmod(a, b) without branches
                s = np.maximum(0.0, np.minimum(a, b)) + np.minimum(0.0, np.maximum(a, b))
            else:  # monotonised central: minmod(2a, 2b, (a + b)/2)
                c = 0.5 * (a + b)
                lo = np.minimum(np.minimum(2 * a, 2 * b), c)
                hi = np.maximum(np.maximum(2 * a, 2 * b), c)
                s = np.maximum(0.0, lo) + np.minimum(0.0, hi)
            br = st.branch
            if br.min() != br.max():  # no slope across a branch switch
                s = np.where((br[:-2] == br[1:-1]) & (br[1:-1] == br[2:]), s, 0.0)
            s *= 0.5
            east = rho[1:-1] + s
            west = rho[1:-1] - s
            if dt is not None:
                d_ = problem.diagram
                k = 0.5 * dt / problem.grid.dx
                br_ = st.branch
                sign = float(br_[0]) if br_.min() == br_.max() else br_[1:-1]
                move = d_.q(east)
                move -= d_.q(west)
                move *= k * sign
                top = d_.rho_max
                east -= move
                west -= move
                np.clip(east, 0.0, top, out=east)
                np.clip(west, 0.0, top, out=west)
            rl[1] = rho[0]
            rl[2:-1] = east
            rl[-1] = rho[-1]
            rr[0] = rho[0]
            rr[1:-2] = west
            rr[-2] = rho[-1]
        else:
            rl[1:] = rho
            rr[:-1] = rho
        return rl, rr

    def _face_branches(
        self, problem: Problem, st: State, rl: Array, rr: Array
    ) -> tuple[NDArray[np.int8], NDArray[np.int8]]:
        br = st.branch
        bl = np.empty(br.size + 1, dtype=np.int8)
        bR = np.empty(br.size + 1, dtype=np.int8)
        bl[1:] = br
        bR[:-1] = br
        bl[0] = _ghost(problem.left, 0.0, int(br[0]))[1]
        bR[-1] = _ghost(problem.right, 0.0, int(br[-1]))[1]
        # an empty side holds no grains, so its label means nothing: take the other's;
        # then a jammed side (zero speed, on both branches) takes the other's
        for at in (self._empty, self._jammed):
            cl, cr = at(problem, rl), at(problem, rr)
            bl, bR = np.where(cl & ~cr, bR, bl), np.where(cr & ~cl, bl, bR)
        return bl, bR

    def fluxes(self, problem: Problem, st: State, dt: float | None = None) -> Array:
        """Advective flux at the n+1 faces (positive to the right)."""
        d = problem.diagram
        rl, rr = self._face_states(problem, st, dt)
        one = self._one_branch(problem, st)
        if one:  # the common case: one branch everywhere
            f = d.godunov(rl, rr, one)
        else:
            bl, br = self._face_branches(problem, st, rl, rr)
            up = d.godunov(rl, rr, 1)
            down = d.godunov(rl, rr, -1)
            f = np.where(bl == br, np.where(bl == 1, up, down), 0.0)
        if isinstance(problem.left, Wall):
            f[0] = 0.0
        elif isinstance(problem.left, Flux):
            f[0] = problem.left.q
        if isinstance(problem.right, Wall):
            f[-1] = 0.0
        elif isinstance(problem.right, Flux):
            f[-1] = problem.right.q
        return f

    def _limit(self, problem: Problem, rho: Array, f: Array, dt: float) -> Array:
        """Scale fluxes only where a forward-Euler step would leave [0, rho_max].

        Godunov's flux is monotone under the wave-speed CFL condition, so for a
        Lipschitz Q this never acts: grains may cross a cell faster than the
        waves do. Where |Q'| is unbounded (the circle's cusps) a cell may
        overshoot; its outflow (or inflow) is then cut to what keeps it in
        range, given its other fluxes. A last pass that ignores the other
        fluxes guarantees the bounds. Faces are scaled once for both cells, so
        mass stays conserved.
        """
        k = problem.grid.dx / dt
        rm = problem.diagram.rho_max
        room_of = (
            (lambda r: (rm - r) * k) if math.isfinite(rm) else (lambda r: np.full_like(r, np.inf))
        )
        one = np.ones(1)
        for strict in (False, False, False, True):
            new = rho - (f[1:] - f[:-1]) / k
            low = new < 0.0
            high = new > rm
            if not (low.any() or high.any()):
                break
            right, left = f[1:], f[:-1]
            out = np.maximum(right, 0.0) + np.maximum(-left, 0.0)
            inn = np.maximum(left, 0.0) + np.maximum(-right, 0.0)
            have = np.maximum(rho, 0.0) * k + (0.0 if strict else inn)
            room = np.maximum(room_of(rho), 0.0) + (0.0 if strict else out)
            if strict:  # every cell, as if nothing came in: safe whatever the neighbours do
                low = out > have
                high = inn > room
            theta = np.where(low, np.clip(have / np.where(out > 0, out, 1.0), 0.0, 1.0), 1.0)
            phi = np.where(high, np.clip(room / np.where(inn > 0, inn, 1.0), 0.0, 1.0), 1.0)
            # face j sits between cell j-1 (west) and cell j (east); ghosts never limit
            th_w, th_e = np.concatenate((one, theta)), np.concatenate((theta, one))
            ph_w, ph_e = np.concatenate((one, phi)), np.concatenate((phi, one))
            f = f * np.where(f > 0, np.minimum(th_w, ph_e), np.minimum(th_e, ph_w))
        return f

    def _advect(self, problem: Problem, st: State, dt: float) -> tuple[Array, Array]:
        """One forward-Euler advective update; returns new rho and the face fluxes."""
        hancock = self.order == 2 and self.time == "hancock"
        f = self.fluxes(problem, st, dt if hancock else None)
        # for a Lipschitz Q the monotone Godunov update keeps the bounds under the CFL
        # condition by itself; only unbounded cusp slopes need the limiter
        if self.positivity and problem.diagram.infinite_cusp_slope:
            f = self._limit(problem, st.rho, f, dt)
        return st.rho - (dt / problem.grid.dx) * (f[1:] - f[:-1]), f

    def max_dt(self, problem: Problem, state: State) -> float:
        rl, rr = self._face_states(problem, state)
        s = float(np.max(problem.diagram.max_speed(rl, rr)))
        return math.inf if s == 0 else self.cfl * problem.grid.dx / s

    def step(self, problem: Problem, state: State, dt: float) -> tuple[State, float]:
        # the cell masks are only built when some density is at a cusp at all
        extremes = np.array([state.rho.min(), state.rho.max()])
        near = bool(self._empty(problem, extremes)[0] or self._jammed(problem, extremes)[1])
        cusp0 = self._cusp(problem, state.rho) if near else None
        theta = self.theta
        entered = 0.0
        rho = state.rho
        if self.order == 2:
            rho, m = diffuse(problem, rho, 0.5 * dt, theta)
            entered += m
        work = State(rho, state.branch, state.t)
        r1, f1 = self._advect(problem, work, dt)
        if self.order == 2 and self.time == "ssp-rk2":
            r2, f2 = self._advect(problem, State(r1, state.branch, state.t + dt), dt)
            rho = 0.5 * (rho + r2)
            f = 0.5 * (f1 + f2)
        else:
            rho, f = r1, f1
        entered += dt * float(f[0] - f[-1])
        rho, m = diffuse(problem, rho, 0.5 * dt if self.order == 2 else dt, theta)
        entered += m
        branch = state.branch
        if cusp0 is not None and cusp0.any():
            push = np.sign(f[:-1] + f[1:]).astype(np.int8)
            branch = np.where(cusp0 & (push != 0), push, branch).astype(np.int8)
        return State(rho, branch, state.t + dt), entered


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
class ThesisScheme:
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
class PolarScheme:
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


SCHEMES = ("godunov", "thesis", "polar")


def make_scheme(name: str, **options: object) -> Scheme:
    """A scheme by name with its options (as in a config file)."""
    table = {"godunov": GodunovScheme, "thesis": ThesisScheme, "polar": PolarScheme}
    if name not in table:
        raise bad("scheme.name", name, f"one of {', '.join(SCHEMES)}")
    cls = table[name]
    fields = set(cls.__dataclass_fields__) - {"name"}  # type: ignore[attr-defined]
    unknown = sorted(set(options) - fields)
    if unknown:
        raise bad(f"scheme.{unknown[0]}", options[unknown[0]], f"{name} takes {sorted(fields)}")
    try:
        return cls(**options)
    except TypeError as err:
        raise ContinuumError(f"scheme {name}: {err}") from None
