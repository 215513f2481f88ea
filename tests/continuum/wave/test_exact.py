"""Fundamental diagrams and the exact Riemann solver, against closed forms and brute force."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import integrate, optimize

from continuum.errors import ContinuumError, DiagramError
from continuum.wave import diagrams as dg
from continuum.wave.riemann import parse_state, solve

THESIS = dg.thesis_piecewise(6.0)
CIRCLE = dg.circle(2.0)


# -- diagrams ---------------------------------------------------------------
def test_thesis_constants_match_value_and_slope_at_the_joints() -> None:
    d = THESIS
    eps = 1e-7
    for joint, value, slope in ((1.0, 1.0, 4.0), (10.0, 25.0, -10.0)):
        lo, hi = d.q(np.array([joint - eps, joint + eps]))
        assert lo == pytest.approx(value, abs=1e-5) and hi == pytest.approx(value, abs=1e-5)
        dlo, dhi = d.dq(np.array([joint - eps, joint + eps]))
        assert dlo == pytest.approx(slope, abs=1e-4) and dhi == pytest.approx(slope, abs=1e-4)
    assert d.rho_t == pytest.approx(6.0, abs=1e-9)
    assert float(d.dq(np.array([6.0]))[0]) == pytest.approx(0.0, abs=1e-9)
    # one maximum, an inflexion toward each end (thesis ch. 5, docs/theory/continuum.md §5)
    assert d.q_max == pytest.approx(77.4609, abs=1e-3)
    assert len(d.inflexions) == 2
    assert d.inflexions[0] == pytest.approx(2.98, abs=0.01)
    assert d.inflexions[1] == pytest.approx(8.625, abs=0.01)
    assert d.closed


@pytest.mark.parametrize("rho_t", [2.0, 3.0, 4.0, 5.0])
def test_thesis_diagram_with_two_maxima_or_negative_flux_is_refused(rho_t: float) -> None:
    with pytest.raises(DiagramError, match="rho_t"):
        dg.thesis_piecewise(rho_t)


def test_gamma_maximum_and_inflexions_are_the_closed_forms() -> None:
    d = dg.gamma()
    # Q' = 0 at 3/2; Q'' = 0 where rho^2 - 3 rho + 3/4 = 0
    assert d.rho_t == pytest.approx(1.5, abs=1e-9)
    roots = sorted(np.roots([1.0, -3.0, 0.75]))
    assert d.inflexions == pytest.approx(roots, abs=1e-9)
    assert not d.closed


def test_circle_is_the_polar_parametrisation() -> None:
    t = np.linspace(0.1, math.pi - 0.1, 50)
    a = 1.0
    rho = a * (1 + np.cos(t))
    np.testing.assert_allclose(CIRCLE.q(rho), a * np.sin(t), atol=1e-12)
    np.testing.assert_allclose(CIRCLE.dq(rho), -np.cos(t) / np.sin(t), rtol=1e-10)  # c = -cot
    assert CIRCLE.infinite_cusp_slope and CIRCLE.closed


def test_formula_derivatives_from_scipy_match_the_analytic_ones() -> None:
    d = dg.from_formula(lambda r: r * (4.0 - r) ** 2, 4.0)
    r = np.linspace(0.0, 4.0, 41)
    np.testing.assert_allclose(d.dq(r), (4 - r) ** 2 - 2 * r * (4 - r), atol=1e-6)
    np.testing.assert_allclose(d.d2q(r), -4 * (4 - r) + 2 * r, atol=1e-4)
    assert d.rho_t == pytest.approx(4.0 / 3.0, abs=1e-8)


def test_table_reproduces_a_sampled_circle() -> None:
    r = np.linspace(0.0, 2.0, 401)
    d = dg.from_table(r, CIRCLE.q(r))
    probe = np.linspace(0.05, 1.95, 97)
    # PCHIP error on a smooth curve is O(h^3) away from the square-root cusps
    np.testing.assert_allclose(d.q(probe), CIRCLE.q(probe), atol=2e-3)
    assert d.rho_t == pytest.approx(1.0, abs=1e-3)


@pytest.mark.parametrize(
    ("make", "match"),
    [
        (
            lambda: dg.from_formula(lambda r: r * (4 - r) * (r - 0.5), 4.0),
            "< 0 on the upper branch",
        ),
        (lambda: dg.from_formula(lambda r: 1.0 + r * (4.0 - r), 4.0), "Q\\(0\\)"),
        (lambda: dg.from_formula(lambda r: np.sin(2 * np.pi * r / 4) ** 2, 4.0), "one maximum"),
        (lambda: dg.from_table([0.5, 1, 2], [0, 1, 0]), "start at 0"),
        (lambda: dg.from_table([0, 1], [0, 1]), "length >= 3"),
        (lambda: dg.named("parabola"), "thesis, gamma, circle"),
    ],
)
def test_bad_diagrams_are_refused_with_a_message(make, match: str) -> None:  # type: ignore[no-untyped-def]
    with pytest.raises(DiagramError, match=match):
        make()


def test_read_table_from_csv(tmp_path) -> None:  # type: ignore[no-untyped-def]
    path = tmp_path / "measured.csv"
    path.write_text("rho,q\n0,0\n1,3\n2,4\n3,3\n4,0\n")
    d = dg.named(str(path))
    assert d.rho_max == 4.0 and d.q_max == pytest.approx(4.0)
    bad = tmp_path / "bad.csv"
    bad.write_text("density,flux\n0,0\n1,1\n2,0\n")
    with pytest.raises(DiagramError, match="rho,q"):
        dg.read_table(bad)


@pytest.mark.parametrize("diagram", [THESIS, CIRCLE], ids=["thesis", "circle"])
def test_godunov_flux_equals_brute_force_min_max(diagram: dg.FundamentalDiagram) -> None:
    rng = np.random.default_rng(7)
    lft, rgt = rng.uniform(0, diagram.rho_max, (2, 300))
    up = diagram.godunov(lft, rgt, 1)
    down = diagram.godunov(lft, rgt, -1)
    for i in range(lft.size):
        s = np.linspace(min(lft[i], rgt[i]), max(lft[i], rgt[i]), 4001)
        s = np.union1d(s, [diagram.rho_t] if s[0] < diagram.rho_t < s[-1] else [])
        q = diagram.q(s)
        # Godunov: min of f over [l, r] if l <= r, max over [r, l] otherwise
        want_up = q.min() if lft[i] <= rgt[i] else q.max()
        want_down = (-q).min() if lft[i] <= rgt[i] else (-q).max()
        assert up[i] == pytest.approx(want_up, abs=1e-9 * diagram.q_max)
        assert down[i] == pytest.approx(want_down, abs=1e-9 * diagram.q_max)


def test_max_speed_includes_the_inflexion() -> None:
    # on [2, 4] the largest |Q'| is at the inflexion near 2.98, not at an end
    ends = np.abs(THESIS.dq(np.array([2.0, 4.0]))).max()
    s = float(THESIS.max_speed(np.array([2.0]), np.array([4.0]))[0])
    peak = float(np.abs(THESIS.dq(np.linspace(2, 4, 20001))).max())
    assert s > ends
    assert s == pytest.approx(peak, rel=1e-6)


# -- the exact Riemann solver ------------------------------------------------
def _mass_error(sol, x_half: float = 60.0) -> float:  # type: ignore[no-untyped-def]
    """int rho(x, 1) over [-X, X] against X (rho_l + rho_r) + q_l - q_r.

    Piecewise: constant states exactly; over a fan x/t = s Q'(rho), so
    int rho dxi = int rho s Q''(rho) drho (quad over the diagram, not over the
    solver's inversion of Q', which is checked on its own below).
    """
    d = sol.diagram
    total, x = 0.0, -x_half
    rho_now = sol.left.rho
    for p in sol.pieces:
        total += rho_now * (p.s_a - x)
        if p.kind == "fan":
            val, _ = integrate.quad(
                lambda r, b=p.branch: r * b * float(d.d2q(np.array([r]))[0]),
                p.rho_a,
                p.rho_b,
                points=[q for q in (1.0, 10.0) if min(p.rho_a, p.rho_b) < q < max(p.rho_a, p.rho_b)]
                or None,
                limit=200,
            )
            total += val
        x = p.s_b
        rho_now = p.rho_b
    total += sol.right.rho * (x_half - x)
    ql = float(d.flux(sol.left.rho, sol.left.branch))
    qr = float(d.flux(sol.right.rho, sol.right.branch))
    return total - (x_half * (sol.left.rho + sol.right.rho) + ql - qr)


def _cases() -> list[tuple[dg.FundamentalDiagram, tuple[float, int], tuple[float, int]]]:
    rng = np.random.default_rng(2026)
    out = []
    for d in (THESIS, CIRCLE):
        for _ in range(12):
            rl, rr = rng.uniform(0.02, 0.98, 2) * d.rho_max
            bl, br = rng.choice([1, -1], 2)
            out.append((d, (float(rl), int(bl)), (float(rr), int(br))))
    return out


@pytest.mark.parametrize(("d", "left", "right"), _cases())
def test_every_wave_satisfies_rankine_hugoniot_entropy_and_mass(d, left, right) -> None:  # type: ignore[no-untyped-def]
    sol = solve(d, left, right)
    assert sol.verify() == []
    # round-off and quad's error on the fans are far below this (relative to the mass)
    assert abs(_mass_error(sol)) < 1e-9 * 120 * d.rho_max
    # inside every fan the density is the inverse of the wave speed
    for p in sol.pieces:
        if p.kind == "fan" and math.isfinite(p.s_b) and p.s_b > p.s_a:
            xi = np.linspace(p.s_a, p.s_b, 13)[1:-1]
            rho, br = sol.density(xi)
            np.testing.assert_allclose(br * d.dq(rho), xi, rtol=1e-9, atol=1e-9 * d.q_max)


@pytest.mark.parametrize(("d", "left", "right"), _cases())
def test_godunov_flux_is_the_exact_flux_at_the_jump(d, left, right) -> None:  # type: ignore[no-untyped-def]
    sol = solve(d, left, right)
    exact = float(sol.flux(np.array([0.0]))[0])
    if left[1] == right[1]:
        assert float(d.godunov(left[0], right[0], left[1])) == pytest.approx(exact, abs=1e-9)
    else:  # opposite branches: the solution sits at a cusp at x/t = 0 (zero flux)
        assert exact == pytest.approx(0.0, abs=1e-9 * d.q_max)


def test_clash_of_dense_states_is_one_fan_through_rho_max() -> None:
    # thesis Figs. 5.10-5.11: rho_IR < rho_1, rho_2: a hump of density, stationary at rho_max
    sol = solve(THESIS, (12.0, 1), (13.0, -1))
    (w,) = sol.waves
    assert w.kind == "fan" and w.through == "rho_max"
    # speeds are Q' at the end states: Q = (15 - rho)^2 there
    assert w.speeds == pytest.approx((-2 * 3.0, 2 * 2.0))
    rho, br = sol.density(np.array([-1e-9, 0.0, 1e-9]))
    assert rho == pytest.approx([15.0, 15.0, 15.0], abs=1e-6)
    assert (int(br[0]), int(br[2])) == (1, -1)  # x/t = 0 itself is the cusp: both branches


def test_clash_below_the_inflexion_is_shock_fan_shock_with_tangent_chords() -> None:
    # thesis Figs. 5.12-5.15: chords from each state tangent to the curve
    rl, rr = 5.0, 4.0
    sol = solve(THESIS, (rl, 1), (rr, -1))
    kinds = [w.kind for w in sol.waves]
    assert kinds == ["shock", "fan", "shock"]
    assert sol.waves[1].through == "rho_max"
    q, dq = THESIS.q, THESIS.dq

    def tangent(r0: float) -> float:  # independent solve: Q'(p)(p - r0) = Q(p) - Q(r0)
        def g(p: float) -> float:
            return float(
                dq(np.array([p]))[0] * (p - r0) - (q(np.array([p]))[0] - q(np.array([r0]))[0])
            )

        return optimize.brentq(g, THESIS.inflexions[1] + 1e-9, 14.999)

    assert sol.waves[0].right.rho == pytest.approx(tangent(rl), abs=1e-7)
    assert sol.waves[2].left.rho == pytest.approx(tangent(rr), abs=1e-7)
    assert sol.waves[0].speed == pytest.approx(float(dq(np.array([tangent(rl)]))[0]), abs=1e-6)


def test_separation_is_shock_fan_shock_through_zero() -> None:
    # thesis Figs. 5.16-5.18: a void opens at x/t = 0
    sol = solve(THESIS, (4.0, -1), (5.0, 1))
    assert [w.kind for w in sol.waves] == ["shock", "fan", "shock"]
    assert sol.waves[1].through == "zero"
    assert float(sol.density(np.array([0.0]))[0][0]) == pytest.approx(0.0, abs=1e-6)
    assert sol.waves[0].speed < 0 < sol.waves[2].speed


def test_circle_clash_is_two_shocks_around_a_growing_jam() -> None:
    rl, rr = 1.5, 0.5
    sol = solve(CIRCLE, (rl, 1), (rr, -1))
    assert [w.kind for w in sol.waves] == ["shock", "shock"]
    ql, qr = float(CIRCLE.q(rl)), float(CIRCLE.q(rr))
    assert sol.waves[0].speed == pytest.approx(-ql / (2.0 - rl))
    assert sol.waves[1].speed == pytest.approx(qr / (2.0 - rr))
    assert float(sol.density(np.array([0.0]))[0][0]) == 2.0


def test_one_branch_shock_and_fan_of_the_thesis_cases() -> None:
    # (6.12-6.13) states 2 | 3: Q is convex on [2, 2.98], so on the upper branch this
    # is a fan (then a short shock), and on the lower branch a shock moving left at
    # -(Q(3) - Q(2)): the left-moving steepening jump the thesis shows.
    up = solve(THESIS, (2.0, 1), (3.0, 1))
    assert up.waves[0].kind == "fan"
    down = solve(THESIS, (2.0, -1), (3.0, -1))
    (w,) = down.waves
    assert w.kind == "shock"
    assert w.speed == pytest.approx(-float(THESIS.q(3.0) - THESIS.q(2.0)))
    # (6.14-6.15) 13 | 11 on the lower branch: a fan spreading right, speeds 2(15 - rho)
    (fan,) = solve(THESIS, (13.0, -1), (11.0, -1)).waves
    assert fan.kind == "fan" and fan.speeds == pytest.approx((4.0, 8.0))


def test_state_at_a_cusp_takes_the_other_branch() -> None:
    sol = solve(THESIS, (15.0, 1), (4.0, -1))  # a jam releasing leftward grains
    assert all(w.left.branch == -1 for w in sol.waves)
    assert sol.verify() == []


def test_bad_riemann_input() -> None:
    with pytest.raises(DiagramError, match="left density"):
        solve(THESIS, (16.0, 1), (3.0, 1))
    with pytest.raises(ContinuumError, match="branch"):
        solve(THESIS, (3.0, 0), (3.0, 1))
    with pytest.raises(ContinuumError, match="closed diagram"):
        solve(dg.gamma(), (1.0, 1), (2.0, -1))
    with pytest.raises(ContinuumError, match="state"):
        parse_state("three+")
    assert parse_state("13-") == (13.0, -1) and parse_state(" 2.5 ") == (2.5, 1)


def test_json_form_of_waves() -> None:
    out = solve(THESIS, (5.0, 1), (4.0, -1)).to_dict()
    kinds = [w["kind"] for w in out["waves"]]  # type: ignore[index]
    assert kinds == ["shock", "fan", "shock"]
    first = out["waves"][0]  # type: ignore[index]
    assert set(first) >= {"kind", "speed", "left", "right"}
    assert first["left"] == {"rho": 5.0, "branch": "+"}
    assert len(out["waves"][1]["speeds"]) == 2  # type: ignore[index]


@pytest.mark.parametrize("tiny", [1e-15, 1e-12, 1e-10, 1e-7, 1e-4, 1e-2])
@pytest.mark.parametrize("name", ["circle", "thesis"])
def test_densities_within_round_off_of_a_cusp_snap_to_it(tiny: float, name: str) -> None:
    """Found by hypothesis: 1e-10+ | 0+ on the circle gave 778 waves that failed their
    own checks. A density within CUSP_TOL * rho_max of a cusp is at the cusp."""
    from continuum.wave.diagrams import named
    from continuum.wave.problem import CUSP_TOL

    d = named(name)
    for left, right in (((tiny, 1), (0.0, 1)), ((d.rho_max - tiny, 1), (d.rho_max, -1))):
        sol = solve(d, left, right)
        assert sol.verify() == []
        assert len(sol.waves) <= 1
        snapped = tiny <= CUSP_TOL * d.rho_max
        assert (sol.left.rho in (0.0, d.rho_max)) == snapped
