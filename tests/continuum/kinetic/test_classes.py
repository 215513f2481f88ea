"""The kinetic model of inelastic hard rods against closed forms and exact particles."""

from __future__ import annotations

import math

import numpy as np
import pytest

from continuum.errors import ContinuumError
from continuum.kinetic.classes import (
    KineticModel,
    VelocityClasses,
    collision_table,
    maxwellian,
    temperature,
    wall_table,
)
from continuum.kinetic.frame import Frame
from tests.helpers import exact_flight

W = 0.1  # m


def bump(x: np.ndarray, centre: float, width: float) -> np.ndarray:
    """A smooth compact bump (cos^2), zero outside ``centre -+ width``."""
    z = (x - centre) / width
    return np.where(np.abs(z) < 1, np.cos(0.5 * math.pi * z) ** 2, 0.0)


def cell_average(fn, model: KineticModel, sub: int = 16) -> np.ndarray:
    """Cell averages of ``fn(x)`` by the midpoint rule on ``sub`` points per cell."""
    x = (np.arange(model.cells * sub) + 0.5) * model.dx / sub
    return np.asarray(fn(x)).reshape(model.cells, sub, *np.shape(fn(x))[1:]).mean(axis=1)


# 1. collisionless, elastic walls: the mirror-image closed form -------------------------
def mirrored(f0, x: np.ndarray, u: np.ndarray, t: float) -> np.ndarray:
    """``f(x, u, t) = F(x - u t, u)``, F the initial data reflected (z -> -z, u -> -u)
    and 2W-periodic: free flight between elastic walls, exactly."""
    z = np.mod(x[:, None] - u[None, :] * t, 2 * W)
    back = z > W  # on the mirrored sheet: position 2W - z, velocity -u
    pos = np.where(back, 2 * W - z, z)
    out = np.empty_like(pos)
    for j in range(u.size):
        mirror = u.size - 1 - j  # the class of -u_j
        out[:, j] = np.where(back[:, j], f0(pos[:, j], mirror), f0(pos[:, j], j))
    return out


@pytest.mark.parametrize("cells", [100, 200, 400])
def test_free_streaming_between_elastic_walls_is_the_mirror_closed_form(cells: int) -> None:
    classes = VelocityClasses.spanning(8, 0.2)
    weights = np.linspace(1.0, 2.0, 8)  # unequal classes: a net drift, seen by the walls

    def f0(x: np.ndarray, j: int) -> np.ndarray:
        return 500.0 * weights[j] * bump(x, 0.03, 0.02)

    model = KineticModel(W, cells, classes, e=1.0, e_w=1.0, p_of_t=lambda t: 0.0)
    start = np.stack([cell_average(lambda x, j=j: f0(x, j), model) for j in range(8)], axis=1)
    t_end = 0.9  # the fastest class crosses the chute almost twice
    got = model.run(start, [t_end])[t_end]
    exact = cell_average(lambda x: mirrored(f0, x, classes.u, t_end), model)
    err = np.abs(got - exact).sum() * model.dx / (start.sum() * model.dx)
    TestErrors.free[cells] = err
    assert model.moments(got)[0] == pytest.approx(model.moments(start)[0], rel=1e-13)
    assert err < 0.1  # measured 0.083, 0.028, 0.0081: the order is checked below


class TestErrors:
    free: dict[int, float] = {}


def test_free_streaming_converges_at_second_order_away_from_kinks() -> None:
    if len(TestErrors.free) < 3:
        pytest.skip("needs the three resolutions of the test above (run the module whole)")
    e = TestErrors.free
    order = math.log2(e[100] / e[200]), math.log2(e[200] / e[400])
    assert min(order) > 1.3, (e, order)  # minmod MUSCL: between 1 and 2 on a cos^2 bump


