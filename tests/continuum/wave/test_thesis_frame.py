"""The thesis's model between moving walls (``continuum.wave.thesis_frame``): fixed walls give
the fixed-width march, the frame term alone keeps the lab density (closed forms for
walls that move apart and that close in), and grains are kept to round-off."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.special import erf

from continuum.kinetic.frame import fixed_frame
from continuum.wave import diagrams
from continuum.wave.grid import Grid, State, Wall
from continuum.wave.march import march
from continuum.wave.schemes import GodunovScheme, Problem
from continuum.wave.thesis_frame import cumulative, march_frame, remap

_TOP, _K = 1e6, 1e-15
STILL = diagrams.from_formula(
    lambda r: _K * r * (_TOP - r) / _TOP,
    _TOP,
    dq=lambda r: _K * (_TOP - 2.0 * r) / _TOP,
    d2q=lambda r: np.full_like(np.asarray(r, dtype=float), -2.0 * _K / _TOP),
    name="next to no flux",
)
"""A diagram whose flux moves grains by less than 1e-12 of a cell over these tests: the
frame alone moves them (in xi)."""


def test_cumulative_integrates_the_limited_linear_profile() -> None:
    r = np.array([1.0, 3.0, 2.0, 0.0, 5.0])
    faces = np.arange(6) / 5
    assert np.allclose(cumulative(r, faces), np.concatenate([[0], np.cumsum(r) / 5]), atol=1e-15)
    # inside cell 1 (between 1 and 2 a rising slope is limited to min(2, -1) -> 0)
    assert cumulative(r, np.array([0.3]))[0] == pytest.approx(0.2 + 3.0 * 0.1, abs=1e-15)
    # cell 0 has no slope (an end cell); a rising one: cells 1 2 3 of [0, 1, 2, 3, 4]
    r2 = np.array([0.0, 1.0, 2.0, 3.0, 4.0])
    # in cell 2 the profile is 2 + 5 (z - 0.5): the integral from 0.4 to 0.5 is 0.2 - 0.025
    got = cumulative(r2, np.array([0.5]))[0] - cumulative(r2, np.array([0.4]))[0]
    assert got == pytest.approx(0.2 - 0.025, abs=1e-15)


def test_fixed_walls_give_the_fixed_width_march() -> None:
    d = diagrams.thesis_piecewise()
    w, n, nu = 0.3, 60, 1e-5
    x = (np.arange(n) + 0.5) * w / n
    rho0 = 5.0 + 4.0 * np.sin(20.0 * x)
    times = [0.0, 0.004, 0.01]
    got = march_frame(d, nu, fixed_frame(w), w * rho0, 1, times, GodunovScheme(order=2))
    # the same steps: the frame march lands on every 5 ms
    p = Problem(d, Grid(x_left=0.0, x_right=w, cells=n), nu, Wall(), Wall())
    grid_t = [0.0, 0.004, 0.009, 0.01]
    ref = march(p, GodunovScheme(order=2), State(rho0.copy(), np.ones(n, np.int8), 0.0), grid_t)
    assert np.allclose(got.R[1] / w, ref.rho[1], rtol=1e-12, atol=1e-12)
    assert np.allclose(got.R[2] / w, ref.rho[3], rtol=1e-12, atol=1e-12)


def _bump_cells(left: float, w: float, n: int, s: float) -> np.ndarray:
    """Exact cell averages per unit xi of the lab density exp(-x^2 / (2 s^2)) between
    walls (left, w): R = w rho, averaged over each cell."""
    faces = left + np.arange(n + 1) / n * w
    mass = np.sqrt(np.pi / 2) * s * erf(faces / (np.sqrt(2) * s))
    return np.diff(mass) * n


@pytest.mark.parametrize("n", [100, 200, 400])
def test_walls_moving_apart_keep_the_lab_density(n: int) -> None:
    """No flux, no viscosity, walls from [-0.1, 0.1] to [-0.2, 0.2] (never touching the
    bump): the lab density stays, so R(xi, t) = w(t) rho0(l + xi w) (closed form)."""
    s = 0.02
    walls = lambda t: (-0.1 - 0.5 * t, 0.2 + 1.0 * t, -0.5, 1.0)  # noqa: E731
    r0 = _bump_cells(*walls(0.0)[:2], n, s)
    got = march_frame(STILL, 0.0, walls, r0, 1, [0.0, 0.1, 0.2], GodunovScheme(order=2))
    exact = _bump_cells(*walls(0.2)[:2], n, s)
    err = float(np.sum(np.abs(got.R[-1] - exact)) / np.sum(exact))
    assert math.isclose(float(np.sum(got.R[-1])), float(np.sum(r0)), rel_tol=1e-13)
    assert got.R.min() >= 0.0
    assert err < 0.05, err  # the rate is checked below


def test_the_error_of_the_remap_falls_with_the_cells() -> None:
    s = 0.02
    walls = lambda t: (-0.1 - 0.5 * t, 0.2 + 1.0 * t, -0.5, 1.0)  # noqa: E731
    errs = []
    for n in (100, 200, 400):
        r0 = _bump_cells(*walls(0.0)[:2], n, s)
        got = march_frame(STILL, 0.0, walls, r0, 1, [0.0, 0.2], GodunovScheme(order=2))
        exact = _bump_cells(*walls(0.2)[:2], n, s)
        errs.append(float(np.sum(np.abs(got.R[-1] - exact)) / np.sum(exact)))
    # second order (the piecewise-linear remap; 5.9e-3, 1.5e-3, 3.6e-4 measured): the
    # error falls by more than 3 at each halving, to below 1e-3 at 400 cells
    assert errs[0] / errs[1] > 3 and errs[1] / errs[2] > 3, errs
    assert errs[2] < 1e-3, errs


def test_closing_walls_sweep_the_grains_into_the_end_cells() -> None:
    """Uniform lab density c between walls closing at a each: the interior keeps c (R =
    w c), and each end cell holds the c a t grains its wall swept, exactly."""
    c, a, w0, n, t1 = 100.0, 0.05, 0.3, 50, 0.4
    walls = lambda t: (a * t, w0 - 2.0 * a * t, a, -2.0 * a)  # noqa: E731
    got = march_frame(STILL, 0.0, walls, np.full(n, w0 * c), 1, [0.0, t1], GodunovScheme())
    w1 = w0 - 2 * a * t1
    r = got.R[-1]
    assert np.allclose(r[1:-1], w1 * c, rtol=1e-12)
    assert r[0] / n == pytest.approx(w1 * c / n + c * a * t1, rel=1e-12)
    assert r[-1] / n == pytest.approx(w1 * c / n + c * a * t1, rel=1e-12)
    assert float(np.sum(r)) / n == pytest.approx(w0 * c, rel=1e-14)


def test_a_real_diagram_between_tapering_walls_keeps_its_grains() -> None:
    d = diagrams.thesis_piecewise()
    n, w0 = 80, 0.3
    walls = lambda t: (0.1 * t, w0 - 0.2 * t, 0.1, -0.2)  # noqa: E731
    xi = (np.arange(n) + 0.5) / n
    r0 = w0 * (4.0 + 3.0 * np.cos(9.0 * xi))
    got = march_frame(d, 1e-5, walls, r0, np.where(xi < 0.5, 1, -1), [0.0, 0.1, 0.3],
                      GodunovScheme(order=2))  # fmt: skip
    assert got.R.min() >= 0.0
    kept = np.sum(got.R, axis=1) / n
    assert kept[-1] == pytest.approx(kept[0] * (1 - got.clipped), rel=1e-12)
    assert got.clipped < 1e-3  # the cap hardly acts on this profile


def test_remap_of_the_same_frame_is_the_identity() -> None:
    r = np.random.default_rng(1).random(30)
    assert np.array_equal(remap(r, (0.1, 0.2), (0.1, 0.2)), r)
