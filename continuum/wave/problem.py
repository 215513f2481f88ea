"""What is solved, and what every scheme shares: the :class:`Problem` (diagram, grid,
viscosity, boundaries), the :class:`Scheme` interface the march drives, and the
implicit viscous step :func:`diffuse` (docs/theory.md §5.4)."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol

import numpy as np
from numpy.typing import NDArray
from scipy.linalg import solve_banded

from ..errors import bad
from .diagrams import FundamentalDiagram
from .grid import Boundary, Dirichlet, Grid, State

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

    def max_dt(self, problem: Problem, state: State) -> float:
        """The longest stable step from ``state``.

        Parameters
        ----------
        problem : Problem
            The problem.
        state : State
            The state the step starts from.

        Returns
        -------
        float
            The step (seconds); ``inf`` for a scheme with no limit.
        """
        ...

    def step(self, problem: Problem, state: State, dt: float) -> tuple[State, float]:
        """Advance by dt; return the new state and the mass that entered (boundary flux).

        Parameters
        ----------
        problem : Problem
            The problem.
        state : State
            The state at the step's start.
        dt : float
            The step, at most :meth:`max_dt`.

        Returns
        -------
        tuple of (State, float)
            The state at the step's end, and the mass that came in through the ends.
        """
        ...

    def prepare(self, problem: Problem, state: State) -> State:
        """Check the initial state suits the scheme; add scheme variables.

        Parameters
        ----------
        problem : Problem
            The problem.
        state : State
            The initial state.

        Returns
        -------
        State
            The state the march starts from.

        Raises
        ------
        ContinuumError
            A state or problem the scheme cannot march.
        """
        ...


# -- shared pieces -----------------------------------------------------------
def ghost(bc: Boundary, inner: float, branch: int) -> tuple[float, int]:
    """The ghost cell's density and branch beyond a boundary: a Dirichlet value, or a
    copy of the inner cell (a wall or a flux boundary)."""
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
