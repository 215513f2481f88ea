"""The kinematic-wave (continuum) model of the across-chute density.

rho_t + q_x = nu rho_xx with a double-valued fundamental diagram
(REFERENCE.md section 5). This package imports neither ``sandbox`` nor
``analysis``. Its solvers are not written yet: see the continuum issue.
"""
