"""Capacity from a ladder of rungs, against the closed forms of a linear score."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import stats

from analysis.capacity import capacity, crossing, rung

T975_2 = stats.t.ppf(0.975, 2)


def linear_ladder(a: float, b: float, delta: float, rates: list[float]) -> list:
    """Three replicates ``a r + b - delta, a r + b, a r + b + delta`` at every rate: mean
    ``a r + b``, sd ``delta``, so the CI half-width is ``t_{0.975,2} delta / sqrt 3``."""
    return [rung(r, [a * r + b - delta, a * r + b, a * r + b + delta]) for r in rates]


@pytest.mark.parametrize(
    ("a", "b", "delta", "target"),
    [(0.004, 0.0, 1e-3, 0.01), (0.002, 0.001, 5e-4, 0.006), (1.0, -0.5, 0.05, 1.2)],
)
def test_linear_score_gives_the_closed_form_capacity_and_interval(a, b, delta, target):
    rates = [0.5, 1.0, 1.5, 2.0, 2.5, 3.0, 3.5, 4.0]
    c = capacity(linear_ladder(a, b, delta, rates), target)
    h = T975_2 * delta / math.sqrt(3)
    assert c.rate == pytest.approx((target - b) / a, rel=1e-12)
    assert c.lo == pytest.approx((target - b - h) / a, rel=1e-12)
    assert c.hi == pytest.approx((target - b + h) / a, rel=1e-12)
    assert c.censored == ""


def test_rung_is_the_student_t_interval():
    values = [0.011, 0.014, 0.009, 0.012]
    r = rung(3.0, values)
    half = stats.t.ppf(0.975, 3) * np.std(values, ddof=1) / 2.0
    assert (r.mean, r.lo, r.hi) == pytest.approx((0.0115, 0.0115 - half, 0.0115 + half))
    assert r.replicates == 4


def test_crossings_outside_the_ladder_are_censored_not_extrapolated():
    rs = linear_ladder(0.004, 0.0, 1e-4, [1.0, 2.0])
    above = capacity(rs, 0.05)  # the top rung's loss is 0.008: never reached
    assert (above.rate, above.censored) == (None, "above")
    assert "above the highest rate tried (> 2" in above.text("t/h")
    below = capacity(rs, 0.003)  # the lowest rung already loses 0.004
    assert (below.rate, below.censored) == (None, "below")
    assert "below the lowest rate tried (< 1" in below.text("t/h")


def test_an_interval_end_beyond_the_ladder_is_open():
    # the lower band never reaches the target inside the ladder: the CI's top is open
    rs = linear_ladder(0.004, 0.0, 2e-3, [1.0, 2.0, 3.0])
    c = capacity(rs, 0.011)
    assert c.rate == pytest.approx(2.75)
    assert c.hi is None and c.lo is not None
    assert "to > 3" in c.text()


def test_one_replicate_gives_a_capacity_without_an_interval():
    rs = [rung(r, [0.004 * r]) for r in (1.0, 2.0, 3.0)]
    c = capacity(rs, 0.01)
    assert c.rate == pytest.approx(2.5)
    assert (c.lo, c.hi, c.has_ci) == (None, None, False)
    assert "no CI" in c.text()


def test_first_crossing_is_taken_when_noise_makes_the_curve_fold():
    assert crossing([1, 2, 3, 4], [0.2, 1.2, 0.8, 1.5], 1.0) == (pytest.approx(1.8), "")


def test_bad_ladders_are_refused():
    with pytest.raises(ValueError, match="must differ"):
        capacity([rung(1.0, [0.1, 0.2]), rung(1.0, [0.1, 0.3])], 0.1)
    with pytest.raises(ValueError, match="target"):
        capacity([rung(1.0, [0.1, 0.2])], 0.0)
    with pytest.raises(ValueError, match="rate"):
        rung(-1.0, [0.1])
