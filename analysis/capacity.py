"""Capacity curves: a score against throughput over a ladder of feed rates, and the
throughput at which it reaches a target.

A *rung* is one feed rate with the score of each seed replicate run at it: its mean
and a Student-t 95% confidence interval over the replicates. The curve through the
rung means is taken as piecewise linear, and the *capacity* at a target (a yield loss
of 1%, say) is the rate where it first reaches the target from below, by linear
interpolation between the two rungs either side.

The capacity's confidence interval inverts the rungs' intervals the same way: its
lower end is where the upper confidence band first reaches the target, its upper end
where the lower band does. It is the set of rates at which the target is inside the
(pointwise) confidence band, the textbook inverse-prediction interval for a curve
known at a few points; it assumes the curve is linear between rungs, which a finer
ladder makes true. For a score exactly linear in the rate, ``a r + b``, with the same
half-width ``h`` at every rung, the capacity is ``(T - b) / a`` and the interval
``[(T - b - h) / a, (T - b + h) / a]``, exactly (the tests check this).

A crossing outside the ladder is *censored*, never extrapolated: the capacity is then
``None``, with ``censored`` saying on which side (``"below"``: the lowest rate already
reaches the target; ``"above"``: the highest does not), and an interval end that the
ladder cannot place is ``None`` likewise.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy import stats

__all__ = [
    "CURVE_METRICS",
    "Capacity",
    "Curve",
    "Rung",
    "capacity",
    "crossing",
    "leaders",
    "ranked",
    "rung",
]

CURVE_METRICS = (
    ("yield_loss", "yield loss (%)", 100.0),
    ("collateral_index", "collateral index (1 random)", 1.0),
)
"""Per score on the capacity chart: key in the scores, axis title, display scale."""


@dataclass(frozen=True)
class Rung:
    """One feed rate of the ladder and the replicates' score there."""

    rate: float
    values: tuple[float, ...]
    mean: float
    lo: float
    hi: float

    @property
    def replicates(self) -> int:
        return len(self.values)

    def as_dict(self) -> dict[str, Any]:
        """The rung as ``capacity.json`` holds it.

        Returns
        -------
        dict
            ``rate``, ``mean``, ``ci``, ``replicates`` and ``values``.
        """
        return {
            "rate": self.rate,
            "mean": self.mean,
            "ci": [self.lo, self.hi],
            "replicates": self.replicates,
            "values": list(self.values),
        }


def rung(rate: float, values: Sequence[float], level: float = 0.95) -> Rung:
    """A rung from its replicate values (finite ones only): the mean and the Student-t
    interval, ``mean -+ t_{n-1} s / sqrt(n)``; with fewer than two values the interval
    is ``nan``.

    Parameters
    ----------
    rate : float
        The feed rate.
    values : sequence of float
        The score of each replicate there.
    level : float
        The interval's confidence level.

    Returns
    -------
    Rung
        The rate, the finite values, their mean and the interval's ends.

    Examples
    --------
    >>> r = rung(2.0, [0.01, 0.02, 0.03])
    >>> round(r.mean, 6), round(r.hi - r.mean, 6)  # t_{0.975, 2} = 4.302653
    (0.02, 0.024841)
    """
    v = np.asarray([x for x in values if math.isfinite(x)], dtype=float)
    if not (math.isfinite(rate) and rate > 0):
        raise ValueError(f"rate {rate!r} must be a finite number > 0")
    if v.size == 0:
        return Rung(rate, (), math.nan, math.nan, math.nan)
    m = float(np.mean(v))
    if v.size < 2:
        return Rung(rate, tuple(v.tolist()), m, math.nan, math.nan)
    half = float(stats.t.ppf(0.5 + level / 2, v.size - 1) * np.std(v, ddof=1) / math.sqrt(v.size))
    return Rung(rate, tuple(v.tolist()), m, m - half, m + half)


def crossing(
    rates: Sequence[float], ys: Sequence[float], target: float
) -> tuple[float | None, str]:
    """Where the piecewise-linear curve through ``(rates, ys)`` first reaches ``target``
    from below: ``(rate, "")``, or ``(None, "below")`` when the first point is already at
    or above it, ``(None, "above")`` when no point reaches it. Points with a ``nan``
    value are skipped.

    Parameters
    ----------
    rates : sequence of float
        The feed rates, increasing.
    ys : sequence of float
        The score at each rate.
    target : float
        The score to reach.

    Returns
    -------
    tuple of (float or None, str)
        The rate and ``""``, or None and ``"below"`` or ``"above"``.

    Examples
    --------
    >>> crossing([1, 2, 3], [0.5, 1.5, 2.5], 1.0)
    (1.5, '')
    >>> crossing([1, 2], [0.5, 0.7], 1.0)
    (None, 'above')
    """
    pts = [(float(r), float(y)) for r, y in zip(rates, ys, strict=True) if math.isfinite(y)]
    pts.sort()
    if not pts:
        return None, "above"
    if pts[0][1] >= target:
        return None, "below"
    for (r0, y0), (r1, y1) in zip(pts, pts[1:], strict=False):
        if y1 >= target:
            return r0 + (target - y0) * (r1 - r0) / (y1 - y0), ""
    return None, "above"


