"""Experiment configuration: frozen, keyword-only dataclasses, read from TOML.

Every table and key is checked: an unknown key, a value of the wrong type or out of
range raises :class:`~sandbox.errors.ConfigError` naming the key, the value and what
is allowed, before any work is done.

- :mod:`sandbox.config.values`: the checks of one value;
- :mod:`sandbox.config.mixture`: the grain types taken together;
- :mod:`sandbox.config.sections`: ``[physics]``, ``[grains]``, ``[feed]``,
  ``[score]``;
- :mod:`sandbox.config.feedline`: the feed line of a chute and the feed checks;
- :mod:`sandbox.config.experiment`: :class:`~sandbox.ExperimentConfig`, the whole;
- :mod:`sandbox.config.toml`: :func:`load`, :func:`from_dict`, :func:`to_toml`.
"""

from .experiment import ExperimentConfig, solver_iterations
from .mixture import Mixture
from .sections import FeedConfig, GrainConfig, PhysicsConfig, ScoreConfig
from .toml import SECTIONS, from_dict, load, read_toml, to_dict, to_toml

__all__ = [
    "SECTIONS",
    "ExperimentConfig",
    "FeedConfig",
    "GrainConfig",
    "Mixture",
    "PhysicsConfig",
    "ScoreConfig",
    "from_dict",
    "load",
    "read_toml",
    "solver_iterations",
    "to_dict",
    "to_toml",
]
