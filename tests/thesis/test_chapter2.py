"""Thesis ch. 2: one grain bouncing between the walls of a narrow vertical chute."""

from __future__ import annotations

import numpy as np
import pytest

from sandbox.checks.validation import bouncing_grain, continuum_limit, difference_equations

G = 9.81


def _rel(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.abs(a - b) / np.abs(b)


def test_continuum_limit_is_a_few_percent_at_alpha_0_1() -> None:
    """The thesis: ~2% between the difference equations and their limit after ten
    bounces at alpha = 0.1 (E = 1)."""
    d = difference_equations(0.1, 0.9, 1.0, 0.0, G, 10)
    c = continuum_limit(0.1, 1.0, 1.0, 0.0, G, np.array([1.0]))
    assert 0.01 < _rel(d.v[-1:], c.v)[0] < 0.03


@pytest.mark.parametrize("field", ["u", "v", "y"])
def test_continuum_limit_error_falls_like_alpha(field: str) -> None:
    """At a fixed distance across (h = 1) the limit is first order in alpha: halving
    alpha halves the error (ratio within 10% of 2 once alpha is small)."""
    errors = []
    for alpha in (0.04, 0.02, 0.01, 0.005):
        n = round(1.0 / alpha)
        d = difference_equations(alpha, 1.0 - alpha, 1.0, 0.0, G, n)
        c = continuum_limit(alpha, 1.0, 1.0, 0.0, G, np.array([1.0]))
        errors.append(_rel(getattr(d, field)[-1:], getattr(c, field))[0])
    ratios = np.array(errors[:-1]) / np.array(errors[1:])
    assert np.all(np.diff(errors) < 0)
    assert ratios[-1] == pytest.approx(2.0, rel=0.1)


@pytest.mark.parametrize(("alpha", "e"), [(0.1, 0.9), (0.05, 0.95), (0.02, 0.8)])
def test_sandbox_grain_follows_the_difference_equations_bounce_by_bounce(
    alpha: float, e: float
) -> None:
    """Restitution exact at the wall and free flight between: the sandbox's bounces are
    the recurrences'. The only error is where within a step the contact is resolved:
    at most one step of flight per bounce, so the depth may be off by n v dt."""
    n, dt = 10, 2e-5
    sim = bouncing_grain(alpha, e, 1.0, 0.0, n, g=G, dt_s=dt)
    ref = difference_equations(alpha, e, 1.0, 0.0, G, n)
    assert len(sim.u) == n
    np.testing.assert_allclose(sim.u, ref.u, rtol=1e-9)  # restitution to round-off
    k = np.arange(1, n + 1)
    np.testing.assert_array_less(np.abs(sim.v - ref.v), 2 * k * G * dt)
    np.testing.assert_array_less(np.abs(sim.y - ref.y), 2 * k * ref.v * dt + 1e-12)
