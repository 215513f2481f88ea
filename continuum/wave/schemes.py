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
both with q = 0 at x/t = 0; see :mod:`continuum.wave.riemann`). A cell at a cusp
(within ``CUSP_TOL * rho_max`` of 0 or rho_max) belongs to both branches and
takes its neighbour's label at each face (an empty cell defers first: it holds
no grains; then a jammed one). Labels change only in cusp cells:
after a step, a cell that started it at a cusp takes the direction of the
grains that moved it, the sign of the sum of its two face fluxes (a jam
releasing to the left turns -1, one filling from the left turns +1).
"""

from __future__ import annotations

from ..errors import ContinuumError, bad
from .godunov import GodunovScheme
from .problem import CUSP_TOL, DIFFUSION, LIMITERS, TIME_STEPPING, Problem, Scheme, diffuse
from .thesis_schemes import PolarScheme, ThesisScheme

__all__ = [
    "CUSP_TOL",
    "DIFFUSION",
    "LIMITERS",
    "SCHEMES",
    "TIME_STEPPING",
    "GodunovScheme",
    "PolarScheme",
    "Problem",
    "Scheme",
    "ThesisScheme",
    "diffuse",
    "make_scheme",
]

SCHEMES = ("godunov", "thesis", "polar")


def make_scheme(name: str, **options: object) -> Scheme:
    """A scheme by name with its options (as in a config file).

    Parameters
    ----------
    name : str
        The scheme's name.
    **options
        Its options.

    Returns
    -------
    Scheme
        The scheme.

    Raises
    ------
    ContinuumError
        An unknown name or option, or an option's value refused.
    """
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