def test_inelastic_walls_against_exact_free_flight_of_particles() -> None:
    """e_w = 0.5: particles moved exactly (u -> -e_w u at each wall, no grid) against
    the kinetic solution, within the particles' own Monte Carlo noise and the transport
    error of the case above."""
    rng = np.random.default_rng(4)
    classes = VelocityClasses.spanning(64, 0.2)
    model = KineticModel(W, 200, classes, e=1.0, e_w=0.5, p_of_t=lambda t: 0.0)
    n = 400_000
    # initial grains: x from the bump, u uniform on the classes' span (a flat distribution)
    x = 0.03 + 0.02 * (2 * rng.random(n) - 1)
    keep = rng.random(n) < bump(x, 0.03, 0.02)
    x = x[keep]
    j = rng.integers(0, classes.count, x.size)  # velocities of the classes, then exact flight
    u = classes.u[j]
    start = np.zeros((model.cells, classes.count))
    np.add.at(start, (np.clip((x / model.dx).astype(int), 0, model.cells - 1), j), 1 / model.dx)
    t_end = 0.6
    got = model.density(model.run(start, [t_end])[t_end])
    pos, _ = exact_flight(x, u, t_end, W, 0.5)  # exact free flight with the wall law
    counts = np.histogram(pos, bins=model.cells, range=(0, W))[0]
    grains = x.size
    dist = np.abs(got * model.dx - counts).sum() / grains
    # a Poisson count c differs from its mean by sqrt(2 c / pi) on average
    noise = math.sqrt(2 / math.pi) * np.sqrt(counts).sum() / grains
    assert abs(got.sum() * model.dx - grains) < 1e-9 * grains  # every grain kept
    # the particles' noise, and the transport error allowed at 200 cells in case 1
    assert dist < 3 * noise + 0.03, (dist, noise)


# 2. a Gaussian packet with Gaussian velocities, no walls ---------------------------------
def test_gaussian_packet_spreads_as_the_closed_form() -> None:
    s, temp, n_grains = 0.004, 0.02**2, 100.0
    classes = VelocityClasses.spanning(96, 6 * math.sqrt(temp))
    model = KineticModel(0.4, 800, classes, e=1.0, e_w=1.0, p_of_t=lambda t: 0.0, walls=False)
    x0 = 0.2
    w = maxwellian(classes, 1.0, 0.0, temp)
    start = np.outer(
        cell_average(
            lambda x: (
                n_grains * np.exp(-((x - x0) ** 2) / (2 * s * s)) / math.sqrt(2 * math.pi * s * s)
            ),
            model,
        ),
        w,
    )
    for t, snap in model.run(start, [0.5, 1.5]).items():
        var = s * s + temp * t * t
        exact = cell_average(
            lambda x, var=var: (
                n_grains * np.exp(-((x - x0) ** 2) / (2 * var)) / math.sqrt(2 * math.pi * var)
            ),
            model,
        )
        err = np.abs(model.density(snap) - exact).sum() * model.dx / n_grains
        assert err < 4e-3, (t, err)


# 3. two beams: the initial rate of energy loss -----------------------------------------
@pytest.mark.parametrize(("e", "p"), [(0.0, 1.0), (0.5, 0.3), (0.9, 0.05)])
def test_two_beams_lose_energy_at_the_closed_form_rate(e: float, p: float) -> None:
    classes = VelocityClasses(9, 0.0225)  # classes 0, -+0.0225, ..., -+0.09: c = 0.09
    c, n = 0.09, 400.0
    model = KineticModel(W, 5, classes, e=e, e_w=1.0, p_of_t=lambda t: p)
    f = np.zeros((5, 9))
    f[:, 0] = f[:, -1] = n
    rate = 2 * p * (1 - e * e) * c**3 * n**2 * W  # per metre, times the width
    u = classes.u
    de_dt = p * float((0.5 * u * u) @ model.collision_rate(f).sum(axis=0)) * model.dx
    assert -de_dt == pytest.approx(rate, rel=1e-12)
    # and one short step loses it at that rate, to first order in (collision rate x dt)
    dt = 1e-7
    before = model.moments(f)[2]
    after = model.moments(model.collide(f, dt, p))[2]
    nu_dt = p * 2 * c * n * dt  # each grain's chance of a collision in the step
    assert (before - after) / dt == pytest.approx(rate, rel=2 * nu_dt)


