"""Thesis App. A: each head-on hit passes (1 + e) / 2 of the speed on."""

from __future__ import annotations

import numpy as np
import pytest

from sandbox.checks.validation import appendix_a


@pytest.mark.parametrize("e", [0.1, 0.25, 0.4, 0.9, 1.0])
def test_leftmost_particle_speed_is_the_power_law(e: float) -> None:
    n = 20
    speeds = appendix_a(e, n)
    assert len(speeds) == n
    expected = ((1 + e) / 2) ** np.arange(1, n + 1)
    np.testing.assert_allclose(speeds, expected, rtol=1e-6)
