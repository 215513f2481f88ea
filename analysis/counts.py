"""Scale-robust quadrat statistics: dispersion, Morisita, chi-square.

The standard deviation s of the box counts (C.4) grows with density as well
as with clustering: two random feeds of different density give different s.
These statistics are 1 (or centred) for a Poisson feed at every box size:

- index of dispersion ID = variance / mean of the counts (N - 1 in the
  variance), with (N - 1) ID the Pearson chi-square statistic of equal
  counts per box and its upper-tail p-value (small: clustered);
- Morisita's index I = N sum x (x - 1) / (n (n - 1)) (1 random, > 1
  clustered, < 1 regular) and its standardised form (Smith-Gill 1975),
  in [-1, 1] with +-0.5 at the 95% limits of a random pattern.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike
from scipy import stats


class CountStats(NamedTuple):
    """The box counts of one image: boxes, grains, and the count statistics."""

    boxes: int
    n: int
    mean: float
    variance: float
    dispersion: float
    """ID = variance / mean."""
    chi2: float
    """(N - 1) ID."""
    chi2_p: float
    """Upper-tail p-value of chi2 on N - 1 degrees of freedom."""
    morisita: float
    morisita_std: float


def count_stats(counts: ArrayLike) -> CountStats:
    """All the quadrat statistics of one grid of counts.

    Examples
    --------
    Equal counts are as regular as counts can be: no variance, and Morisita's
    index N (N x (x - 1)) / (n (n - 1)) = 4 * 8 / 56 below 1.

    Parameters
    ----------
    counts : array_like
        Grains per box, one grid (any shape; it is flattened).

    Returns
    -------
    CountStats
        The boxes and grains, the counts' mean and variance, the index of dispersion,
        the chi-square statistic and its p-value, and Morisita's index plain and
        standardised.

    >>> s = count_stats([2, 2, 2, 2])
    >>> s.dispersion, round(s.morisita, 4), s.morisita_std < -0.5
    (0.0, 0.5714, True)
    """
    x = np.asarray(counts, dtype=np.float64).ravel()
    N = x.size
    if N < 2:
        raise ValueError(f"need at least two boxes; got {N}")
    if np.any(x < 0) or not np.all(np.isfinite(x)) or np.any(x != np.round(x)):
        raise ValueError("counts must be finite whole numbers >= 0")
    n = int(x.sum())
    if n < 2:
        raise ValueError(f"need at least 2 points in the boxes; got {n}")
    mean = n / N
    var = float(np.var(x, ddof=1))
    disp = var / mean
    chi2 = (N - 1) * disp
    p = float(stats.chi2.sf(chi2, N - 1))
    im = N * float(np.sum(x * (x - 1))) / (n * (n - 1))
    return CountStats(N, n, mean, var, disp, chi2, p, im, _morisita_std(im, N, n))


def _morisita_std(im: float, N: int, n: int) -> float:
    """Smith-Gill (1975) standardised Morisita index."""
    mu = (stats.chi2.ppf(0.025, N - 1) - N + n) / (n - 1)  # uniform index
    mc = (stats.chi2.ppf(0.975, N - 1) - N + n) / (n - 1)  # clumped index
    if im >= mc > 1:
        return float(0.5 + 0.5 * (im - mc) / (N - mc))
    if mc > im >= 1:
        return float(0.5 * (im - 1) / (mc - 1))
    if 1 > im > mu:
        return float(-0.5 * (im - 1) / (mu - 1))
    return float(-0.5 + 0.5 * (im - mu) / mu) if mu != 0 else -0.5


__all__ = [
    "CountStats",
    "count_stats",
]
