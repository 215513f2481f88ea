"""The particle solution of the kinetic equation against closed forms: free flight
between walls, the 2-D wall law, and what collisions must keep."""

from __future__ import annotations

import math

import numpy as np
import pytest

from continuum.errors import ContinuumError
from continuum.kinetic.particles import ParticleKinetic
from tests.helpers import exact_flight

W = 0.1


def straight(width: float = W) -> tuple:
    return (lambda y: np.zeros_like(y), lambda y: np.full_like(y, width))


def test_free_flight_between_elastic_walls_is_the_mirror_image() -> None:
    rng = np.random.default_rng(4)
    n = 500
    x, u = rng.uniform(0, W, n), rng.normal(0, 0.2, n)
    y, v = rng.uniform(0, 0.1, n), np.ones(n)
    left, right = straight()
    model = ParticleKinetic(left, right, e=1.0, e_w=1.0, p_of_t=lambda t: 0.0, copies=1)
    got = model.run(x, y, u, v, [0.37], 0.0)[0.37]
    unfolded = np.mod(x + u * 0.37, 2 * W)  # the mirror images, period 2 W
    exact = np.where(unfolded > W, 2 * W - unfolded, unfolded)
    np.testing.assert_allclose(got.x, exact, atol=1e-12)
    np.testing.assert_allclose(np.abs(got.u), np.abs(u), rtol=1e-15)
    np.testing.assert_allclose(got.y, y + 0.37, atol=1e-12)


def test_a_sloped_wall_sends_a_grain_back_by_the_2d_law() -> None:
    # the right wall x = 0.1 - s y from y = 0 (a bent chute's), a grain falling straight
    s, e_w = 0.75, 0.4
    left = lambda y: np.full_like(y, -1.0)  # noqa: E731
    right = lambda y: 0.1 - s * y  # noqa: E731
    model = ParticleKinetic(left, right, e=0.5, e_w=e_w, p_of_t=lambda t: 0.0, copies=1,
                            dt=1e-4)  # fmt: skip
    u0, v0 = 0.0, 2.5
    got = model.run(np.array([0.05]), np.array([0.0]), np.array([u0]), np.array([v0]),
                    [0.05], 0.0)[0.05]  # fmt: skip
    sw = -s  # the wall's dx/dy
    a = (1 + e_w) * (u0 - sw * v0) / (1 + sw * sw)
    assert got.u[0] == pytest.approx(u0 - a, rel=1e-9) and got.u[0] < -1.67  # 1.68 m/s left
    assert got.v[0] == pytest.approx(v0 + sw * a, rel=1e-9)  # 2.5 -> 1.24 m/s down
    # in the frame of the wall at its depth the rebound is the 1-D law
    assert got.u[0] - sw * got.v[0] == pytest.approx(-e_w * (u0 - sw * v0), rel=1e-9)
    assert got.x[0] < 0.1 - s * got.y[0]  # inside


def test_collisions_keep_grains_and_momentum_and_never_raise_the_energy() -> None:
    rng = np.random.default_rng(7)
    n = 300
    x, u = rng.uniform(0.3, 0.7, n), rng.normal(0, 0.3, n)
    y, v = np.zeros(n), np.zeros(n)
    left, right = straight(1.0)
    times = [0.01 * k for k in range(1, 11)]
    model = ParticleKinetic(left, right, e=0.3, e_w=1.0, p_of_t=lambda t: 1.0, copies=4)
    out = model.run(x, y, u, v, times, 0.0)
    p0 = 4 * u.sum()
    energies = [4 * (u * u).sum()]
    for t in times:
        st = out[t]
        assert st.x.size == 4 * n and np.all((st.x >= 0) & (st.x <= 1.0))
        assert abs(st.u.sum() - p0) < 1e-11 * np.abs(u).sum() * 4  # no wall reached
        energies.append(float((st.u * st.u).sum()))
    assert all(b <= a * (1 + 1e-12) for a, b in zip(energies, energies[1:], strict=False))
    assert energies[-1] < 0.9 * energies[0]  # and they did collide
    # the same seed, the same result; another seed, another realisation
    again = model.run(x, y, u, v, times, 0.0)[times[-1]]
    np.testing.assert_array_equal(again.u, out[times[-1]].u)
    model.seed = 1
    assert not np.array_equal(model.run(x, y, u, v, times, 0.0)[times[-1]].u, again.u)


