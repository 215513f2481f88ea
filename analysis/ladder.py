"""Count statistics against box size: the index of dispersion, Morisita's index (plain
and standardised) and the pooled chi-square p-value over a ladder of box sizes, on the
frames of one feed (docs/theory.md §4.2)."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike
from scipy import stats

from .boxcount import box_counts, tiling_for
from .counts import count_stats
from .linescan import Frames, mean_se


class LadderRung(NamedTuple):
    """Count statistics at one box size, mean and standard error over frames."""

    box_m: float
    dispersion: float
    dispersion_se: float
    morisita: float
    morisita_se: float
    morisita_std: float
    """Smith-Gill standardised Morisita index, mean over frames (0 random, > 0.5
    clustered, < -0.5 regular at 95%)."""
    morisita_std_se: float
    chi2_p: float
    """Upper-tail p-value of the frames' chi-square statistics pooled (small: clustered)."""


def dispersion_ladder(fr: Frames, box_sizes: ArrayLike) -> list[LadderRung]:
    """Index of dispersion, Morisita's index (plain and standardised) and the pooled
    chi-square p-value over a ladder of box sizes.

    ID and Morisita are 1 for a random feed at every box size; a rise with box size shows
    clusters of about that size. Box sizes larger than a frame are skipped.

    Parameters
    ----------
    fr : Frames
        The line-scan frames of one chute.
    box_sizes : array_like
        Box sizes in metres.

    Returns
    -------
    list of LadderRung
        One rung per box size that fits a frame.
    """
    out = []
    for b in np.asarray(box_sizes, dtype=np.float64).ravel():
        if b > fr.window.width or b > fr.window.height:
            continue
        grid = tiling_for(fr.window, float(b))
        if grid.nx * grid.ny < 2:
            continue
        st = [
            count_stats(c)
            for c in (box_counts(p, fr.window, grid) for p in fr.points)
            if c.sum() >= 2
        ]
        d_mean, d_se = mean_se([s.dispersion for s in st])
        m_mean, m_se = mean_se([s.morisita for s in st])
        ms_mean, ms_se = mean_se([s.morisita_std for s in st])
        p = float(stats.chi2.sf(sum(s.chi2 for s in st), sum(s.boxes - 1 for s in st)))
        out.append(LadderRung(float(b), d_mean, d_se, m_mean, m_se, ms_mean, ms_se, p))
    return out


__all__ = [
    "LadderRung",
    "dispersion_ladder",
]
