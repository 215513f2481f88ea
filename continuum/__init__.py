"""The kinematic-wave (continuum) model of the across-chute density.

``rho_t + q_x = nu rho_xx`` with a double-valued fundamental diagram
(REFERENCE.md section 5). This package imports neither ``sandbox`` nor
``analysis``.

- :mod:`continuum.diagrams`: fundamental diagrams (thesis (6.10), (6.11), the
  circle (7.98-7.99), formulas, tables).
- :mod:`continuum.riemann`: exact entropy solutions, one branch or through the cusps.
- :mod:`continuum.grid`, :mod:`continuum.schemes`, :mod:`continuum.march`: the
  viscous solvers (conservative Godunov/MUSCL, the thesis's scheme, its polar
  two-way scheme) and the CFL-controlled march.
- :mod:`continuum.steady`: steady states computed without marching (oracles).
"""
