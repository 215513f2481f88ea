"""Continuum models of the across-chute density, in two families. This package imports
neither ``sandbox`` nor ``analysis``, and no plotting library until a plot is asked for.

- :mod:`continuum.wave`: the kinematic wave ``rho_t + q_x = nu rho_xx`` with a
  double-valued fundamental diagram (docs/theory.md §5): the diagrams, exact Riemann
  solutions, the grid and problem, the Godunov and the thesis's schemes, the march,
  steady states and the march between moving walls.
- :mod:`continuum.kinetic`: the kinetic models, inelastic hard rods on a line with a
  distribution of velocities at each place (docs/theory.md §9): on velocity classes,
  between moving walls, with particles that carry their down-chute speed and depth,
  and the hard-disk gas.
- shared by both: :mod:`continuum.loop` (the one time loop), :mod:`continuum.frame`
  (walls that move), :mod:`continuum.jit` (the one policy of every compiled path),
  :mod:`continuum.errors`.
- :mod:`continuum.case` (case files), :mod:`continuum.api` (:func:`solve_riemann`,
  :func:`run_case`) and :mod:`continuum.plots` (figures; matplotlib is loaded there).
"""

from __future__ import annotations

from typing import Any

from .api import run_case, solve_riemann

_PLOTS = ("riemann_profile_axes", "riemann_xt_axes")


def __getattr__(name: str) -> Any:
    """The plotting functions, loaded (with matplotlib) when first asked for."""
    if name in _PLOTS:
        from . import plots

        return getattr(plots, name)
    raise AttributeError(f"module 'continuum' has no attribute {name!r}")


__all__ = ["riemann_profile_axes", "riemann_xt_axes", "run_case", "solve_riemann"]