# 4. homogeneous cooling: Haff's law -------------------------------------------------
def test_homogeneous_cooling_follows_haffs_law() -> None:
    """T = T0 / (1 + t/t_H)^2, t_H = sqrt(pi) / ((1 - e^2) n P sqrt(T0)), derived with a
    Maxwellian f. The 1-D inelastic gas does not stay Maxwellian: the cooling rate is
    proportional to <|u - v|^3>, which we measure along the way; the tolerance is the
    largest departure of that moment from its Maxwellian value (a bound on the relative
    error of dT/dt), integrated over the run, plus the grid's 1%."""
    e, n, p, t0 = 0.9, 200.0, 1.0, 0.03**2
    classes = VelocityClasses.spanning(128, 7 * math.sqrt(t0))
    model = KineticModel(W, 3, classes, e=e, e_w=1.0, collision_fraction=0.02)
    w = maxwellian(classes, n, 0.0, t0)
    f = np.tile(w, (1, 1))
    t_h = math.sqrt(math.pi) / ((1 - e * e) * n * p * math.sqrt(t0))
    times = np.linspace(0, 1.0, 11) * t_h
    worst_departure = 0.0
    u = classes.u
    g3 = np.abs(u[:, None] - u[None, :]) ** 3
    for k in range(1, times.size):
        f = model.collide(f, times[k] - times[k - 1], p)
        temp = temperature(classes, f[0])
        maxwell = 8 * temp**1.5 / math.sqrt(math.pi)  # <|g|^3> n^2 for a Maxwellian
        actual = float(f[0] @ g3 @ f[0]) / float(f[0].sum()) ** 2
        worst_departure = max(worst_departure, abs(actual / maxwell - 1))
        haff = t0 / (1 + times[k] / t_h) ** 2
        assert temp / haff == pytest.approx(1.0, abs=worst_departure + 0.01), (k, temp / haff)
    assert worst_departure < 0.1  # the approximation is close, as it should be at e = 0.9


# 5. conservation, energy, positivity ---------------------------------------------------
def test_mass_momentum_to_round_off_energy_never_rises_f_never_negative() -> None:
    rng = np.random.default_rng(7)
    classes = VelocityClasses.spanning(24, 0.15)
    model = KineticModel(W, 60, classes, e=0.3, e_w=1.0, p_of_t=lambda t: 0.5, walls=False)
    f = rng.random((60, 24)) * 300.0
    f[:20] = f[-20:] = 0.0  # nothing reaches the open ends in this time
    mass0, mom0, energy0 = model.moments(f)
    energies = [energy0]
    for k in range(30):
        f = model.run(f, [1e-3 * (k + 1)], t0=1e-3 * k)[1e-3 * (k + 1)]
        m, mom, en = model.moments(f)
        energies.append(en)
        assert f.min() >= 0.0
    assert m == pytest.approx(mass0, rel=1e-13)
    assert mom == pytest.approx(mom0, rel=1e-11, abs=1e-12 * mass0 * 0.15)
    assert all(b <= a * (1 + 1e-13) for a, b in zip(energies, energies[1:], strict=False))
    assert energies[-1] < 0.95 * energy0  # the collisions did dissipate


def test_the_collision_projection_is_energy_exact() -> None:
    classes = VelocityClasses(20, 0.01)
    u = classes.u
    for e in (0.0, 0.25, 0.6, 1.0):
        t = collision_table(classes, e)
        assert np.abs(t.gain.sum(axis=0)).max() < 1e-15  # grains
        assert np.abs(u @ t.gain).max() < 1e-16  # momentum
        d_energy = 0.5 * (u * u) @ t.gain
        law = -(1 - e * e) * (u[t.j] - u[t.k]) ** 2 / 4
        sep = t.k - t.j
        # an odd pair cannot end closer than one class apart: at V -+ du/2
        floor = (sep % 2 == 1) & (e * sep < 1)
        np.testing.assert_allclose(d_energy[~floor], law[~floor], rtol=1e-12, atol=1e-18)
        g = u[t.k] - u[t.j]
        np.testing.assert_allclose(
            d_energy[floor], (classes.du**2 - g[floor] ** 2) / 4, rtol=1e-12, atol=1e-18
        )


def test_the_wall_keeps_every_grain_and_its_energy_law() -> None:
    classes = VelocityClasses(16, 0.02)
    u = classes.u
    for e_w in (0.0, 0.4, 1.0):
        r = wall_table(classes, e_w)
        into_left = u < 0
        assert np.allclose(r[:, into_left].sum(axis=0), 1.0)
        assert np.all(r[u < 0][:, into_left] == 0)  # they come back moving away
        energy = (u * u) @ r[:, into_left]
        law = np.maximum((e_w * u[into_left]) ** 2, (0.5 * classes.du) ** 2)
        np.testing.assert_allclose(energy, law, rtol=1e-12)


