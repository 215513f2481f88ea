"""The compiled flux path (``continuum.jit``, ``GodunovScheme(jit=True)``) against the
numpy path: the same formulas, so the same numbers to round-off."""

from __future__ import annotations

import numpy as np
import pytest

from continuum import jit
from continuum.diagrams import FundamentalDiagram, gamma, thesis_piecewise
from continuum.grid import Dirichlet, Grid, State, Wall
from continuum.march import initial_state
from continuum.schemes import GodunovScheme, Problem

pytest.importorskip("numba")


def traffic() -> FundamentalDiagram:
    return FundamentalDiagram(
        lambda r: r * (1.0 - r), lambda r: 1.0 - 2.0 * r, lambda r: -2.0 + 0.0 * r, 1.0, "LWR"
    )


TRAFFIC = traffic()
GAMMA = gamma()


@pytest.mark.parametrize("diagram", [TRAFFIC, GAMMA], ids=["traffic", "gamma"])
@pytest.mark.parametrize("order,limiter", [(1, "minmod"), (2, "minmod"), (2, "mc")])
@pytest.mark.parametrize("branch", [1, -1])
def test_compiled_fluxes_equal_the_numpy_fluxes(diagram, order, limiter, branch) -> None:
    assert jit.path(diagram) == "numba"
    top = 1.0 if np.isfinite(diagram.rho_max) else 3.0
    rng = np.random.default_rng(order + 10 * (branch + 1))
    g = Grid(x_left=0.0, x_right=1.0, cells=257)
    rho = rng.uniform(0.0, top, g.cells)
    p = Problem(diagram, g, 0.0, Dirichlet(rho=0.3 * top, branch=branch), Wall())
    st = State(rho, np.full(g.cells, branch, dtype=np.int8), 0.0)
    for dt in (None, 0.4 * g.dx):
        ref = GodunovScheme(order=order, limiter=limiter).fluxes(p, st, dt)
        fast = GodunovScheme(order=order, limiter=limiter, jit=True).fluxes(p, st, dt)
        assert not np.shares_memory(ref, fast)
        np.testing.assert_allclose(fast, ref, rtol=1e-14, atol=1e-15)


def test_a_march_is_the_same_on_both_paths() -> None:
    g = Grid(x_left=-1.0, x_right=1.0, cells=400)
    p = Problem(TRAFFIC, g, 0.0, Dirichlet(rho=0.75), Dirichlet(rho=0.1))
    out = []
    for use in (False, True):
        scheme = GodunovScheme(order=2, cfl=0.9, jit=use)
        st = initial_state(p, np.where(g.centres < 0, 0.75, 0.1))
        for _ in range(150):
            st, _ = scheme.step(p, st, 0.9 * g.dx)
        out.append(st.rho)
    np.testing.assert_allclose(out[1], out[0], rtol=1e-13, atol=1e-14)
    assert np.ptp(out[0]) > 0.5  # the Riemann fan is on the grid


def test_a_curve_numba_cannot_compile_keeps_the_numpy_path(monkeypatch) -> None:
    piecewise = thesis_piecewise()  # np.where on arrays of three pieces
    assert jit.path(piecewise) in ("numba", "numpy")
    odd = FundamentalDiagram(
        lambda r: np.asarray([x * (1 - x) for x in np.atleast_1d(r)]).reshape(np.shape(r)),
        lambda r: 1.0 - 2.0 * r,
        lambda r: -2.0 + 0.0 * r,
        1.0,
        "a list comprehension",
    )
    assert jit.path(odd) == "numpy"
    monkeypatch.setenv("CHUTE_NO_JIT", "1")
    assert jit.path(TRAFFIC) == "numpy"
