"""The chute sandbox: a pymunk 2-D world of the chute plane.

The Python API (:mod:`sandbox.app.api`, its figures :mod:`sandbox.app.plots`), for
scripts and notebooks:

>>> import sandbox
>>> config = sandbox.configure(feed={"batches": 4}, score={"frames": 4, "box_m": 0.005},
...                            chutes=[sandbox.StraightChute(width_m=0.05, length_m=0.3)])
>>> result = sandbox.simulate(config)          # in memory, serial, silent
>>> round(result.scores["straight"]["yield_loss"], 4)
0.0089

The rooms, from the bottom up (each imports only those below it):

- :mod:`sandbox.errors`, :mod:`sandbox.geometry` (chutes, pure) and
  :mod:`sandbox.config` (the configuration, its feed-line checks);
- :mod:`sandbox.model`: the pymunk world and the simulation loop;
- :mod:`sandbox.store`: the run folder's files, its life
  (:class:`~sandbox.store.run_folder.RunFolder`) and checkpoints;
- :mod:`sandbox.checks`: the validation cases and the reference hard-disk model;
- :mod:`sandbox.compare`: the simulation against the continuum models (``chute
  compare``);
- :mod:`sandbox.draw`: figures and animations;
- :mod:`sandbox.app`: the Python API, the ``chute`` command line, experiments,
  sweeps, reports.
"""

from importlib import metadata as _metadata

from .app.api import RunResult, configure, load_result, score, simulate
from .app.plots import draw_dispersion, draw_linescan, draw_scores, draw_snapshot
from .config import ExperimentConfig, load
from .errors import ConfigError, ResultsError
from .geometry import (
    BentChute,
    ChannelledChute,
    Chute,
    PolylineChute,
    SplineChute,
    StraightChute,
    TaperedChute,
    WideningChute,
)

try:
    __version__ = _metadata.version("chute-flow")
except _metadata.PackageNotFoundError:  # a source tree that was never installed
    __version__ = "0+unknown"

__all__ = [
    "BentChute",
    "ChannelledChute",
    "Chute",
    "ConfigError",
    "ExperimentConfig",
    "PolylineChute",
    "SplineChute",
    "ResultsError",
    "RunResult",
    "StraightChute",
    "TaperedChute",
    "WideningChute",
    "__version__",
    "configure",
    "draw_dispersion",
    "draw_linescan",
    "draw_scores",
    "draw_snapshot",
    "load",
    "load_result",
    "score",
    "simulate",
]