def test_bad_settings_are_refused_with_the_field_named() -> None:
    with pytest.raises(ContinuumError, match="classes = 1 is not allowed"):
        VelocityClasses(1, 0.1)
    with pytest.raises(ContinuumError, match="e = 1.5 is not allowed"):
        collision_table(VelocityClasses(4, 0.1), 1.5)
    with pytest.raises(ContinuumError, match="cells = 2 is not allowed"):
        KineticModel(W, 2, VelocityClasses(4, 0.1), e=0.5, e_w=0.5)
    model = KineticModel(W, 4, VelocityClasses(4, 0.1), e=0.5, e_w=0.5)
    with pytest.raises(ContinuumError, match="f0"):
        model.run(-np.ones((4, 4)), [0.1])
    with pytest.raises(ContinuumError, match="times = 0.05 is not allowed"):
        model.run(np.ones((4, 4)), [0.1, 0.05])
    with pytest.raises(ContinuumError, match="times = 0.0 is not allowed"):
        model.run(np.ones((4, 4)), [0.0], t0=0.1)


# 7. moving walls: the xi map ------------------------------------------------------------
def test_a_fixed_frame_is_the_fixed_wall_model() -> None:
    from continuum.kinetic.frame import FrameKinetic, fixed_frame

    rng = np.random.default_rng(2)
    classes = VelocityClasses.spanning(12, 0.1)
    fixed = KineticModel(W, 40, classes, e=0.4, e_w=0.6, p_of_t=lambda t: 0.3)
    frame = FrameKinetic(W, 40, classes, e=0.4, e_w=0.6, p_of_t=lambda t: 0.3,
                         frame=fixed_frame(W))  # fmt: skip
    f = rng.random((40, 12)) * 50
    a = fixed.run(f, [0.2])[0.2]
    b = frame.run(f * W, [0.2])[0.2] / W  # R = w f
    np.testing.assert_allclose(b, a, rtol=1e-9, atol=1e-9 * float(f.max()))


def diverging_walls_error(cells: int) -> float:
    """L1/N of the moving-frame solution against exact free streaming in the lab."""
    from continuum.kinetic.frame import FrameKinetic, lab_density

    classes = VelocityClasses.spanning(6, 0.05)
    c, w0 = 0.08, 0.1  # the walls run away faster than any grain
    frame = lambda t: (-c * t, w0 + 2 * c * t, -c, 2 * c)  # noqa: E731
    model = FrameKinetic(w0, cells, classes, e=1.0, e_w=1.0, p_of_t=lambda t: 0.0, frame=frame)
    weights = np.linspace(2.0, 1.0, 6)
    xi = (np.arange(cells) + 0.5) / cells
    sub = 16
    xs = ((np.arange(cells * sub) + 0.5) / (cells * sub)).reshape(cells, sub) * w0
    start = np.stack(
        [w0 * 300 * weights[j] * bump(xs, 0.05, 0.02).mean(axis=1) for j in range(6)], 1
    )
    t = 0.5
    r = model.run(start, [t])[t]
    x = np.linspace(-c * t, w0 + c * t, 4001)
    got = lab_density(r, xi, frame, t, x)
    exact = sum(300 * weights[j] * bump(x - classes.u[j] * t, 0.05, 0.02) for j in range(6))
    err = np.abs(got - exact).sum() * (x[1] - x[0]) / (start.sum() / cells)
    assert abs(r.sum() - start.sum()) < 1e-12 * start.sum()
    return float(err)


def test_diverging_walls_never_touched_are_free_streaming_in_the_lab() -> None:
    coarse, fine = diverging_walls_error(100), diverging_walls_error(200)
    # measured 0.011 and 0.0041: the frame terms converge like the fixed-wall scheme
    assert fine < 0.01 and math.log2(coarse / fine) > 1.2, (coarse, fine)