def _beams_lose_at_the_kinetic_rate(
    k: int, p: float, seed: int, depth_sd: float | None = None, **model: object
) -> None:
    """Beams at -+c (c = 0.5 m/s), n = 2.8e5 grains per metre each, meeting at x = 0.5
    with restitution 0.2, each grain ``k`` particles, depths 0 or normal with sd
    ``depth_sd``: by t = 0.02 s they lose 2 P (1 - e^2) c^4 n^2 t^2 of energy (the rate
    2 P (1 - e^2) c^3 n^2 of undisturbed beams, as their overlap 2 c t grows), within
    three Poisson standard errors of the collision count, plus 5% for the beams'
    change."""
    c, n_per_m, e, t = 0.5, 2.8e5, 0.2, 0.02
    rng = np.random.default_rng(seed)
    span = 2.2 * c * t  # each beam longer than the 2 c t the other crosses it by
    n = int(n_per_m * span)
    x = np.concatenate([rng.uniform(0.5 - span, 0.5, n), rng.uniform(0.5, 0.5 + span, n)])
    u = np.concatenate([np.full(n, c), np.full(n, -c)])
    zeros = np.zeros(2 * n)
    y = rng.normal(0.0, depth_sd, 2 * n) if depth_sd is not None else zeros
    left, right = straight(1.0)
    sim = ParticleKinetic(left, right, e=e, e_w=1.0, copies=k, dt=1e-4, **model)  # type: ignore[arg-type]
    st = sim.run(x, y, u, zeros, [t], 0.0)[t]
    lost = (k * 2 * n * c * c - float((st.u * st.u).sum())) / 2 / k  # grains, per unit mass
    collisions = 2 * c * c * t * t * n_per_m**2 * p
    per_collision = (1 - e * e) * c * c  # (1 - e^2)(2c)^2/4
    expected = collisions * per_collision
    se = math.sqrt(collisions / k) * per_collision  # k^2 P/k particle collisions per pair
    assert abs(lost - expected) < 3 * se + 0.05 * expected, (lost, expected, se)


def test_two_beams_lose_energy_at_the_kinetic_rate() -> None:
    """At P = 2.5e-5 each grain collides 0.14 times on average by t (the beams barely
    change), and the count is 390 collisions."""
    P = 2.5e-5
    _beams_lose_at_the_kinetic_rate(2, P, 3, p_of_t=lambda t: P)


def test_bad_settings_are_refused_with_the_field_named() -> None:
    left, right = straight()
    with pytest.raises(ContinuumError, match="copies = 0 is not allowed"):
        ParticleKinetic(left, right, e=0.5, e_w=0.5, copies=0)
    with pytest.raises(ContinuumError, match="e_w = 1.5 is not allowed"):
        ParticleKinetic(left, right, e=0.5, e_w=1.5)
    model = ParticleKinetic(left, right, e=0.5, e_w=0.5)
    with pytest.raises(ContinuumError, match="grains"):
        model.run(np.zeros(3), np.zeros(2), np.zeros(3), np.zeros(3), [0.1], 0.0)
    z = np.full(3, 0.05)
    with pytest.raises(ContinuumError, match="times = 0.1 is not allowed"):
        model.run(z, z, z, z, [0.2, 0.1], 0.0)


def test_every_crossing_is_found() -> None:
    """Against every pair: moves of all sizes, some much longer than the typical one
    (what a pushing wall's mirror does), and ties."""
    from continuum.kinetic.particles import crossings

    rng = np.random.default_rng(11)
    x_old = np.sort(np.concatenate([rng.uniform(0, 1, 300), np.full(20, 0.5)]))
    move = rng.normal(0, 0.002, x_old.size)
    move[rng.choice(x_old.size, 10, replace=False)] = rng.uniform(-0.05, 0.05, 10)
    x_new = x_old + move
    a, b = crossings(x_old, x_new, 2 * float(np.abs(move).max()))
    i, j = np.triu_indices(x_old.size, 1)
    brute = set(zip(i[x_new[i] > x_new[j]].tolist(), j[x_new[i] > x_new[j]].tolist(), strict=True))
    assert set(zip(a.tolist(), b.tolist(), strict=True)) == brute and len(brute) > 50


