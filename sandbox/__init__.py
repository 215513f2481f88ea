"""The chute sandbox: a pymunk 2-D world of the chute plane.

Chute geometries (:mod:`sandbox.geometry`), configuration
(:mod:`sandbox.config`), the simulation loop (:mod:`sandbox.run`), the run
folder (:mod:`sandbox.results`), pictures (:mod:`sandbox.render`), whole
experiments (:mod:`sandbox.experiment`) and the ``chute`` command line
(:mod:`sandbox.cli`).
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