def test_a_moving_wall_sends_grains_back_at_v_minus_e_w_u_minus_v() -> None:
    from continuum.kinetic.classes import moving_wall_table

    classes = VelocityClasses.spanning(41, 0.2)
    u = classes.u
    for v_wall, e_w in ((0.03, 0.5), (-0.05, 0.8), (0.0, 1.0)):
        table = moving_wall_table(classes, e_w, v_wall, "left")
        into = np.flatnonzero(u < v_wall)
        assert np.allclose(table[:, into].sum(axis=0), 1.0)
        rel2 = ((u - v_wall) ** 2) @ table[:, into]
        law = (e_w * (u[into] - v_wall)) ** 2
        fits = (np.sqrt(law) >= (u[u > v_wall] - v_wall).min()) & (
            np.sqrt(law) <= (u[u > v_wall] - v_wall).max()
        )
        np.testing.assert_allclose(rel2[fits], law[fits], rtol=1e-12)
        back = u @ table[:, into]  # the mean velocity coming back
        exact = v_wall - e_w * (u[into] - v_wall)
        assert np.all(np.abs(back[fits] - exact[fits]) <= 0.5 * classes.du)


# 6. App. B: a cosine velocity field, sticky grains ----------------------------------------
@pytest.mark.parametrize("m", [2, 3, 4])
def test_sticky_grains_cluster_at_the_falling_roots_app_b(m: int) -> None:
    """Grains d apart with u = A cos(2 pi x / (m d)), P = 1, e = 0.01: clusters at the
    roots where u falls, m d apart (thesis App. B: 4, 6, 8 mm for m = 2, 3, 4). Without
    collisions the grains cross at the roots and part again: no cluster stays."""
    from scipy.signal import find_peaks

    d, amp = 0.002, 0.05
    lam, width = m * d, 8 * m * d * 1.0
    cells = int(round(width / 1e-4))
    classes = VelocityClasses.spanning(41, amp)
    peaks_at = {}
    for p in (1.0, 0.0):
        model = KineticModel(width, cells, classes, e=0.01, e_w=1.0, p_of_t=lambda t, p=p: p)
        x = model.centres
        pos = np.clip((amp * np.cos(2 * math.pi * x / lam) - classes.u[0]) / classes.du,
                      0, classes.count - 1 - 1e-12)  # fmt: skip
        lo = np.floor(pos).astype(int)
        f = np.zeros((cells, classes.count))
        f[np.arange(cells), lo] = (1 - (pos - lo)) / d
        f[np.arange(cells), lo + 1] += (pos - lo) / d
        rho = model.density(model.run(f, [0.05])[0.05])
        inner = (x > lam) & (x < width - lam)  # away from the walls
        found, _ = find_peaks(np.where(inner, rho, 0.0), prominence=0.3 * rho[inner].max())
        peaks_at[p] = x[found]
    roots = lam / 4 + lam * np.arange(8)
    roots = roots[(roots > lam) & (roots < width - lam)]
    np.testing.assert_allclose(peaks_at[1.0], roots, atol=2e-4)  # two cells
    np.testing.assert_allclose(np.diff(peaks_at[1.0]), m * d, atol=2e-4)
    # free flight: the grains have crossed at the roots and parted, no peak on a root
    assert peaks_at[0.0].size > 0
    assert np.min(np.abs(peaks_at[0.0][:, None] - roots[None, :])) > 5e-4


# walls faster than the classes: refused, or a wider grid from then on ----------------------
def test_a_wall_faster_than_every_class_is_refused_not_leaked() -> None:
    from continuum.kinetic.classes import moving_wall_table

    classes = VelocityClasses.spanning(8, 0.1)
    with pytest.raises(ContinuumError, match="v_wall = 0.2 is not allowed"):
        moving_wall_table(classes, 0.5, 0.2, "left")  # moving in faster than any grain
    with pytest.raises(ContinuumError, match="v_wall = -0.2 is not allowed"):
        moving_wall_table(classes, 0.5, -0.2, "right")
    # running away faster than any grain: nothing reaches it, nothing to send back
    assert not moving_wall_table(classes, 0.5, -0.2, "left").any()


