"""Where and what: the 1-D grid, boundary conditions and the marching state.

Following pyclaw's split: the grid says where (cell centres, ``dx``), the
:class:`State` what and when (density, branch label per cell, time), boundary
conditions what happens at the two end faces. Schemes (how) live in
:mod:`continuum.wave.schemes`, the output policy in :mod:`continuum.wave.march`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Union

import numpy as np
from numpy.typing import NDArray

from ..errors import bad

Array = NDArray[np.float64]


@dataclass(frozen=True, kw_only=True)
class Grid:
    """Uniform cells on ``[x_left, x_right]``.

    Examples
    --------
    >>> g = Grid(x_left=0.0, x_right=1.0, cells=4)
    >>> g.dx, g.centres.tolist()
    (0.25, [0.125, 0.375, 0.625, 0.875])
    """

    x_left: float
    x_right: float
    cells: int

    def __post_init__(self) -> None:
        if isinstance(self.cells, bool) or not isinstance(self.cells, int | np.integer):
            raise bad("grid.cells", self.cells, "a whole number >= 3")
        if self.cells < 3:
            raise bad("grid.cells", self.cells, "a whole number >= 3 (an empty grid has no cells)")
        for key in ("x_left", "x_right"):
            if not math.isfinite(getattr(self, key)):
                raise bad(f"grid.{key}", getattr(self, key), "a finite number")
        if not (self.x_right > self.x_left):
            raise bad("grid.x_right", self.x_right, f"must be > x_left = {self.x_left!r}")
        span = self.x_right - self.x_left
        if not (span >= 1e-9 * max(1.0, abs(self.x_left), abs(self.x_right)) and span >= 1e-12):
            raise bad("grid.x_right", self.x_right,
                      f"at least 1e-12 beyond x_left = {self.x_left!r} (cells of a width "
                      "round-off cannot tell apart)")  # fmt: skip

    @property
    def dx(self) -> float:
        return (self.x_right - self.x_left) / self.cells

    @property
    def centres(self) -> Array:
        return np.asarray(self.x_left + (np.arange(self.cells) + 0.5) * self.dx, dtype=float)

    @property
    def faces(self) -> Array:
        return np.asarray(self.x_left + np.arange(self.cells + 1) * self.dx, dtype=float)


@dataclass(frozen=True, kw_only=True)
class Dirichlet:
    """A given density (and branch) just outside the face: the ghost state.

    The advective flux is the Godunov flux between it and the first cell; the
    viscous flux uses it as the face value (half a cell from the centre).
    """

    rho: float
    branch: int = 1

    def __post_init__(self) -> None:
        if not (math.isfinite(self.rho) and self.rho >= 0):
            raise bad("boundary rho", self.rho, "a finite density >= 0")
        if self.branch not in (1, -1):
            raise bad("boundary branch", self.branch, "+1 or -1")


@dataclass(frozen=True, kw_only=True)
class Wall:
    """A chute wall: no grains cross it (advective and viscous flux zero).

    The jam ``rho = rho_max`` at the wall (thesis App. D) then builds up by
    itself wherever grains move toward the wall.
    """


@dataclass(frozen=True, kw_only=True)
class Flux:
    """A given total flux through the face (grains per unit time, + to the right)."""

    q: float

    def __post_init__(self) -> None:
        if not math.isfinite(self.q):
            raise bad("boundary q", self.q, "a finite flux")


Boundary = Union[Dirichlet, Wall, Flux]  # noqa: UP007 (a runtime alias)


@dataclass
class State:
    """Densities and branch labels per cell at time ``t`` (mutable, owned by a march)."""

    rho: Array
    branch: NDArray[np.int8]
    t: float = 0.0
    extra: dict[str, Array] = field(default_factory=dict)

    def copy(self) -> State:
        """A state of its own, its arrays copied.

        Returns
        -------
        State
            The copy.
        """
        return State(self.rho.copy(), self.branch.copy(), self.t, dict(self.extra))


__all__ = [
    "Dirichlet",
    "Flux",
    "Grid",
    "State",
    "Wall",
]
