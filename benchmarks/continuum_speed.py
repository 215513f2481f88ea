"""Speed of the conservative continuum scheme, and the ratio to PyClaw on the same problem.

Problem: LWR traffic flow q = u (1 - u) on [-1, 1] with the Riemann data
0.75 | 0.1 (PyClaw's traffic example; ours second order is MUSCL-Hancock with
minmod, PyClaw's is Lax-Wendroff with the minmod limiter), 200 fixed steps at Courant number 0.9
(from the largest |q'| = 1), no viscosity: the explicit part only. Both codes
run here, in one process, taking turns, so the ratio is a like-for-like figure on a
shared machine; each figure is the median of REPEATS tries. Ours runs twice: the numpy
path, and the loop compiled by numba (``GodunovScheme(jit=True)``, when numba is
installed; its one-off compile is not timed).
PyClaw's classic solver (Fortran kernels) is an
optional benchmark-only dependency (``pip install clawpack``, which builds
with gfortran); without it the ratio prints as nan.

Also timed: one implicit viscous step (a banded solve), whose cost per cell
should not grow with the grid (O(N)).

Prints, last, the headline figures (``<path>``: the compiled path when numba is there,
else numpy; ``path=`` says which):
    cell_steps_per_s_1e4=<second-order godunov at 10^4 cells, <path>>
    ratio_vs_pyclaw=<ours / PyClaw classic, both second order, 10^4 cells, <path>>
    ratio_vs_pyclaw_min=<the smallest ratio over 10^3, 10^4, 10^5 cells and both orders>
"""

from __future__ import annotations

import math
import time

import numpy as np

from continuum import jit
from continuum.wave.diagrams import FundamentalDiagram
from continuum.wave.grid import Dirichlet, Grid
from continuum.wave.march import initial_state
from continuum.wave.schemes import GodunovScheme, Problem, diffuse

STEPS = 200
REPEATS = 5
COMPILED = jit.enabled()


def traffic() -> FundamentalDiagram:
    return FundamentalDiagram(
        lambda r: r * (1.0 - r),
        lambda r: 1.0 - 2.0 * r,
        lambda r: -2.0 + 0.0 * r,
        1.0,
        "LWR traffic u(1-u)",
    )


TRAFFIC = traffic()
"""One diagram for every run: the compiled path compiles once per diagram."""


def ours(cells: int, order: int, jit: bool = False) -> float:
    """Seconds for STEPS steps of GodunovScheme(order), one try (the first step, which
    compiles the numba path, is taken before the clock starts)."""
    g = Grid(x_left=-1.0, x_right=1.0, cells=cells)
    p = Problem(TRAFFIC, g, 0.0, Dirichlet(rho=0.75), Dirichlet(rho=0.1))
    scheme = GodunovScheme(order=order, cfl=0.9, jit=jit)
    dt = 0.9 * g.dx / 1.0
    st = initial_state(p, np.where(g.centres < 0, 0.75, 0.1))
    scheme.step(p, st, dt)
    t0 = time.perf_counter()
    for _ in range(STEPS):
        st, _m = scheme.step(p, st, dt)
    return time.perf_counter() - t0


def pyclaw(cells: int, order: int) -> float:
    """Seconds for STEPS steps of PyClaw's ClawSolver1D, one try (nan without clawpack)."""
    try:
        from clawpack import pyclaw as pc
        from clawpack import riemann
    except ImportError:
        return float("nan")
    solver = pc.ClawSolver1D(riemann.traffic_1D)
    solver.order = order
    solver.limiters = pc.limiters.tvd.minmod
    solver.bc_lower[0] = pc.BC.extrap
    solver.bc_upper[0] = pc.BC.extrap
    solver.dt_variable = False
    x = pc.Dimension(-1.0, 1.0, cells, name="x")
    domain = pc.Domain(x)
    state = pc.State(domain, 1)
    xc = state.grid.p_centers[0]
    state.q[0, :] = 0.75 * (xc < 0) + 0.1 * (xc >= 0)
    state.problem_data["efix"] = True
    state.problem_data["umax"] = 1.0
    solver.dt_initial = 0.9 * (2.0 / cells) / 1.0
    solution = pc.Solution(state, domain)
    solver.setup(solution)
    t0 = time.perf_counter()
    for _ in range(STEPS):
        solver.step(solution, take_one_step=True, tstart=0, tend=1)
    return time.perf_counter() - t0


