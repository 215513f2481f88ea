"""Thesis App. B: a periodic feed u = A cos(k x) forms clusters one wavelength apart.

Oracle (REFERENCE.md section 3): with lambda = m d (d the grain spacing) and
e -> 0, clusters form at the roots of u where u falls, one per wavelength, so
their spacing is m d: 0.0040, 0.0060, 0.0080 m for m = 2, 3, 4 (the thesis
observed 0.0039, 0.0057, 0.0075 m at e = 0.01, Table B.1). For e > 0 the
spacing shrinks by about s = e (u1 - u2) t, here at most 0.01 * 0.02 * 0.3 =
6e-5 m, so the expected spacing is m d to within 2%.
"""

from __future__ import annotations

import pytest

from sandbox.validation import appendix_b_spacing

SPACING = 0.002


@pytest.mark.parametrize("m", [2, 3, 4])
def test_cosine_feed_clusters_one_wavelength_apart(m: int) -> None:
    spacing = appendix_b_spacing(m, e=0.01, spacing_m=SPACING)
    assert spacing == pytest.approx(m * SPACING, rel=0.02)
