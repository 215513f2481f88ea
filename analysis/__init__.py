"""Clustering statistics of point patterns and line-scan images.

Pure functions on arrays (never pymunk): the nearest-neighbour statistic
(:mod:`analysis.nearest`), box counts and the discriminant
(:mod:`analysis.boxcount`), and exit records cut into line-scan frames and
scored (:mod:`analysis.linescan`). Equations: REFERENCE.md section 4.
"""

from .boxcount import Grid, Signal, box_counts, box_sd, discriminant, grid_for, signal
from .linescan import FeedScore, Frames, frames_from_exits, score_exits, score_frames
from .nearest import NearestNeighbour, nearest_neighbour
from .patterns import Window, as_points

__all__ = [
    "FeedScore",
    "Frames",
    "Grid",
    "NearestNeighbour",
    "Signal",
    "Window",
    "as_points",
    "box_counts",
    "box_sd",
    "discriminant",
    "frames_from_exits",
    "grid_for",
    "nearest_neighbour",
    "score_exits",
    "score_frames",
    "signal",
]