@dataclass(frozen=True)
class Capacity:
    """The rate at which the score reaches ``target``, with its confidence interval;
    ``None`` where the ladder does not reach (``censored`` says which side)."""

    target: float
    rate: float | None
    lo: float | None
    hi: float | None
    censored: str
    lowest: float
    highest: float
    has_ci: bool = True

    def text(self, unit: str = "") -> str:
        """The capacity in words, e.g. ``"7.5 t/h (95% CI 6.9 to 8.1)"``.

        Parameters
        ----------
        unit : str
            The rate's unit.

        Returns
        -------
        str
            The capacity, or where the ladder misses it.
        """
        u = f" {unit}" if unit else ""
        if self.rate is None:
            if self.censored == "below":
                return f"below the lowest rate tried (< {self.lowest:.4g}{u})"
            return f"above the highest rate tried (> {self.highest:.4g}{u})"
        if not self.has_ci:
            return f"{self.rate:.4g}{u} (no CI: fewer than two replicates)"
        lo = f"{self.lo:.4g}" if self.lo is not None else f"< {self.lowest:.4g}"
        hi = f"{self.hi:.4g}" if self.hi is not None else f"> {self.highest:.4g}"
        return f"{self.rate:.4g}{u} (95% CI {lo} to {hi})"

    def as_dict(self) -> dict[str, Any]:
        """The capacity as ``capacity.json`` holds it.

        Returns
        -------
        dict
            ``target``, ``capacity``, ``ci``, ``censored``, ``has_ci`` and ``ladder``.
        """
        return {
            "target": self.target,
            "capacity": self.rate,
            "ci": [self.lo, self.hi],
            "censored": self.censored or None,
            "has_ci": self.has_ci,
            "ladder": [self.lowest, self.highest],
        }


def capacity(rungs: Sequence[Rung], target: float) -> Capacity:
    """The capacity of a ladder at ``target`` (see the module doc).

    Parameters
    ----------
    rungs : sequence of Rung
        The ladder, by increasing feed rate.
    target : float
        The score the capacity is the rate of.

    Returns
    -------
    Capacity
        The rate, its confidence interval, and which side the ladder misses it on
        when it does.

    Examples
    --------
    >>> rs = [rung(r, [0.004 * r - 1e-3, 0.004 * r, 0.004 * r + 1e-3]) for r in (1, 2, 3, 4)]
    >>> c = capacity(rs, 0.01)
    >>> round(c.rate, 9), round(c.lo, 6), round(c.hi, 6)
    (2.5, 1.878966, 3.121034)
    """
    if not (math.isfinite(target) and target > 0):
        raise ValueError(f"target {target!r} must be a finite number > 0")
    if not rungs:
        raise ValueError("a capacity needs at least one rung")
    rates = [r.rate for r in rungs]
    if len(set(rates)) != len(rates):
        raise ValueError(f"the ladder's rates must differ; got {sorted(rates)}")
    rate, censored = crossing(rates, [r.mean for r in rungs], target)
    has_ci = all(math.isfinite(r.lo) and math.isfinite(r.hi) for r in rungs)
    lo = crossing(rates, [r.hi for r in rungs], target)[0] if has_ci else None
    hi = crossing(rates, [r.lo for r in rungs], target)[0] if has_ci else None
    return Capacity(target, rate, lo, hi, censored, min(rates), max(rates), has_ci)


@dataclass(frozen=True)
class Curve:
    """One chute's ladder: rungs per metric, and its capacity at the target."""

    chute: str
    rungs: dict[str, tuple[Rung, ...]]
    capacity: Capacity

    def as_dict(self, unit: str) -> dict[str, Any]:
        """The curve as ``capacity.json`` holds it.

        Parameters
        ----------
        unit : str
            The rates' unit.

        Returns
        -------
        dict
            ``chute``, ``unit``, ``rungs`` and ``capacity``.
        """
        return {
            "chute": self.chute,
            "unit": unit,
            "rungs": {k: [r.as_dict() for r in v] for k, v in self.rungs.items()},
            "capacity": self.capacity.as_dict(),
            "text": self.capacity.text(unit),
        }


def ranked(found: Sequence[Curve]) -> list[Curve]:
    """Highest capacity first; a capacity above the ladder (censored ``"above"``: it was
    not reached at the highest rate tried) ranks before any inside it, one below the
    ladder after; ties keep their order.

    Parameters
    ----------
    found : sequence of Curve
        Per chute, its ladder and capacity.

    Returns
    -------
    list of Curve
        ``found`` in rank order.
    """

    def key(c: Curve) -> tuple[int, float]:
        cap = c.capacity
        if cap.rate is None:
            return (0, 0.0) if cap.censored == "above" else (2, 0.0)
        return (1, -cap.rate)

    return sorted(found, key=key)


def leaders(found: Sequence[Curve]) -> list[Curve]:
    """The chutes that share the first place of :func:`ranked`: every chute whose
    capacity is above the ladder, where any is (they cannot be told apart), else the
    highest capacity inside it; none where every capacity is below the ladder.

    Parameters
    ----------
    found : sequence of Curve
        Per chute, its ladder and capacity.

    Returns
    -------
    list of Curve
        The leaders, in their order in ``found``.
    """
    order = ranked(found)
    if not order or order[0].capacity.censored == "below":
        return []
    if order[0].capacity.rate is None:
        return [c for c in order if c.capacity.rate is None and c.capacity.censored == "above"]
    return order[:1]