def test_a_struck_pair_leaves_from_where_it_met_and_never_meets_again() -> None:
    """Two grains closing at 0.5 m/s, P = 1: one collision by the hard-rod law at the
    instant they meet, then free flight apart (closed form). A pair left where the
    flight put it, past each other, would approach again and collide again and again."""
    e, dt = 0.5, 1e-3
    x, u = np.array([0.40, 0.60]), np.array([0.3, -0.2])
    z = np.zeros(2)
    left, right = straight(1.0)
    model = ParticleKinetic(left, right, e=e, e_w=1.0, p_of_t=lambda t: 1.0, copies=1, dt=dt)
    t_meet = (x[1] - x[0]) / (u[0] - u[1])  # 0.4 s, inside a step (not on its end)
    at_meet = x[0] + u[0] * t_meet
    rel = u[0] - u[1]
    after = np.array([u[0] - (1 + e) * rel / 2, u[1] + (1 + e) * rel / 2])  # -0.075, 0.175
    for t in (0.4006, 0.5, 0.9):
        got = model.run(x, z, u, z, [t], 0.0)[t]
        np.testing.assert_allclose(got.u, after, rtol=1e-12)
        np.testing.assert_allclose(got.x, at_meet + after * (t - t_meet), atol=1e-12)


def test_homogeneous_cooling_is_the_class_models() -> None:
    """Haff's cooling, T = T0 / (1 + t/t_H)^2 for a Maxwellian, is what both solutions of
    the kinetic equation should give, and the 1-D gas departs from it alike: the
    particles' T(t) / Haff against the class model's (an independent solution), within
    three standard errors of the mean over seeds plus 1% for the class model's grid.
    P = 0.1 keeps the particles' gas chaotic, as the kinetic equation assumes (at P = 1
    every crossing is a collision and a hard rod is caged between its neighbours)."""
    from continuum.kinetic import KineticModel, VelocityClasses, maxwellian, temperature

    e, n, p, t0, seeds = 0.9, 2000, 0.1, 0.03**2, 6
    t_h = math.sqrt(math.pi) / ((1 - e * e) * n * p * math.sqrt(t0))
    times = [0.25 * t_h, 0.5 * t_h, t_h]
    classes = VelocityClasses.spanning(128, 7 * math.sqrt(t0))
    grid = KineticModel(0.1, 3, classes, e=e, e_w=1.0, collision_fraction=0.02)
    f = maxwellian(classes, n, 0.0, t0)[None, :]
    reference, before = [], 0.0
    for t in times:
        f = grid.collide(f, t - before, p)
        before = t
        reference.append(temperature(classes, f[0]) / (t0 / (1 + t / t_h) ** 2))
    left, right = straight(1.0)
    ratios, cooled = [], []
    for seed in range(seeds):
        rng = np.random.default_rng(100 + seed)
        x, u, z = rng.uniform(0, 1, n), rng.normal(0, math.sqrt(t0), n), np.zeros(n)
        u -= u.mean()
        t_s = float(np.mean(u * u))  # the sample's own temperature, and its Haff time
        th_s = t_h * math.sqrt(t0 / t_s)
        model = ParticleKinetic(left, right, e=e, e_w=1.0, p_of_t=lambda t: p, copies=1,
                                dt=1e-3, seed=seed)  # fmt: skip
        out = model.run(x, z, u, z, times, 0.0)
        ratios.append([float(np.mean(out[t].u ** 2)) / (t_s / (1 + t / th_s) ** 2) for t in times])
        cooled.append(float(np.mean(out[times[-1]].u ** 2)) / t_s)
    got = np.mean(ratios, axis=0)
    se = np.std(ratios, axis=0, ddof=1) / math.sqrt(seeds)
    for k, t in enumerate(times):
        assert abs(got[k] - reference[k]) < 3 * se[k] + 0.01, (t / t_h, got[k], reference[k], se[k])
    assert max(cooled) < 0.3 and se[-1] < 0.02  # T fell to about a quarter; a tight test


def test_by_depth_two_grains_collide_when_their_depths_at_the_crossing_are_near() -> None:
    """``depth_m``: a pair collides when it crosses in ``x`` within ``depth_m`` in depth,
    judged at the crossing instant (not at the step's end), and otherwise passes."""
    d, dt, e = 1e-3, 1e-3, 0.5
    left, right = straight(1.0)
    model = ParticleKinetic(left, right, e=e, e_w=1.0, copies=1, dt=dt, depth_m=d)
    x, u = np.array([0.40, 0.60]), np.array([0.3, -0.2])  # they cross at 0.4 s, mid-step
    t_meet, rel = 0.4, 0.5
    after = np.array([u[0] - (1 + e) * rel / 2, u[1] + (1 + e) * rel / 2])
    for dy0, dv, collide in [
        (0.5 * d, 0.0, True),
        (1.5 * d, 0.0, False),
        (-0.99 * d, 0.0, True),
        # 0.5 d apart at the crossing, 1.5 d at the end of its step (0.4005 s), 1 m/s apart
        (0.5 * d - 1.0 * t_meet, 1.0, True),
        # 1.5 d apart at the crossing, 0.5 d at the end of the step
        (1.5 * d + 2.0 * t_meet, -2.0, False),
    ]:
        y, v = np.array([0.0, dy0]), np.array([0.0, dv])
        got = model.run(x, y, u, v, [0.9], 0.0)[0.9]
        want = after if collide else u
        np.testing.assert_allclose(got.u, want, rtol=1e-12, err_msg=f"{dy0}, {dv}")


