"""The kinematic-wave model ``rho_t + q_x = nu rho_xx`` (docs/theory.md §5-6).

- :mod:`~continuum.wave.diagrams`: fundamental diagrams (thesis (6.10), (6.11), the
  circle (7.98-7.99), formulas, tables).
- :mod:`~continuum.wave.riemann`: exact entropy solutions, one branch or through the
  cusps.
- where, what, how and when, as in pyclaw: :mod:`~continuum.wave.grid` (the cells, the
  boundaries and :class:`~continuum.wave.grid.State`), :mod:`~continuum.wave.problem`
  (what is solved, the scheme interface, the viscous step),
  :mod:`~continuum.wave.schemes` (the schemes by name: :mod:`~continuum.wave.godunov`,
  with its compiled fluxes :mod:`~continuum.wave.compiled`, and
  :mod:`~continuum.wave.thesis_schemes`) and :mod:`~continuum.wave.march` (the
  CFL-controlled march, on :func:`continuum.loop.advance`).
- :mod:`~continuum.wave.steady`: steady states computed without marching (oracles).
- :mod:`~continuum.wave.thesis_frame`: the march between walls that move.
"""
