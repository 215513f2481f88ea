"""Thesis App. B: a periodic feed u = A cos(k x) forms clusters one wavelength apart.

Oracle (docs/theory.md §3.3): with lambda = m d (d the grain spacing) and
e -> 0, clusters form at the roots of u where u falls, one per wavelength, so
their spacing is m d: 0.0040, 0.0060, 0.0080 m for m = 2, 3, 4 (the thesis
observed 0.0039, 0.0057, 0.0075 m at e = 0.01, Table B.1). For e > 0 the
spacing shrinks by about s = e (u1 - u2) t, here at most 0.01 * 0.02 * 0.3 =
6e-5 m, so the expected spacing is m d to within 2%.
"""

from __future__ import annotations

import pytest

from sandbox.checks.validation import appendix_b_spacing

SPACING = 0.002


@pytest.mark.parametrize("m", [2, 3, 4])
def test_cosine_feed_clusters_one_wavelength_apart(m: int) -> None:
    spacing = appendix_b_spacing(m, e=0.01, spacing_m=SPACING)
    assert spacing == pytest.approx(m * SPACING, rel=0.02)


@pytest.mark.parametrize("e", [0.1, 0.4])
def test_cluster_grains_rebound_at_e_times_their_closing_speed(e: float) -> None:
    """m = 2: neighbours at +A and -A meet at t_meet = (spacing - d) / 2A = 0.05 s and
    rebound at e (u1 - u2) = 2 e A; at 0.2 s they are 2 e A (t - t_meet) apart (the
    thesis's s = e (u1 - u2) t), and still moving apart."""
    from sandbox.checks.validation import appendix_b_rebound

    r = appendix_b_rebound(e, 0.2)
    assert r.gap_m == pytest.approx(r.gap_expected_m, rel=1e-6)
    assert r.intact == 1.0


def test_clustering_is_lost_above_the_thesis_restitution() -> None:
    """By the thesis's t = 0.29 s a cluster dissolves (its grains meet the next cluster's
    at the void and turn back) once 2 e A (t - t_meet) reaches lambda / 2, i.e. for
    e > spacing / (2 A (t - t_meet)) = 0.4167, the thesis's "~0.4": every cluster is
    intact at e = 0.41 and none at e = 0.42."""
    from sandbox.checks.validation import appendix_b_rebound

    below, above = appendix_b_rebound(0.41, 0.29), appendix_b_rebound(0.42, 0.29)
    assert below.e_lost == pytest.approx(0.002 / (2 * 0.01 * 0.24))
    assert (below.intact, above.intact) == (1.0, 0.0)