def test_by_depth_two_beams_lose_energy_at_the_rate_of_their_depth_overlap() -> None:
    """Beams at -+c whose grains' depths are normal with sd ``s`` collide at each crossing
    with probability ``erf(d / (2 s))`` (the depth difference is normal with sd
    ``sqrt(2) s``): the two-beam loss ``2 P (1 - e^2) c^3 n^2`` with that P (as for
    P(t))."""
    # depths spread over metres, so that each grain collides about 0.14 times (as above);
    # one particle a grain: copies at one depth would meet a near grain's copies all at
    # once, and a copy struck by the first would meet the next at a lower speed
    d, s = 1e-3, 20.0
    p_eff = math.erf(d / (2 * s))  # 2.8e-5: about 440 collisions
    _beams_lose_at_the_kinetic_rate(1, p_eff, 5, depth_sd=s, depth_m=d)
    left, right = straight(1.0)
    with pytest.raises(ContinuumError, match="depth_m = -1 is not allowed"):
        ParticleKinetic(left, right, e=0.5, e_w=0.5, depth_m=-1)


# --- collisions as disks in the plane (contact = "disks") -------------------------------

D = 1e-3


def test_two_disks_head_on_meet_and_leave_by_the_closed_form() -> None:
    from continuum.kinetic.disks import disk_step

    e, t = 0.5, 0.01
    x, y = np.array([0.0, 0.01]), np.zeros(2)
    u, v = np.array([1.0, -1.0]), np.zeros(2)
    disk_step(x, y, u, v, t, D, e)
    meet = (0.01 - D) / 2  # they touch when the gap of centres is d: at 4.5 ms
    np.testing.assert_allclose(u, [-e, e], rtol=1e-15)
    np.testing.assert_allclose(x, [meet - e * (t - meet), 0.01 - meet + e * (t - meet)], atol=1e-15)
    np.testing.assert_array_equal(v, [0.0, 0.0])


@pytest.mark.parametrize("b", [0.0, 0.3, 0.6, 0.99])
def test_an_oblique_impact_turns_both_along_the_line_of_centres(b: float) -> None:
    # A at the origin moving +x at 1 m/s, B at rest ahead, b d off the line of motion:
    # at contact the unit normal from B to A is n = (-sqrt(1 - b^2), -b), and A's new
    # velocity is (1, 0) - (1+e)/2 (w . n) n with w = (1, 0)
    from continuum.kinetic.disks import disk_step

    e = 0.8
    x, y = np.array([0.0, 0.005]), np.array([0.0, b * D])
    u, v = np.array([1.0, 0.0]), np.zeros(2)
    disk_step(x, y, u, v, 0.01, D, e)
    n = np.array([-math.sqrt(1 - b * b), -b])
    wn = n[0]
    a_new = np.array([1.0, 0.0]) - 0.5 * (1 + e) * wn * n
    np.testing.assert_allclose([u[0], v[0]], a_new, atol=1e-12)
    np.testing.assert_allclose([u[1], v[1]], np.array([1.0, 0.0]) - a_new, atol=1e-12)
    # the normal part of the relative velocity is reversed and scaled by e
    w_after = np.array([u[0] - u[1], v[0] - v[1]])
    assert w_after @ n == pytest.approx(-e * wn, rel=1e-12)


def test_disks_that_pass_at_more_than_a_diameter_do_not_touch() -> None:
    from continuum.kinetic.disks import disk_step

    x, y = np.array([0.0, 0.005]), np.array([0.0, 1.001 * D])
    u, v = np.array([1.0, 0.0]), np.zeros(2)
    disk_step(x, y, u, v, 0.01, D, 0.5)
    np.testing.assert_array_equal(u, [1.0, 0.0])
    np.testing.assert_array_equal(v, [0.0, 0.0])


