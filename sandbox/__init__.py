"""The chute sandbox: a pymunk 2-D world of the chute plane.

The rooms, from the bottom up (each imports only those below it):

- :mod:`sandbox.errors`, :mod:`sandbox.geometry` (chutes, pure) and
  :mod:`sandbox.config` (the configuration, its feed-line checks);
- :mod:`sandbox.model`: the pymunk world and the simulation loop;
- :mod:`sandbox.store`: the run folder and checkpoints;
- :mod:`sandbox.checks`: validation cases, the reference hard-disk model, the
  simulation against the continuum model;
- :mod:`sandbox.draw`: figures and animations;
- :mod:`sandbox.app`: the ``chute`` command line, experiments, sweeps, reports.
"""

from .config import ExperimentConfig, load
from .errors import ConfigError, ResultsError
from .geometry import BentChute, Chute, StraightChute, TaperedChute, WideningChute

__all__ = [
    "BentChute",
    "Chute",
    "ConfigError",
    "ExperimentConfig",
    "ResultsError",
    "StraightChute",
    "TaperedChute",
    "WideningChute",
    "load",
]