def test_a_remap_keeps_grains_and_momentum_and_bounds_the_energy_it_adds() -> None:
    from continuum.kinetic.classes import remap

    rng = np.random.default_rng(5)
    old, new = VelocityClasses.spanning(12, 0.1), VelocityClasses.spanning(20, 0.9)
    f = rng.random((30, 12))
    g = remap(f, old, new)
    assert g.shape == (30, 20) and g.min() >= 0
    np.testing.assert_allclose(g.sum(axis=1), f.sum(axis=1), rtol=1e-13)
    np.testing.assert_allclose(g @ new.u, f @ old.u, rtol=1e-12, atol=1e-14)
    rise = (g @ new.u**2 - f @ old.u**2) / 2 / f.sum(axis=1)  # per grain, per unit mass
    assert np.all(rise >= -1e-15) and np.all(rise <= new.du**2 / 8 + 1e-15)
    np.testing.assert_array_equal(remap(f, old, old), f)  # onto itself: unchanged
    with pytest.raises(ContinuumError, match="classes = 12 is not allowed"):
        remap(g, new, old)


def closing_walls(v: float, w0: float = 0.1, start: float = 0.01) -> Frame:
    """Both walls at rest until ``start``, then moving in at ``v`` until the width is
    halved, then at rest again."""
    stop = 0.25 * w0 / v

    def frame(t: float) -> tuple[float, float, float, float]:
        s = min(max(t - start, 0.0), stop)
        moving = 0.0 < t - start < stop
        return (v * s, w0 - 2 * v * s, v if moving else 0.0, -2 * v if moving else 0.0)

    return frame


def test_walls_that_close_faster_than_the_grains_move_keep_every_grain() -> None:
    """Walls closing at 0.3 m/s on grains at most 0.05 m/s: on the initial classes the
    march refuses (it once let the grains out through the walls); from the moment the
    walls move, classes spanning their rebound keep every grain and its momentum's
    balance with the walls, and send the struck grains back at V - e_w (u - V)."""
    from continuum.kinetic.frame import FrameKinetic, run_staged

    v, e_w, cells = 0.3, 0.5, 60
    narrow = VelocityClasses.spanning(8, 0.05)
    wide = VelocityClasses.spanning(48, 1.05 * ((1 + e_w) * v + e_w * 0.05))
    frame = closing_walls(v)

    def model(classes: VelocityClasses) -> FrameKinetic:
        return FrameKinetic(0.1, cells, classes, e=0.5, e_w=e_w, p_of_t=lambda t: 0.0,
                            frame=frame)  # fmt: skip

    r0 = np.zeros((cells, 8))
    r0[:, 3:5] = 100.0  # grains everywhere, at -+du/2
    with pytest.raises(ContinuumError, match="v_wall"):
        model(narrow).run(r0, [0.02])
    out = run_staged([(0.0, model(narrow)), (0.01, model(wide))], r0, [0.05, 0.1], 0.0)
    for r in out.values():
        assert r.shape == (cells, 48) and r.min() >= -1e-12
        np.testing.assert_allclose(r.sum(), r0.sum(), rtol=1e-12)
    # the walls have stopped by 0.0933 s; grains the left wall struck came back at about
    # (1 + e_w) V = 0.45 m/s, within a class and the spread of the rebounds
    r = out[0.1]
    fastest = wide.u[np.flatnonzero(r.sum(axis=0) > 1e-6 * r.sum())]
    assert abs(fastest.max() - (1 + e_w) * v - e_w * narrow.du / 2) <= wide.du


def test_stages_on_one_grid_are_one_run() -> None:
    from continuum.kinetic.frame import FrameKinetic, run_staged

    classes = VelocityClasses.spanning(10, 0.6)
    m = FrameKinetic(0.1, 40, classes, e=0.5, e_w=0.5, p_of_t=lambda t: 0.2,
                     frame=closing_walls(0.1))  # fmt: skip
    r0 = np.random.default_rng(1).random((40, 10)) * 50
    whole = m.run(r0, [0.03, 0.06], t0=0.0)
    staged = run_staged([(0.0, m), (0.03, m)], r0, [0.03, 0.06], 0.0)
    for t in (0.03, 0.06):
        np.testing.assert_allclose(staged[t], whole[t], rtol=1e-12, atol=1e-12)
    with pytest.raises(ContinuumError, match="stages"):
        run_staged([(0.01, m)], r0, [0.03], 0.0)
