"""Clustering statistics of point patterns and line-scan images.

Pure functions on arrays (never pymunk): the nearest-neighbour statistic
(:mod:`analysis.nearest`), box counts and the discriminant
(:mod:`analysis.boxcount`), and exit records cut into line-scan frames and
scored (:mod:`analysis.linescan`, :mod:`analysis.scores`). Equations: docs/theory.md §4.
"""

from .boxcount import BoxTiling, Signal, box_counts, box_sd, discriminant, signal, tiling_for
from .linescan import Frames, frames_from_exits
from .nearest import NearestNeighbour, nearest_neighbour
from .patterns import Window, as_points
from .scores import FeedScore, score_exits, score_frames

__all__ = [
    "FeedScore",
    "Frames",
    "BoxTiling",
    "NearestNeighbour",
    "Signal",
    "Window",
    "as_points",
    "box_counts",
    "box_sd",
    "discriminant",
    "frames_from_exits",
    "tiling_for",
    "nearest_neighbour",
    "score_exits",
    "score_frames",
    "signal",
]
