"""The conservative scheme: finite volumes with the exact Godunov flux on each branch,
MUSCL reconstruction, implicit viscosity, and a branch label per cell for two-way flow
(the model of the labels is stated in :mod:`continuum.wave.schemes`)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ..errors import ContinuumError, bad
from . import compiled
from .grid import Dirichlet, Flux, State, Wall
from .problem import (
    CUSP_TOL,
    DIFFUSION,
    LIMITERS,
    TIME_STEPPING,
    Array,
    Problem,
    Scheme,
    diffuse,
    ghost,
)


# -- the conservative scheme ---------------------------------------------------
@dataclass(frozen=True, kw_only=True)
class GodunovScheme(Scheme):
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
        a step (only ever active where abs(Q') is unbounded, as for the circle).
    jit : bool
        Compute the fluxes of one branch in a loop compiled by numba
        (:mod:`continuum.wave.compiled`) where the policy of :mod:`continuum.jit`
        allows: numba installed, ``CHUTE_NO_JIT`` unset, and a curve that compiles to
        numpy's values bit for bit (the default, True); False keeps numpy for this
        scheme. The numbers are the same either way.
    """

    order: int = 2
    limiter: str = "minmod"
    diffusion: str | None = None
    cfl: float = 0.5
    positivity: bool = True
    time: str = "hancock"
    jit: bool = True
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
        rl[0] = ghost(problem.left, rho[0], 1)[0]
        rr[-1] = ghost(problem.right, rho[-1], 1)[0]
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
        bl[0] = ghost(problem.left, 0.0, int(br[0]))[1]
        bR[-1] = ghost(problem.right, 0.0, int(br[-1]))[1]
        # an empty side holds no grains, so its label means nothing: take the other's;
        # then a jammed side (zero speed, on both branches) takes the other's
        for at in (self._empty, self._jammed):
            cl, cr = at(problem, rl), at(problem, rr)
            bl, bR = np.where(cl & ~cr, bR, bl), np.where(cr & ~cl, bl, bR)
        return bl, bR

    def fluxes(self, problem: Problem, st: State, dt: float | None = None) -> Array:
        """Advective flux at the n+1 faces (positive to the right).

        Parameters
        ----------
        problem : Problem
            The problem.
        st : State
            The state.
        dt : float or None
            The step, for MUSCL-Hancock's half step; None for none.

        Returns
        -------
        numpy.ndarray
            The fluxes, shape (cells + 1,).
        """
        d = problem.diagram
        one = self._one_branch(problem, st)
        fast = self._compiled_fluxes(problem, st, dt, one) if (one and self.jit) else None
        if fast is not None:
            f = fast
        elif one:  # the common case: one branch everywhere
            rl, rr = self._face_states(problem, st, dt)
            f = d.godunov(rl, rr, one)
        else:
            rl, rr = self._face_states(problem, st, dt)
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

    def _compiled_fluxes(
        self, problem: Problem, st: State, dt: float | None, one: int
    ) -> Array | None:
        """The fluxes of one branch ``one`` through :mod:`continuum.wave.compiled` (None:
        numba is not there or switched off, or the diagram's curve does not compile to
        numpy's values)."""
        rho = st.rho
        left = ghost(problem.left, float(rho[0]), 1)[0]
        right = ghost(problem.right, float(rho[-1]), 1)[0]
        k = 0.5 * dt / problem.grid.dx if (dt is not None and self.order == 2) else 0.0
        mc = self.limiter == "mc"
        return compiled.fluxes(problem.diagram, rho, left, right, self.order, mc, k, one)

    def _limit(self, problem: Problem, rho: Array, f: Array, dt: float) -> Array:
        """Scale fluxes only where a forward-Euler step would leave [0, rho_max].

        Godunov's flux is monotone under the wave-speed CFL condition, so for a
        Lipschitz Q this never acts: grains may cross a cell faster than the
        waves do. Where abs(Q') is unbounded (the circle's cusps) a cell may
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