def rates(cells: int, order: int) -> tuple[float, float, float]:
    """Cell-steps per second (ours numpy, ours compiled, PyClaw), each the median of
    REPEATS tries taken in turns (nan where numba or clawpack is missing)."""
    a, b, c = [], [], []
    for _ in range(REPEATS):
        a.append(ours(cells, order))
        b.append(ours(cells, order, jit=True) if COMPILED else math.nan)
        c.append(pyclaw(cells, order))
    work = cells * STEPS
    return work / float(np.median(a)), work / float(np.median(b)), work / float(np.median(c))


def viscous_cost(cells: int) -> float:
    """Seconds per cell of one backward-Euler viscous step (best of REPEATS)."""
    d = traffic()
    g = Grid(x_left=-1.0, x_right=1.0, cells=cells)
    p = Problem(d, g, 1e-3, Dirichlet(rho=0.75), Dirichlet(rho=0.1))
    rho = np.where(g.centres < 0, 0.75, 0.1)
    best = np.inf
    for _ in range(REPEATS):
        t0 = time.perf_counter()
        for _ in range(20):
            diffuse(p, rho, 1e-3, 1.0)
        best = min(best, (time.perf_counter() - t0) / 20)
    return best / cells


def main() -> None:
    rows = []
    print(f"our compiled path: {'numba' if COMPILED else 'not available (pip install numba)'}")
    for cells in (1_000, 10_000, 100_000):
        row: dict[str, float] = {"cells": cells}
        for order in (1, 2):
            row[f"numpy_{order}"], row[f"numba_{order}"], row[f"pyclaw_{order}"] = rates(
                cells, order
            )
        row["viscous_s_per_cell"] = viscous_cost(cells)
        rows.append(row)
        print(
            f"{cells:>7} cells, cell-steps/s: numpy {row['numpy_1']:.3g} (1st) "
            f"{row['numpy_2']:.3g} (2nd); numba {row['numba_1']:.3g} (1st) "
            f"{row['numba_2']:.3g} (2nd); PyClaw {row['pyclaw_1']:.3g} (1st) "
            f"{row['pyclaw_2']:.3g} (2nd); one viscous step "
            f"{row['viscous_s_per_cell'] * 1e9:.1f} ns/cell",
            flush=True,
        )
    best = "numba" if COMPILED else "numpy"
    ratios = {
        (path, r["cells"], order): r[f"{path}_{order}"] / r[f"pyclaw_{order}"]
        for r in rows
        for order in (1, 2)
        for path in ("numpy", "numba")
    }
    for (path, cells, order), value in sorted(ratios.items()):
        print(f"ratio_vs_pyclaw_{path}_{int(cells)}_order{order}={value:.3g}")
    mid = rows[1]
    print(f"ratio_vs_pyclaw_first_order={mid[best + '_1'] / mid['pyclaw_1']:.3g}")
    growth = rows[2]["viscous_s_per_cell"] / rows[0]["viscous_s_per_cell"]
    print(f"viscous_cost_ratio_1e5_vs_1e3={growth:.3g}")
    print(f"cell_steps_per_s_1e4={mid[best + '_2']:.4g}")
    print(f"ratio_vs_pyclaw={mid[best + '_2'] / mid['pyclaw_2']:.3g}")
    print(f"ratio_vs_pyclaw_min_numpy={min(v for k, v in ratios.items() if k[0] == 'numpy'):.3g}")
    print(f"path={best}")
    print(f"ratio_vs_pyclaw_min={min(v for k, v in ratios.items() if k[0] == best):.3g}")


if __name__ == "__main__":
    main()
