"""The compiled flux path (:mod:`continuum.wave.compiled`, under the policy of
:mod:`continuum.jit`) against the numpy path: the same numbers bit for bit, and the
numpy path kept wherever they could differ."""

from __future__ import annotations

import numpy as np
import pytest

from continuum.wave import compiled
from continuum.wave.diagrams import FundamentalDiagram, circle, gamma, thesis_piecewise
from continuum.wave.grid import Dirichlet, Grid, State, Wall
from continuum.wave.march import initial_state, march
from continuum.wave.schemes import GodunovScheme, Problem

pytest.importorskip("numba")


def traffic() -> FundamentalDiagram:
    return FundamentalDiagram(
        lambda r: r * (1.0 - r), lambda r: 1.0 - 2.0 * r, lambda r: -2.0 + 0.0 * r, 1.0, "LWR"
    )


TRAFFIC = traffic()
CIRCLE = circle(2.0)


@pytest.mark.parametrize("diagram", [TRAFFIC, CIRCLE], ids=["traffic", "circle"])
@pytest.mark.parametrize("order,limiter", [(1, "minmod"), (2, "minmod"), (2, "mc")])
@pytest.mark.parametrize("branch", [1, -1])
def test_compiled_fluxes_equal_the_numpy_fluxes_bit_for_bit(
    diagram, order, limiter, branch
) -> None:  # type: ignore[no-untyped-def]
    assert compiled.path(diagram) == "numba"
    top = diagram.rho_max
    rng = np.random.default_rng(order + 10 * (branch + 1))
    g = Grid(x_left=0.0, x_right=1.0, cells=257)
    rho = rng.uniform(0.0, top, g.cells)
    p = Problem(diagram, g, 0.0, Dirichlet(rho=0.3 * top, branch=branch), Wall())
    st = State(rho, np.full(g.cells, branch, dtype=np.int8), 0.0)
    for dt in (None, 0.4 * g.dx):
        ref = GodunovScheme(order=order, limiter=limiter, jit=False).fluxes(p, st, dt)
        fast = GodunovScheme(order=order, limiter=limiter).fluxes(p, st, dt)
        assert not np.shares_memory(ref, fast)
        np.testing.assert_array_equal(fast, ref)


def test_a_march_is_the_same_on_both_paths_bit_for_bit(monkeypatch) -> None:  # type: ignore[no-untyped-def]
    """The default scheme (compiled where it may be) against ``CHUTE_NO_JIT=1``."""
    g = Grid(x_left=-1.0, x_right=1.0, cells=400)
    p = Problem(TRAFFIC, g, 1e-4, Dirichlet(rho=0.75), Dirichlet(rho=0.1))
    out = []
    for off in ("1", "0"):
        monkeypatch.setenv("CHUTE_NO_JIT", off)
        assert compiled.path(TRAFFIC) == ("numpy" if off == "1" else "numba")
        st = initial_state(p, np.where(g.centres < 0, 0.75, 0.1))
        out.append(march(p, GodunovScheme(order=2, cfl=0.9), st, [0.0, 0.1, 0.3]).rho)
    np.testing.assert_array_equal(out[1], out[0])
    assert np.ptp(out[0][-1]) > 0.5  # the Riemann fan is on the grid


def test_a_curve_whose_compiled_values_differ_keeps_the_numpy_path() -> None:
    """``exp`` and powers: numba's library and numpy's differ in the last bit at some
    densities, so the gamma diagram (6.11) is marched by numpy."""
    d = gamma()
    probes = np.linspace(0.0, 50.0, 4097)
    numba = pytest.importorskip("numba")
    q = numba.njit(d.curve)  # the curve as the loop would compile it
    assert not np.array_equal(np.array([q(float(r)) for r in probes]), d.q(probes))
    assert compiled.path(d) == "numpy"


def test_a_curve_numba_cannot_compile_keeps_the_numpy_path(monkeypatch) -> None:  # type: ignore[no-untyped-def]
    odd = FundamentalDiagram(
        lambda r: np.asarray([x * (1 - x) for x in np.atleast_1d(r)]).reshape(np.shape(r)),
        lambda r: 1.0 - 2.0 * r,
        lambda r: -2.0 + 0.0 * r,
        1.0,
        "a list comprehension",
    )
    assert compiled.path(odd) == "numpy"
    assert compiled.path(thesis_piecewise()) == "numpy"  # np.where on arrays of three pieces
    monkeypatch.setenv("CHUTE_NO_JIT", "1")
    assert compiled.path(TRAFFIC) == "numpy"