def test_a_disk_gas_keeps_momentum_and_energy_at_e_1_and_never_gains_at_e_below_1() -> None:
    from continuum.kinetic.disks import disk_step

    rng = np.random.default_rng(11)
    n = 400  # a 4 cm square at a packing fraction of 0.2, speeds of 0.3 m/s
    x, y = rng.uniform(0, 0.04, n), rng.uniform(0, 0.04, n)
    for e in (1.0, 0.7):
        px, py = x.copy(), y.copy()
        u, v = rng.normal(0, 0.3, n), rng.normal(0, 0.3, n)
        p0, k0 = (u.sum(), v.sum()), float((u * u + v * v).sum())
        k_prev = k0
        for _ in range(50):
            disk_step(px, py, u, v, 1e-4, D, e)
            k = float((u * u + v * v).sum())
            assert k <= k_prev * (1 + 1e-12)
            k_prev = k
        assert u.sum() == pytest.approx(p0[0], abs=1e-12)
        assert v.sum() == pytest.approx(p0[1], abs=1e-12)
        if e == 1.0:
            assert k_prev == pytest.approx(k0, rel=1e-12)
        else:
            assert k_prev < 0.97 * k0  # and it did collide


def test_the_first_collision_of_a_gas_is_the_brute_force_first_touch() -> None:
    # the pair search (a window in x) against every pair's contact time
    from continuum.kinetic.disks import disk_step, touch_time

    rng = np.random.default_rng(12)
    # a 20 x 15 lattice 2.5 mm apart, each disk moved by up to 0.7 mm: none overlap
    gx, gy = np.meshgrid(np.arange(20) * 2.5e-3, np.arange(15) * 2.5e-3)
    n = gx.size
    x = gx.ravel() + rng.uniform(-7e-4, 7e-4, n)
    y = gy.ravel() + rng.uniform(-7e-4, 7e-4, n)
    u, v = rng.normal(0, 0.5, n), rng.normal(0, 0.5, n)
    i, j = np.triu_indices(n, 1)
    when = touch_time(x[i] - x[j], y[i] - y[j], u[i] - u[j], v[i] - v[j], D, 0.0)
    first = int(np.argmin(when))
    t1 = float(when[first])
    others = np.sort(when)[1]
    assert 0 < t1 < others  # one earliest contact
    dt = 0.5 * (t1 + others)  # a step that holds it and nothing else
    moved = u.copy(), v.copy()
    px, py, pu, pv = x.copy(), y.copy(), u.copy(), v.copy()
    disk_step(px, py, pu, pv, dt, D, 1.0)
    changed = np.flatnonzero((pu != moved[0]) | (pv != moved[1]))
    np.testing.assert_array_equal(changed, sorted((i[first], j[first])))
    a, b = i[first], j[first]
    gap = math.hypot(x[a] + u[a] * t1 - x[b] - u[b] * t1, y[a] + v[a] * t1 - y[b] - v[b] * t1)
    assert gap == pytest.approx(D, rel=1e-9)  # the contact time is a touch


def test_the_disk_rule_needs_a_diameter_and_one_particle_a_grain() -> None:
    left, right = straight()
    with pytest.raises(ContinuumError, match="contact = 'disks' is not allowed"):
        ParticleKinetic(left, right, e=0.5, e_w=0.5, contact="disks", copies=1)
    with pytest.raises(ContinuumError, match="contact = 'disks' is not allowed"):
        ParticleKinetic(left, right, e=0.5, e_w=0.5, contact="disks", depth_m=D, copies=2)
    with pytest.raises(ContinuumError, match="contact = 'spheres' is not allowed"):
        ParticleKinetic(left, right, e=0.5, e_w=0.5, contact="spheres")


