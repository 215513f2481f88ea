"""The kinetic models of the across-chute flow: inelastic hard rods on a line with a
distribution of velocities at each place (docs/theory.md §9).

- :mod:`~continuum.kinetic.classes`: the model on velocity classes, between fixed walls;
- :mod:`~continuum.kinetic.frame`: the same between walls that move (its loops compiled
  in :mod:`~continuum.kinetic.compiled`, the same numbers bit for bit);
- :mod:`~continuum.kinetic.particles`: the same equation solved with particles that
  carry their down-chute speed and depth, between the chute's own walls (§9.7);
- :mod:`~continuum.kinetic.disks`: the hard-disk gas, event-driven (§9.9).

Every model steps on :func:`continuum.loop.advance`.
"""

from .classes import KineticModel, VelocityClasses, collision_table, maxwellian, temperature
from .frame import FrameKinetic, lab_density, run_staged
from .particles import ParticleKinetic, ParticleState

__all__ = [
    "FrameKinetic",
    "KineticModel",
    "ParticleKinetic",
    "ParticleState",
    "VelocityClasses",
    "collision_table",
    "lab_density",
    "maxwellian",
    "run_staged",
    "temperature",
]
