"""
A Riemann problem of the kinematic wave
=======================================

The exact entropy solution of a jump from a right-moving state (density 5 on the upper
branch) to a left-moving one (4 on the lower branch) on the thesis's fundamental
diagram: the two clash through the jamming density.
"""

import matplotlib.pyplot as plt

import continuum

solution = continuum.solve_riemann("5+", "4-")
fig, (ax_xt, ax_rho) = plt.subplots(1, 2, figsize=(9, 3.5))
continuum.riemann_xt_axes(ax_xt, solution, t=1.0)
continuum.riemann_profile_axes(ax_rho, solution, t=1.0)
fig.tight_layout()
plt.show()