# issue 18's validation cases, for the particle solution as for the class model ---------
def test_inelastic_walls_against_exact_free_flight_event_by_event() -> None:
    """Case 1 with e_w = 0.5: no collisions, each particle against its own exact flight
    (u -> -e_w u at each wall, the remaining time at the new speed), to round-off."""
    rng = np.random.default_rng(5)
    n, e_w, t_end = 400, 0.5, 0.6
    x, u = rng.uniform(0, W, n), rng.uniform(-0.2, 0.2, n)
    z = np.zeros(n)
    left, right = straight()
    model = ParticleKinetic(left, right, e=1.0, e_w=e_w, p_of_t=lambda t: 0.0, copies=1)
    got = model.run(x, z, u, z, [t_end], 0.0)[t_end]
    pos, vel = exact_flight(x, u, t_end, W, e_w)
    assert np.count_nonzero(vel != u) > n // 2  # most struck a wall, many more than once
    np.testing.assert_allclose(got.u, vel, rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(got.x, pos, rtol=0, atol=1e-12)


@pytest.mark.parametrize("p", [0.0, 0.3, 1.0])
def test_a_gaussian_packet_spreads_as_the_closed_form_whatever_the_elastic_collisions(
    p: float,
) -> None:
    """Case 2. Hard rods that collide elastically exchange their velocities, so the
    kinetic equation's collision term vanishes at e = 1 and the packet spreads as free
    flight: rho = N / sqrt(2 pi (s^2 + T t^2)) exp(-x^2 / (2 (s^2 + T t^2))), at any P.
    The particles' positions, sorted, are free flight's to round-off (each collision
    swaps a pair's places and speeds), and their histogram is the closed form within
    its Poisson noise."""
    rng = np.random.default_rng(9)
    n, s, temp, copies = 1500, 0.004, 0.02**2, 2
    x, u = 0.2 + rng.normal(0, s, n), rng.normal(0, math.sqrt(temp), n)
    z = np.zeros(n)
    left, right = (lambda y: np.full_like(y, -10.0), lambda y: np.full_like(y, 10.0))
    model = ParticleKinetic(left, right, e=1.0, e_w=1.0, p_of_t=lambda t: p, copies=copies,
                            seed=3)  # fmt: skip
    for t, st in model.run(x, z, u, z, [0.1, 0.3], 0.0).items():
        free = np.repeat(x + u * t, copies)
        np.testing.assert_allclose(np.sort(st.x), np.sort(free), rtol=0, atol=1e-12)
        var = s * s + temp * t * t
        edges = np.linspace(0.2 - 4 * math.sqrt(var), 0.2 + 4 * math.sqrt(var), 41)
        counts = np.histogram(st.x, bins=edges)[0] / copies  # grains per bin
        width = edges[1] - edges[0]
        mid = 0.5 * (edges[1:] + edges[:-1])
        exact = n * width * np.exp(-((mid - 0.2) ** 2) / (2 * var)) / math.sqrt(2 * math.pi * var)
        # a count's mean deviation is sqrt(2 c / pi); the midpoint rule's error is second
        # order in the bin and far below it
        dist = np.abs(counts - exact).sum()
        noise = math.sqrt(2 / math.pi) * np.sqrt(exact).sum()
        assert dist < 1.5 * noise, (t, dist, noise)
    if p > 0:  # the collisions did happen: the velocities were exchanged, not kept
        assert not np.allclose(st.u, np.repeat(u, copies))


@pytest.mark.parametrize("m", [2, 3, 4])
def test_sticky_grains_cluster_at_the_falling_roots_app_b(m: int) -> None:
    """Case 6: grains evenly spread with u = A cos(2 pi x / (m d)), P = 1, e = 0.01:
    clusters at the roots where u falls, m d apart (App. B: 4, 6, 8 mm for m = 2, 3,
    4); each root's grains lie symmetric about it, so their cluster is at rest on it
    (the spacing of the clusters, m d, follows). Without collisions the grains cross at
    the roots and part again."""
    d, amp, per_wave = 0.002, 0.05, 40
    lam = m * d
    width = 8 * lam
    x = (np.arange(8 * per_wave) + 0.5) * lam / per_wave
    u, z = amp * np.cos(2 * math.pi * x / lam), np.zeros(x.size)
    left, right = straight(width)
    roots = lam / 4 + lam * np.arange(8)
    inner = roots[(roots > lam) & (roots < width - lam)]  # away from the walls
    near_root = {}
    for p in (1.0, 0.0):
        model = ParticleKinetic(left, right, e=0.01, e_w=1.0, p_of_t=lambda t, p=p: p, copies=1)
        got = model.run(x, z, u, z, [0.05], 0.0)[0.05].x
        near_root[p] = [got[np.abs(got - r) < d / 20] for r in inner]  # within 0.1 mm
    for r, grains in zip(inner, near_root[1.0], strict=True):
        # closed form: a grain of the root's wave flies freely until it reaches the root,
        # where the cluster sits at rest, and stays; the rest are where flight puts them
        wave = np.abs(x - r) < lam / 2
        arrival = (r - x[wave]) / u[wave]
        at = np.where(arrival <= 0.05, r, x[wave] + u[wave] * 0.05)
        assert grains.size == np.count_nonzero(np.abs(at - r) < d / 20) >= per_wave // 2
        assert abs(grains.mean() - r) < 1e-9  # symmetric about the root
        # a cluster's grains rebound from it at most e A: within e A t of the root
        recoil = 0.01 * amp * 0.05
        arrived = grains[np.abs(grains - r) <= recoil]
        assert arrived.size == np.count_nonzero(np.abs(at - r) <= recoil)
    # free flight: the grains have crossed at the roots and parted, a few are near one
    assert max(g.size for g in near_root[0.0]) <= per_wave // 8


def test_a_newton_cradle_passes_the_blow_down_the_line_within_one_step() -> None:
    # three disks in a row 2 mm apart, the first at 1 m/s: at e = 1 it stops at the
    # second, which stops at the third, which leaves at 1 m/s, all within one step
    # (the second collision is caused by the first: it was not on the lines at the
    # step's start)
    from continuum.kinetic.disks import disk_step

    x, y = np.array([0.0, 0.002, 0.004]), np.zeros(3)
    u, v = np.array([1.0, 0.0, 0.0]), np.zeros(3)
    t = 0.01
    disk_step(x, y, u, v, t, D, 1.0)
    np.testing.assert_allclose(u, [0.0, 0.0, 1.0], atol=1e-15)
    # the first is stopped at 1 mm from the second, the second 1 mm from the third
    np.testing.assert_allclose(x, [0.001, 0.003, 0.004 + (t - 0.002)], atol=1e-15)


def _brute_disks(x: np.ndarray, y: np.ndarray, u: np.ndarray, v: np.ndarray, t_end: float,
                 e: float) -> int:  # fmt: skip
    """An independent event-driven gas: at each event every pair's contact time from the
    present places, all disks moved to the earliest, that pair struck. Returns the
    collisions."""
    t, struck = 0.0, 0
    i, j = np.triu_indices(x.size, 1)
    while True:
        rx, ry, wx, wy = x[i] - x[j], y[i] - y[j], u[i] - u[j], v[i] - v[j]
        b, ww, rr = rx * wx + ry * wy, wx * wx + wy * wy, rx * rx + ry * ry
        disc = b * b - ww * (rr - D * D)
        with np.errstate(divide="ignore", invalid="ignore"):
            s = np.where((b < 0) & (disc >= 0), (-b - np.sqrt(np.maximum(disc, 0))) / ww, np.inf)
        q = int(np.argmin(s))
        if t + s[q] > t_end:
            x += u * (t_end - t)
            y += v * (t_end - t)
            return struck
        struck += 1
        x += u * s[q]
        y += v * s[q]
        t += s[q]
        p, r = i[q], j[q]
        nx, ny = x[p] - x[r], y[p] - y[r]
        nn = math.hypot(nx, ny)
        nx, ny = nx / nn, ny / nn
        wn = (u[p] - u[r]) * nx + (v[p] - v[r]) * ny
        for m, sign in ((p, -1.0), (r, 1.0)):
            u[m] += sign * 0.5 * (1 + e) * wn * nx
            v[m] += sign * 0.5 * (1 + e) * wn * ny


@pytest.mark.parametrize("steps", [1, 7, 50])
def test_a_dense_gas_is_the_brute_force_event_driven_gas_whatever_the_step(steps: int) -> None:
    # 64 disks on an 8 x 8 lattice 1.6 mm apart (packing 0.31), moved by up to 0.25
    # mm, at 0.3 m/s: 116 collisions in 20 ms as the lattice flies apart, many of them
    # caused within a step by an earlier one; the same end state in one step, 7 or 50
    from continuum.kinetic.disks import disk_step

    rng = np.random.default_rng(19)
    gx, gy = np.meshgrid(np.arange(8) * 1.6e-3, np.arange(8) * 1.6e-3)
    x = gx.ravel() + rng.uniform(-2.5e-4, 2.5e-4, 64)
    y = gy.ravel() + rng.uniform(-2.5e-4, 2.5e-4, 64)
    u, v = rng.normal(0, 0.3, 64), rng.normal(0, 0.3, 64)
    e, t_end = 0.7, 0.02
    bx, by, bu, bv = x.copy(), y.copy(), u.copy(), v.copy()
    assert _brute_disks(bx, by, bu, bv, t_end, e) > 100
    for _ in range(steps):
        disk_step(x, y, u, v, t_end / steps, D, e)
    for got, want in ((x, bx), (y, by), (u, bu), (v, bv)):
        np.testing.assert_allclose(got, want, rtol=0, atol=1e-9)


def test_the_wall_law_keeps_the_speed_along_the_wall_and_scales_the_one_across_it() -> None:
    # wall_kick against the geometry, by another path: the velocity split into its
    # parts along the wall's tangent (s, 1) / sqrt(1 + s^2) and its normal
    # (1, -s) / sqrt(1 + s^2); the first is kept, the second becomes -e_w times itself
    from continuum.kinetic.disks import wall_kick

    rng = np.random.default_rng(5)
    s, u, v = rng.uniform(-2, 2, 200), rng.normal(0, 1, 200), rng.normal(0, 3, 200)
    for e_w in (0.0, 0.55, 1.0):
        du = wall_kick(u - s * v, s, e_w)
        u1, v1 = u - du, v + s * du
        root = np.sqrt(1 + s * s)
        along0, across0 = (s * u + v) / root, (u - s * v) / root
        along1, across1 = (s * u1 + v1) / root, (u1 - s * v1) / root
        np.testing.assert_allclose(along1, along0, rtol=0, atol=1e-12)
        np.testing.assert_allclose(across1, -e_w * across0, rtol=0, atol=1e-12)
    assert wall_kick(-0.4, 0.0, 0.5) == pytest.approx(-0.6)  # a wall along the chute


def test_a_disk_falling_onto_a_sloped_wall_leaves_it_by_the_closed_form() -> None:
    # the left wall x = a + s y (for the disk's centre), a disk moving into it while
    # accelerated down the chute: it touches at the root of x0 + u t = a + s y(t), is
    # sent back by the 2-D law there, and flies on; the same in one step and in 13
    from continuum.kinetic.disks import disk_step

    a, s, g, e_w, t_end = 0.01, 0.25, 8.5, 0.4, 0.02
    x0, y0, u0, v0 = 0.0135, 0.002, -0.3, 0.1
    # 0.5 g s t^2 + (s v0 - u0) t + (s y0 + a - x0) = 0, the smaller positive root
    qa, qb, qc = 0.5 * g * s, s * v0 - u0, s * y0 + a - x0
    tc = (-qb + math.sqrt(qb * qb - 4 * qa * qc)) / (2 * qa)
    assert 0 < tc < t_end
    xc, yc, vc = x0 + u0 * tc, y0 + v0 * tc + 0.5 * g * tc * tc, v0 + g * tc
    normal = u0 - s * vc
    du = (1 + e_w) * normal / (1 + s * s)
    u1, v1 = u0 - du, vc + s * du
    rest = t_end - tc
    want = [xc + u1 * rest, yc + v1 * rest + 0.5 * g * rest * rest, u1, v1 + g * rest]

    def left(y: np.ndarray) -> np.ndarray:
        return a + s * y

    def right(y: np.ndarray) -> np.ndarray:
        return 1.0 + 0 * y

    for steps in (1, 13):
        x, y, u, v = (np.array([c]) for c in (x0, y0, u0, v0))
        for _ in range(steps):
            disk_step(x, y, u, v, t_end / steps, D, 0.5, (left, right), e_w, g)
        np.testing.assert_allclose([x[0], y[0], u[0], v[0]], want, rtol=0, atol=1e-10)


@pytest.mark.parametrize("steps", [1, 9, 60])
def test_a_gas_in_a_funnel_does_not_depend_on_the_step(steps: int) -> None:
    # 40 disks falling into converging walls, striking them and each other: the same end
    # state in one step of 40 ms, in 9 or in 60 (every wall strike and every collision
    # done where it happens, whatever the step)
    from continuum.kinetic.disks import disk_step

    rng = np.random.default_rng(23)
    gx, gy = np.meshgrid(np.arange(8) * 2.2e-3, np.arange(5) * 2.2e-3)
    x = 0.006 + gx.ravel() + rng.uniform(-3e-4, 3e-4, 40)
    y = gy.ravel() + rng.uniform(-3e-4, 3e-4, 40)
    u, v = rng.normal(0, 0.3, 40), 0.2 + rng.normal(0, 0.1, 40)

    def left(y: np.ndarray) -> np.ndarray:
        return 0.0025 + 0.25 * y

    def right(y: np.ndarray) -> np.ndarray:
        return 0.0245 - 0.25 * y

    ref = [c.copy() for c in (x, y, u, v)]
    disk_step(*ref, 0.04, D, 0.7, (left, right), 0.4, 8.5)
    assert np.all(ref[0] >= left(ref[1]) - 1e-12) and np.all(ref[0] <= right(ref[1]) + 1e-12)
    assert float(np.abs(ref[2]).max()) > 0  # and they moved across
    for _ in range(steps):
        disk_step(x, y, u, v, 0.04 / steps, D, 0.7, (left, right), 0.4, 8.5)
    for got, want in zip((x, y, u, v), ref, strict=True):
        np.testing.assert_allclose(got, want, rtol=0, atol=1e-9)
