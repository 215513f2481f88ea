"""The kinematic-wave (continuum) model of the across-chute density.

``rho_t + q_x = nu rho_xx`` with a double-valued fundamental diagram
(docs/theory.md §5). This package imports neither ``sandbox`` nor
``analysis``.

- :mod:`continuum.diagrams`: fundamental diagrams (thesis (6.10), (6.11), the
  circle (7.98-7.99), formulas, tables).
- :mod:`continuum.riemann`: exact entropy solutions, one branch or through the cusps.
- where, what, how and when, as in pyclaw: :mod:`continuum.grid` (the cells, the
  boundaries and :class:`~continuum.grid.State`, values at a time),
  :mod:`continuum.problem` (what is solved, the scheme interface, the viscous step),
  :mod:`continuum.schemes` (the schemes by name: :mod:`continuum.godunov`, the
  conservative Godunov/MUSCL scheme, and :mod:`continuum.thesis_schemes`, the
  thesis's scheme and its polar two-way scheme) and :mod:`continuum.march` (the
  CFL-controlled march and its output times).
- :mod:`continuum.steady`: steady states computed without marching (oracles).
- :mod:`continuum.kinetic`: the kinetic model, inelastic hard rods on a line with a
  distribution of velocities at each place (docs/theory.md §9), and
  :mod:`continuum.kinetic_frame`, the same between walls that move
  (:mod:`continuum.kinetic_jit`: its loops compiled where numba is installed, the
  same numbers bit for bit); and
  :mod:`continuum.particles`, the same equation solved with particles that carry
  their down-chute speed and depth, between the chute's own walls (§9.7).
- :mod:`continuum.api`: :func:`solve_riemann` and :func:`run_case`, for scripts.
"""

from .api import run_case, solve_riemann
from .plots import riemann_profile_axes, riemann_xt_axes

__all__ = ["riemann_profile_axes", "riemann_xt_axes", "run_case", "solve_riemann"]
