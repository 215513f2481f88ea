"""The viscous schemes against exact solutions, asymptotics and steady states.

Numerical tolerances here are error bounds of the schemes (grid spacing,
observed orders), not sampling spreads: these runs are deterministic.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import optimize
from scipy.integrate import solve_bvp

from continuum.errors import CFLError, ContinuumError, DiagramError, StateError
from continuum.wave import diagrams as dg
from continuum.wave.grid import Dirichlet, Flux, Grid, State, Wall
from continuum.wave.march import check_state, initial_state, march
from continuum.wave.riemann import solve
from continuum.wave.schemes import GodunovScheme, PolarScheme, Problem, ThesisScheme, make_scheme
from continuum.wave.steady import linear_steady, one_way_steady, two_way_steady

THESIS = dg.thesis_piecewise(6.0)
CIRCLE = dg.circle(2.0)
FIRST = GodunovScheme(order=1, cfl=0.9)
SECOND = GodunovScheme(order=2)


def riemann_run(left, right, cells, scheme, t=0.2, span=(0.0, 15.0), x0=10.0, nu=0.0):  # type: ignore[no-untyped-def]
    g = Grid(x_left=span[0], x_right=span[1], cells=cells)
    p = Problem(
        THESIS,
        g,
        nu,
        Dirichlet(rho=left[0], branch=left[1]),
        Dirichlet(rho=right[0], branch=right[1]),
    )
    x = g.centres
    s0 = initial_state(p, np.where(x < x0, left[0], right[0]), np.where(x < x0, left[1], right[1]))
    return g, march(p, scheme, s0, [t])


def crossing(x: np.ndarray, rho: np.ndarray, level: float) -> float:
    k = int(np.flatnonzero(np.diff(np.sign(rho - level)))[0])
    return float(x[k] + (level - rho[k]) / (rho[k + 1] - rho[k]) * (x[k + 1] - x[k]))


# -- Rankine-Hugoniot ----------------------------------------------------------
@pytest.mark.parametrize("cells", [300, 1200])
def test_translating_shock_position_is_exact_to_grid_accuracy(cells: int) -> None:
    # the thesis case (6.12-6.13) on the branch where 2 | 3 is a shock (see the exact tests)
    u = -float(THESIS.q(3.0) - THESIS.q(2.0))
    for scheme in (FIRST, SECOND):
        g, res = riemann_run((2.0, -1), (3.0, -1), cells, scheme, nu=1e-4)
        err = crossing(g.centres, res.rho[-1], 2.5) - (10.0 + u * 0.2)
        assert abs(err) < 0.5 * g.dx
        assert abs(res.mass_error[-1]) < 1e-12


def test_thesis_scheme_is_not_conservative_and_its_shock_drifts() -> None:
    # documented, not a pass mark: the non-conservative upwind form moves the shock
    # by more than a cell at every resolution (1.0, 1.3, 1.8 cells at 300, 600,
    # 1200) and loses mass through its boundary balance (~1e-3 relative).
    u = -float(THESIS.q(3.0) - THESIS.q(2.0))
    errs = []
    for cells in (300, 1200):
        g, res = riemann_run((2.0, -1), (3.0, -1), cells, ThesisScheme(), nu=1e-4)
        errs.append((crossing(g.centres, res.rho[-1], 2.5) - (10.0 + u * 0.2)) / g.dx)
        assert abs(res.mass_error[-1]) > 1e-4
    assert all(e > 1.0 for e in errs)
    assert errs[1] > errs[0]  # in cells it gets worse as the grid is refined


def test_upper_branch_2_3_spreads_as_the_exact_fan() -> None:
    g, res = riemann_run((2.0, 1), (3.0, 1), 1200, SECOND, x0=4.0, nu=0.0)
    exact = solve(THESIS, (2.0, 1), (3.0, 1)).profile(g.centres - 4.0, 0.2)[0]
    # a captured wave is smeared over a few cells: L1 ~ (cells) * dx * jump, jump = 1
    assert np.sum(np.abs(res.rho[-1] - exact)) * g.dx < 3 * g.dx * 1.0


def test_expansion_fan_of_the_thesis_spreads_right() -> None:
    # (6.14-6.15): 13 | 11 on the lower branch, nu = 1e-4
    g = Grid(x_left=0.0, x_right=5.0, cells=1000)
    p = Problem(THESIS, g, 1e-4, Dirichlet(rho=13.0, branch=-1), Dirichlet(rho=11.0, branch=-1))
    x = g.centres
    ic = np.where(x < 2.5, 13.0, np.where(x > 3.0, 11.0, 13.0 - 2.0 * (x - 2.5) / 0.5))
    res = march(p, SECOND, initial_state(p, ic, -1), [0.1, 0.2])
    widths = [crossing(x, r, 11.1) - crossing(x, r, 12.9) for r in res.rho]
    assert widths[1] > widths[0] > 0.5  # spreads
    # the fan's speeds are 4..8: its ends move right
    assert crossing(x, res.rho[1], 12.9) > crossing(x, res.rho[0], 12.9) > 2.5


# -- orders of convergence -------------------------------------------------------
def _fan_interior_errors(scheme: GodunovScheme, cells_list: list[int]) -> np.ndarray:
    sol = solve(THESIS, (13.0, -1), (11.0, -1))
    t0, t1 = 0.1, 0.5

    def average(x: np.ndarray, dx: float, t: float) -> np.ndarray:
        off = (np.arange(16) + 0.5) / 16 - 0.5
        return sol.profile((x[:, None] + off * dx).ravel(), t)[0].reshape(x.size, 16).mean(1)

    out = []
    for n in cells_list:
        g = Grid(x_left=-2.0, x_right=6.0, cells=n)
        x = g.centres
        p = Problem(THESIS, g, 0.0, Dirichlet(rho=13.0, branch=-1), Dirichlet(rho=11.0, branch=-1))
        s0 = initial_state(p, average(x, g.dx, t0), -1)
        s0.t = t0
        res = march(p, scheme, s0, [t1])
        inside = (x / t1 > 4.5) & (x / t1 < 7.5)  # the smooth part of the fan (speeds 4..8)
        out.append(np.sum(np.abs(res.rho[-1] - average(x, g.dx, t1))[inside]) * g.dx)
    return np.array(out)


def test_fan_converges_at_first_and_second_order() -> None:
    cells = [100, 200, 400]
    e1 = _fan_interior_errors(FIRST, cells)
    e2 = _fan_interior_errors(SECOND, cells)
    r1, r2 = np.log2(e1[:-1] / e1[1:]), np.log2(e2[:-1] / e2[1:])
    assert np.all((r1 > 0.8) & (r1 < 1.4)), r1
    assert r2[-1] > 1.8, r2
    assert np.all(e2 < e1)


def test_riemann_errors_fall_under_refinement() -> None:
    # discontinuous solutions: L1 error ~ dx (about order 1 for both schemes)
    for left, right in (((3.0, 1), (2.0, 1)), ((5.0, 1), (4.0, -1)), ((4.0, -1), (5.0, 1))):
        sol = solve(THESIS, left, right)
        errs = []
        for n in (200, 800):
            g, res = riemann_run(left, right, n, SECOND, t=0.1, span=(-5.0, 5.0), x0=0.0)
            errs.append(np.sum(np.abs(res.rho[-1] - sol.profile(g.centres, 0.1)[0])) * g.dx)
        assert errs[1] < 0.5 * errs[0]


# -- the thesis's asymptotics and steady states ----------------------------------
def _inner_slope() -> float:
    """g2'(0) of the inner layer (thesis 6.4.2): rho = t^(1/2) eta + t^(5/4) g2(eta).

    nu g2'' + (eta/2) g2' - (5/4) g2 = (3/2) eta^(1/2), g2(0) = 0, and g2 matches
    the core (6.25), g2 ~ -(3/2) eta^(1/2) + (3 nu / 16) eta^(-3/2) as eta -> oo.
    """
    nu, top = 1.0, 30.0

    def f(e: np.ndarray, y: np.ndarray) -> np.ndarray:
        return np.vstack([y[1], (1.5 * np.sqrt(e) + 1.25 * y[0] - 0.5 * e * y[1]) / nu])

    def bc(a: np.ndarray, b: np.ndarray) -> np.ndarray:
        return np.array([a[0], b[0] + 1.5 * math.sqrt(top) - 3 * nu / 16 * top**-1.5])

    e = np.linspace(0.0, top, 3001)
    sol = solve_bvp(
        f,
        bc,
        e,
        np.vstack([-1.5 * np.sqrt(e), -0.75 / np.sqrt(e + 1e-3)]),
        tol=1e-5,
        max_nodes=100000,
    )
    assert sol.status == 0
    return float(sol.sol(0.0)[1])


@pytest.mark.parametrize("scheme", [SECOND, ThesisScheme()], ids=["godunov", "thesis"])
def test_small_time_slope_at_the_wall_matches_the_asymptotics(scheme) -> None:  # type: ignore[no-untyped-def]
    # thesis 6.4: flux (6.11), rho(x, 0) = x, rho(0, t) = 0, rho(11, t) = 11, nu = 1;
    # d rho/dx at x = 0 is 1 + t^(3/4) g2'(0) + O(t); within 1% up to t = 0.01 (Fig. 6.9)
    g2 = _inner_slope()
    g = Grid(x_left=0.0, x_right=11.0, cells=5500)
    p = Problem(dg.gamma(), g, 1.0, Dirichlet(rho=0.0), Dirichlet(rho=11.0))
    times = [0.001, 0.002, 0.005, 0.01]
    res = march(p, scheme, initial_state(p, g.centres), times, dt_max=1e-5)
    for t, r in zip(times, res.rho, strict=True):
        slope = (9 * r[0] - r[1]) / (3 * g.dx)  # quadratic through the wall value 0
        assert slope == pytest.approx(1 + t**0.75 * g2, rel=0.01)


def test_linear_steady_state_is_reached_by_both_schemes() -> None:
    # (6.84-6.87): boundary values 1e-3 apart where c0 = Q' = -1, nu = 1
    rho_c = optimize.brentq(lambda r: float(THESIS.dq(np.array([r]))[0]) + 1.0, 6.01, 9.9)
    rl, rr, nu, width = rho_c, rho_c + 1e-3, 1.0, 5.0
    exact = linear_steady(-1.0, nu, 0.0, width, rl, rr)
    for scheme in (SECOND, ThesisScheme()):
        g = Grid(x_left=0.0, x_right=width, cells=200)
        p = Problem(THESIS, g, nu, Dirichlet(rho=rl), Dirichlet(rho=rr))
        res = march(p, scheme, initial_state(p, rl + (rr - rl) * g.centres / width), [20.0])
        rel = np.max(np.abs(res.rho[-1] - exact(g.centres))) / (rr - rl)
        # c varies by |Q''| * 1e-3 ~ 2% across the range: the linear form is good to that
        assert rel < 0.03


@pytest.mark.parametrize(
    ("rl", "rr", "nu"),
    [(2.0, 10.0, 0.02), (4.0, 9.0, 0.02), (9.0, 3.0, 0.01)],
    ids=["compressive", "compressive-2", "sonic-fan"],
)
def test_one_way_steady_states_that_the_thesis_could_not_resolve(
    rl: float, rr: float, nu: float
) -> None:
    # 6.5.2: boundary values on both sides of rho_T, so the upwind direction changes.
    j, xs, rho = one_way_steady(THESIS, 1, rl, rr, nu, 0.0, 1.0, samples=301)
    g = Grid(x_left=0.0, x_right=1.0, cells=100)
    p = Problem(THESIS, g, nu, Dirichlet(rho=rl), Dirichlet(rho=rr))
    res = march(p, SECOND, initial_state(p, rl + (rr - rl) * g.centres), [1.0])
    exact = np.interp(g.centres, xs, rho)
    err = np.sum(np.abs(res.rho[-1] - exact)) * g.dx / abs(rr - rl)
    assert err < 0.01  # the thin layers sit within a cell or two
    if (rl, rr) == (2.0, 10.0):
        # the thesis scheme leaves a spurious standing shock: half the chute wrong
        bad = march(p, ThesisScheme(), initial_state(p, rl + (rr - rl) * g.centres), [1.0])
        assert np.sum(np.abs(bad.rho[-1] - exact)) * g.dx / abs(rr - rl) > 0.3


# -- two-way flow ----------------------------------------------------------------
def _box(cells: int) -> tuple[Problem, np.ndarray, np.ndarray, np.ndarray]:
    nu = 1.0
    g = Grid(x_left=0.0, x_right=2 * math.pi * nu, cells=cells)
    p = Problem(CIRCLE, g, nu, Wall(), Wall())
    ss, br = two_way_steady(2.0, nu, 0.0, g.centres)
    u = g.centres / nu
    # kinked either side of the switch at the centre, same mass (odd about the centre)
    bumps = np.exp(-(((u - math.pi + 0.6) / 0.25) ** 2)) + np.exp(
        -(((u - math.pi - 0.6) / 0.25) ** 2)
    )
    kink = ss + 0.5 * np.sin(u) ** 3 * bumps
    return p, ss, br, kink


def test_two_way_steady_state_persists() -> None:
    errs = []
    for cells in (100, 200):
        p, ss, br, _ = _box(cells)
        for scheme in (SECOND, PolarScheme(dt=1e-3)):
            res = march(p, scheme, initial_state(p, ss, br), [1.0])
            err = np.sum(np.abs(res.rho[-1] - ss)) * p.grid.dx
            if scheme is SECOND:
                errs.append(err)
            assert err < 5e-3
    assert errs[1] < 0.3 * errs[0]  # the godunov state's offset is the O(dx^2) grid error


def test_kinked_two_way_state_relaxes_to_the_sinusoid() -> None:
    # Figs. 7.27-7.28. The reference is the sinusoid marched by the same scheme
    # (its grid-level steady state, within O(dx) of (7.107) for first order)
    p, ss, br, kink = _box(100)
    times = [0.0, 1.0, 10.0, 30.0]
    for scheme in (FIRST, PolarScheme(dt=1e-2)):
        res = march(p, scheme, initial_state(p, kink, br), times)
        ref = march(p, scheme, initial_state(p, ss, br), times)
        dist = [np.sum(np.abs(r - s)) * p.grid.dx for r, s in zip(res.rho, ref.rho, strict=True)]
        assert all(b < a for a, b in zip(dist[:-1], dist[1:], strict=True))
        assert dist[-1] < 0.1 * dist[0]


def test_polar_scheme_refuses_a_switch_without_the_7_101_slope() -> None:
    p, ss, br, _ = _box(100)
    steep = 2.0 * (1 + np.cos(2 * p.grid.centres)) / 2  # theta_x = -2/nu at the switches
    with pytest.raises(ContinuumError, match="7.101"):
        march(
            p,
            PolarScheme(dt=1e-2),
            initial_state(p, steep, np.where(np.sin(2 * p.grid.centres) > 0, -1, 1)),
            [0.1],
        )


@pytest.mark.parametrize(
    "scheme",
    [
        GodunovScheme(order=1, cfl=0.9),
        GodunovScheme(order=2),
        GodunovScheme(order=2, limiter="mc", diffusion="backward-euler"),
    ],
    ids=["first", "second", "mc-be"],
)
@pytest.mark.parametrize("diagram", [THESIS, CIRCLE], ids=["thesis", "circle"])
def test_closed_box_conserves_mass_to_round_off(scheme: GodunovScheme, diagram) -> None:  # type: ignore[no-untyped-def]
    g = Grid(x_left=0.0, x_right=1.0, cells=120)
    p = Problem(diagram, g, 1e-3, Wall(), Wall())
    rng = np.random.default_rng(11)
    rho = rng.uniform(0.05, 0.95, g.cells) * diagram.rho_max
    br = rng.choice(np.array([1, -1], dtype=np.int8), g.cells)
    res = march(p, scheme, initial_state(p, rho, br), [0.02, 0.05])
    assert np.all(res.entered == 0.0)
    assert np.max(np.abs(res.mass_error)) < 1e-12
    assert res.rho.min() >= 0 and res.rho.max() <= diagram.rho_max


def test_non_conservative_schemes_report_their_drift_in_a_closed_box() -> None:
    # thesis and polar schemes have no flux form: their mass error is measured, not zero
    p, ss, br, kink = _box(100)
    res = march(p, PolarScheme(dt=1e-3), initial_state(p, kink, br), [0.5])
    assert abs(res.mass_error[-1]) > 1e-8


def test_vanishing_viscosity_approaches_the_branch_switching_solutions() -> None:
    for left, right in (((5.0, 1), (4.0, -1)), ((4.0, -1), (5.0, 1))):
        sol = solve(THESIS, left, right)
        errs = []
        for nu in (3e-2, 1e-2, 3e-3):
            g, res = riemann_run(left, right, 1600, SECOND, t=0.1, span=(-4.0, 4.0), x0=0.0, nu=nu)
            errs.append(np.sum(np.abs(res.rho[-1] - sol.profile(g.centres, 0.1)[0])) * g.dx)
        assert errs[0] > errs[1] > errs[2]


def test_clash_builds_a_jam_and_keeps_labels() -> None:
    g, res = riemann_run((5.0, 1), (4.0, -1), 400, FIRST, t=0.1, span=(-4.0, 4.0), x0=0.0)
    x = g.centres
    assert res.rho[-1][np.abs(x) < 0.05].min() > 14.0  # near rho_max at the clash
    assert set(res.branch[-1][x < -0.1]) == {1} and set(res.branch[-1][x > 0.1]) == {-1}


def test_jam_releases_grains_through_the_cusp_rule() -> None:
    # a jammed block of leftward grains, empty cells labelled +1 on its left, a wall
    # on its right: the empty (cusp) cells take the direction of the grains that
    # reach them (-1) and the jam drains leftward through the rho_max cusp
    g = Grid(x_left=0.0, x_right=1.0, cells=100)
    p = Problem(THESIS, g, 0.0, Flux(q=0.0), Wall())
    x = g.centres
    rho = np.where(x > 0.5, 15.0, 0.0)
    res = march(p, FIRST, initial_state(p, rho, np.where(x > 0.5, -1, 1)), [0.01])
    reached = (x < 0.5) & (res.rho[-1] > 0)
    assert reached.sum() > 5  # grains left the jam moving left
    assert set(res.branch[-1][reached]) == {-1}
    assert set(res.branch[-1][(x < 0.5) & ~reached]) == {1}  # untouched cells keep +1
    assert abs(res.mass_error[-1]) < 1e-12


# -- bad input and failures ------------------------------------------------------
def test_bad_input_is_refused_with_a_message() -> None:
    with pytest.raises(ContinuumError, match="grid.cells"):
        Grid(x_left=0.0, x_right=1.0, cells=0)
    with pytest.raises(ContinuumError, match="x_right"):
        Grid(x_left=1.0, x_right=1.0, cells=10)
    g = Grid(x_left=0.0, x_right=1.0, cells=10)
    with pytest.raises(ContinuumError, match="nu"):
        Problem(THESIS, g, -1.0, Wall(), Wall())
    with pytest.raises(DiagramError, match="left boundary rho"):
        Problem(THESIS, g, 0.0, Dirichlet(rho=20.0), Wall())
    p = Problem(THESIS, g, 0.0, Wall(), Wall())
    with pytest.raises(DiagramError, match="initial rho"):
        initial_state(p, np.full(10, 15.5))
    with pytest.raises(ContinuumError, match="closed diagram"):
        march(
            Problem(dg.gamma(), g, 0.0, Wall(), Wall()),
            FIRST,
            initial_state(Problem(dg.gamma(), g, 0.0, Wall(), Wall()), 1.0, -1),
            [0.1],
        )
    with pytest.raises(ContinuumError, match="one branch"):
        march(p, ThesisScheme(), initial_state(p, 5.0, np.r_[[1] * 5, [-1] * 5]), [0.1])
    with pytest.raises(ContinuumError, match="circle"):
        march(p, PolarScheme(), initial_state(p, 5.0), [0.1])
    with pytest.raises(ContinuumError, match="times"):
        march(p, FIRST, initial_state(p, 5.0), [0.2, 0.1])
    with pytest.raises(ContinuumError, match="scheme.order"):
        make_scheme("godunov", order=3)
    with pytest.raises(ContinuumError, match="scheme.name"):
        make_scheme("lax-wendroff")
    with pytest.raises(ContinuumError, match="scheme.typo"):
        make_scheme("godunov", typo=1)


def test_bad_state_names_time_and_place() -> None:
    g = Grid(x_left=0.0, x_right=1.0, cells=10)
    p = Problem(THESIS, g, 0.0, Wall(), Wall())
    rho = np.full(10, 5.0)
    rho[3] = np.nan
    with pytest.raises(StateError, match=r"t = 0.25, x = 0.35"):
        check_state(p, State(rho, np.ones(10, dtype=np.int8), 0.25))
    rho[3] = 15.1
    with pytest.raises(StateError, match="left \\[0, 15\\]"):
        check_state(p, State(rho, np.ones(10, dtype=np.int8), 0.25))


def test_a_step_that_cannot_meet_the_cfl_limit_raises() -> None:
    class Accelerating(GodunovScheme):
        """Every step's new state claims to need a step 10x shorter."""

        def max_dt(self, problem, state):  # type: ignore[no-untyped-def]
            return 1e-3 if state.t == 0 else 1e-300

    g = Grid(x_left=0.0, x_right=1.0, cells=10)
    p = Problem(THESIS, g, 0.0, Wall(), Wall())
    with pytest.raises(CFLError, match="Courant"):
        march(p, Accelerating(), initial_state(p, 5.0), [0.1])
