"""Coarse-grained fields and the simulation-continuum check, on inputs with known answers."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest

from analysis.fields import coarse_grain, measured_diagram, velocity_roots
from continuum.wave import diagrams
from sandbox.compare.settings import CompareSettings
from sandbox.compare.thesis import BatchFields, compare_fields


@pytest.mark.parametrize("kernel", ["gaussian", "lucy"])
def test_field_mass_is_the_number_of_grains_and_flux_the_momentum(kernel: str) -> None:
    rng = np.random.default_rng(5)
    x = np.concatenate([rng.uniform(0, 0.3, 200), [0.0, 0.3, 0.0005]])  # some on the walls
    u = rng.normal(0, 0.1, x.size)
    f = coarse_grain(x, u, window=(0.0, 0.3), cells=90, width=0.004, kernel=kernel)
    assert f.density.sum() * f.dx == pytest.approx(x.size, rel=1e-12)
    assert f.flux.sum() * f.dx == pytest.approx(u.sum(), rel=1e-10, abs=1e-12)
    assert f.density.min() >= 0


def test_uniform_lattice_gives_its_density_within_the_gaussian_ripple() -> None:
    # a lattice of spacing a, half a spacing from each wall, continues itself in the
    # wall images; by Poisson summation a Gaussian of sd s smooths it to N/W with a
    # relative ripple of at most 2 exp(-2 pi^2 s^2 / a^2)
    n, width = 150, 0.3
    a = width / n
    x = (np.arange(n) + 0.5) * a
    for s in (0.5 * a, 0.8 * a):
        f = coarse_grain(x, window=(0.0, width), cells=75, width=s)
        bound = 2 * math.exp(-2 * math.pi**2 * s**2 / a**2)
        assert np.max(np.abs(f.density / (n / width) - 1)) <= bound + 1e-12


def test_lucy_cell_weights_match_brute_force_integration() -> None:
    c, xi = 0.01, 0.0123
    f = coarse_grain([xi], window=(0.0, 0.1), cells=20, width=c, kernel="lucy")
    # brute force: the kernel sampled finely and summed over each cell, image folded in
    fine = np.linspace(0, 0.1, 200001)
    s = np.abs(fine - xi) / c
    k = np.where(s < 1, 5 / (4 * c) * (1 + 3 * s) * (1 - s) ** 3, 0.0)
    s2 = np.abs(-fine - xi) / c  # image beyond the left wall
    k += np.where(s2 < 1, 5 / (4 * c) * (1 + 3 * s2) * (1 - s2) ** 3, 0.0)
    cell = np.minimum((fine / 0.005).astype(int), 19)
    brute = np.bincount(cell, weights=k, minlength=20) * (fine[1] - fine[0]) / 0.005
    brute /= brute.sum() * 0.005
    np.testing.assert_allclose(f.density, brute, atol=2e-3 * f.density.max())


def test_bad_field_input() -> None:
    with pytest.raises(ValueError, match="outside the window"):
        coarse_grain([0.5, 1.5], window=(0, 1), cells=10, width=0.1)
    with pytest.raises(ValueError, match="width"):
        coarse_grain([0.5], window=(0, 1), cells=10, width=0.0)
    with pytest.raises(ValueError, match="kernel"):
        coarse_grain([0.5], window=(0, 1), cells=10, width=0.1, kernel="box")


def test_clusters_and_voids_at_the_roots_of_a_periodic_velocity() -> None:
    # App. B: u = A cos(k x), wavelength lam: clusters where u falls through 0
    # (x = lam/4 + n lam), voids where it rises (x = 3 lam/4 + n lam)
    lam = 0.004
    x = np.linspace(0, 0.02, 2001)
    f = velocity_roots(x, 0.01 * np.cos(2 * np.pi * x / lam))
    np.testing.assert_allclose(f.clusters, lam / 4 + lam * np.arange(5), atol=1e-9)
    np.testing.assert_allclose(f.voids, 3 * lam / 4 + lam * np.arange(5), atol=1e-9)


def test_measured_diagram_recovers_a_known_one() -> None:
    rng = np.random.default_rng(3)
    r = rng.uniform(0, 500, 20000)
    q = r * (1 - r / 500) * rng.choice([-1, 1], r.size) + rng.normal(0, 1, r.size)
    md = measured_diagram(r, q, rho_max=500, bins=25)
    # per bin (width w = 20): the mean of Q over the bin's samples scatters by
    # sqrt(Q'^2 w^2 / 12 + noise^2) / sqrt(n) (|Q'| <= 1, noise 1) and sits
    # Q'' w^2 / 24 = -0.067 from Q at the centre; 4 standard errors plus that bias
    w, bias = 20.0, 2 / 500 * 20.0**2 / 24

    def tol(n: np.ndarray) -> np.ndarray:
        return 4 * np.sqrt(w**2 / 12 + 1) / np.sqrt(n) + bias

    exact = md.rho_fit * (1 - md.rho_fit / 500)
    n_all = md.count_right + md.count_left
    assert np.all(np.abs(md.q_fit[1:-1] - exact[1:-1]) <= tol(n_all))
    ok = md.count_right > 0
    err = np.abs(md.q_right[ok] - md.rho[ok] * (1 - md.rho[ok] / 500))
    assert np.all(err <= tol(md.count_right[ok]))


def _follow_the_leader(seed: int, width: float, rho_max: float, speed: float) -> BatchFields:
    """Grains without collisions, each at V(rho) = speed (1 - rho/rho_max), rho = 1/gap ahead.

    Its continuum limit is the LWR model q = speed rho (1 - rho / rho_max), walls at
    both ends (the right wall a half jam-gap ahead of the last grain).
    """
    rng = np.random.default_rng(seed)
    grid = np.linspace(0, width, 4001)
    profile = 120 + 200 * np.exp(-(((grid - 0.35 * width) / (0.1 * width)) ** 2))
    cdf = np.concatenate([[0], np.cumsum(0.5 * (profile[1:] + profile[:-1]) * np.diff(grid))])
    n = int(round(cdf[-1]))
    levels = (np.arange(n) + rng.uniform(0.2, 0.8, n)) / n * cdf[-1]
    x = np.interp(levels, cdf, grid)
    dt, frames_every, steps = 2e-4, 100, 1500
    taus, dens, flux = [], [], []
    for k in range(steps + 1):
        ahead = np.append(x[1:], width + 0.5 / rho_max)
        u = speed * np.clip(1 - 1 / ((ahead - x) * rho_max), 0, 1)
        if k % frames_every == 0:
            f = coarse_grain(x, u, window=(0.0, width), cells=100, width=0.01 * width)
            taus.append(k * dt)
            dens.append(f.density)
            flux.append(f.flux)
        x = np.minimum(x + dt * u, width)
    return BatchFields(seed, n, np.array(taus), np.array(dens), np.array(flux))


def test_continuum_reproduces_a_synthetic_flow_and_a_wrong_diagram_does_not() -> None:
    width, rho_max, speed = 1.0, 500.0, 1.0
    fields = [_follow_the_leader(s, width, rho_max, speed) for s in range(3)]
    settings = CompareSettings(cells=100, width_m=0.01, tau0_s=0.0)
    right = diagrams.from_formula(
        lambda r: speed * r * (1 - r / rho_max),
        rho_max,
        dq=lambda r: speed * (1 - 2 * r / rho_max),
        d2q=lambda r: -2 * speed / rho_max + 0 * r,
    )
    wrong = diagrams.from_formula(
        lambda r: 0.3 * speed * r * (1 - r / rho_max),
        rho_max,
        dq=lambda r: 0.3 * speed * (1 - 2 * r / rho_max),
        d2q=lambda r: -0.6 * speed / rho_max + 0 * r,
    )
    good = compare_fields(fields, width, settings, diagram=right, nu=1e-6)
    bad = compare_fields(fields, width, settings, diagram=wrong, nu=1e-6)
    fitted = compare_fields(fields, width, settings)
    g, b, f = (float(r.l1[-1]) for r in (good, bad, fitted))
    base = float(good.l1_baseline[-1])
    assert g < 0.05
    assert b > 3 * g
    assert g < 0.3 * base
    assert f < 0.5 * base


def test_compare_on_the_default_run(default_run, capsys) -> None:  # type: ignore[no-untyped-def]
    import json

    from sandbox import config as cfgmod
    from sandbox.app.cli import main
    from sandbox.compare.thesis import batch_fields
    from sandbox.store.folder import read_trajectories

    config = cfgmod.load(default_run / "config.toml")
    traj = read_trajectories(default_run / "trajectories.npz")
    straight = config.chutes[0]
    fields = batch_fields(traj[straight.name], straight, config, CompareSettings())
    assert len(fields) == config.feed.batches
    for f in fields:  # the field of each frame holds the whole batch
        np.testing.assert_allclose(f.density.sum(axis=1) * (0.3 / 150), f.count, rtol=1e-9)
    # a coarse kinetic model on three batches keeps this test quick; the full one is
    # the slow test below
    args = ["compare", str(default_run), "--json", "--classes", "8", "--refine", "1"]
    assert main([*args, "--batches", "3"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert set(out) == {"straight", "widening", "tapered", "bent"}  # none skipped
    for name, r in out.items():
        n = len(r["times"])
        assert n >= 5 and r["default_model"] == "particles" and r["batches"] == 3
        for key in ("l1", "l1_baseline", "l1_ensemble", "l1_ballistic"):
            assert len(r[key]) == n, (name, key)
        assert r["l1"] == r["models"]["particles"]["l1"]  # the default model's
        assert r["l1_se"] == r["models"]["particles"]["l1_se"]
        for model in ("particles", "kinetic"):
            assert len(r["models"][model]["correlation"]) == n
            assert r["models"][model]["l1"][0] == pytest.approx(0.0, abs=1e-9)  # its start
        assert r["l1"][0] == pytest.approx(0.0, abs=1e-9)  # the initial condition itself
        assert r["l1_ballistic"][0] == pytest.approx(0.0, abs=1e-9)
        assert (default_run / f"compare_first3_{name}.png").stat().st_size > 10_000
    # batches meet on the bent chute (11 grains a batch in all 16), never on the straight
    assert out["straight"]["batches_meet_grains"] == 0.0
    assert out["bent"]["batches_meet_grains"] > 1.0
    for r in out.values():  # the thesis model too, between moving walls where need be
        thesis = r["models"]["thesis"]
        assert len(thesis["l1"]) == len(thesis["correlation"]) == len(r["times"])
        assert thesis["l1"][0] == pytest.approx(0.0, abs=1e-9)  # its initial condition
        assert all(math.isfinite(v) for v in thesis["l1"])
        assert len(thesis["mass_lost"]) == len(r["times"])
        assert thesis["mass_lost"][0] == pytest.approx(0.0, abs=1e-9)
    for name in ("straight", "bent"):  # fixed walls: the scheme keeps every grain
        assert max(abs(v) for v in out[name]["models"]["thesis"]["mass_lost"]) < 1e-9
    saved = json.loads((default_run / "compare_first3.json").read_text())
    assert saved["chutes"]["straight"]["l1"] == out["straight"]["l1"]


@pytest.fixture(scope="module")
def issue_18_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The default experiment as it was when issue 18 set its targets: each chute fed
    what its own feed line holds (150 grains a batch, 75 on the narrower widening
    chute), not all at the shortest line's rate."""
    from sandbox.app.cli import main

    folder = tmp_path_factory.mktemp("issue-18")
    config = folder / "own_lines.toml"
    config.write_text("[feed]\nequal_throughput = false\n")
    out = folder / "run"
    assert main(["run", str(config), "--out", str(out), "--quiet"]) == 0
    return out


def _frame(times: list[float], t: float) -> int:
    return min(range(len(times)), key=lambda k: abs(times[k] - t))


@pytest.mark.slow
def test_the_kinetic_models_follow_the_default_run(default_run: Path) -> None:
    """Issue 18's check on the default experiment: the default model (the kinetic
    equation with particles) and the class model below a constant density at every
    compared frame on every chute, every grain kept, and the default's pattern
    correlated with the simulation's on the straight chute; the thesis model behind it
    at the last frame on every chute. (The issue's 0.33 at the last frame is not met
    here on the straight and tapered chutes, 0.405 and 0.445: 75-grain batches, see the
    test below and the README.)"""
    import json

    from sandbox.app.cli import main

    assert main(["compare", str(default_run)]) == 0
    out = json.loads((default_run / "compare.json").read_text())["chutes"]
    for name, r in out.items():
        part, classes = r["models"]["particles"], r["models"]["kinetic"]
        assert r["l1"] == part["l1"], name  # the default model's
        for model in (part, classes):
            assert all(a < b for a, b in zip(model["l1"][1:], r["l1_baseline"][1:],
                                             strict=True)), name  # fmt: skip
            # every grain kept: walls that push faster than the initial classes once let
            # grains out through them (a third of the tapered chute's batch, half the bent's)
            assert max(abs(m) for m in model["mass_lost"]) < 1e-9, name
    # on the bent chute, where one depth per batch fails, particles are far ahead
    assert out["bent"]["l1"][-1] < 0.7 * out["bent"]["models"]["kinetic"]["l1"][-1]
    assert out["straight"]["models"]["particles"]["correlation"][-1] >= 0.7
    for name, r in out.items():  # the thesis model, between moving walls where need be
        assert r["models"]["thesis"]["l1"][-1] > r["l1"][-1], name
    # collisions by the grains' own depths: ahead of P(t) at every frame on the straight
    # and widening chutes, and the issue's 0.33 met on the straight one
    assert main(["compare", str(default_run), "--particle-collisions", "depth"]) == 0
    depth = json.loads((default_run / "compare.json").read_text())["chutes"]
    for name in ("straight", "widening"):
        by_depth = depth[name]["models"]["particles"]["l1"][1:]
        by_p = out[name]["models"]["particles"]["l1"][1:]
        assert all(a < b for a, b in zip(by_depth, by_p, strict=True)), name
    assert depth["straight"]["models"]["particles"]["l1"][-1] <= 0.33


@pytest.mark.slow
def test_the_issue_18_targets_on_the_feed_they_were_set_on(issue_18_run: Path) -> None:
    """Issue 18's targets were set on 150-grain batches (its constant-density baseline
    at 0.42 s, 0.468, is this run's 0.470); on them, at the issue's last frame (0.42
    s): the default model below a constant density at every frame on every chute, at
    most 0.33 on the straight, widening and tapered chutes, and correlated at least 0.7
    on the straight one. (Not asserted, because not met: the bent chute below the other
    batches' mean, the issue's goal beyond: 0.385 against 0.319 at 0.42 s.)"""
    import json

    from sandbox.app.cli import main

    assert main(["compare", str(issue_18_run)]) == 0
    out = json.loads((issue_18_run / "compare.json").read_text())["chutes"]
    for name, r in out.items():
        assert r["default_model"] == "particles"
        assert all(a < b for a, b in zip(r["l1"][1:], r["l1_baseline"][1:], strict=True)), name
    for name in ("straight", "widening", "tapered"):
        r = out[name]
        k = _frame(r["times"], 0.42)
        assert abs(r["times"][k] - 0.42) < 0.011 and r["l1"][k] <= 0.33, name
    straight = out["straight"]
    k = _frame(straight["times"], 0.42)
    assert straight["models"]["particles"]["correlation"][k] >= 0.7


def test_a_diagram_in_its_own_units_is_scaled_to_the_measured_one() -> None:
    # the same LWR flow, given the diagram in units where rho_max = 2 and Q_max = 7:
    # with scaling, the prediction is the one in measured units (same L1)
    width, rho_max, speed = 1.0, 500.0, 1.0
    fields = [_follow_the_leader(0, width, rho_max, speed)]
    settings = CompareSettings(cells=100, width_m=0.01, tau0_s=0.0)
    measured = max(float(f.density.max()) for f in fields) * 1.05

    def lwr(r_max: float, q_max: float) -> diagrams.FundamentalDiagram:
        return diagrams.from_formula(
            lambda r: 4 * q_max * (r / r_max) * (1 - r / r_max),
            r_max,
            dq=lambda r: 4 * q_max / r_max * (1 - 2 * r / r_max),
            d2q=lambda r: -8 * q_max / r_max**2 + 0 * r,
        )

    # in measured units the fitted Q_max sets b, so build the reference with the same shape
    plain = compare_fields(
        fields, width, settings, diagram=lwr(measured, 125.0), nu=1e-6, scale=True
    )
    scaled = compare_fields(fields, width, settings, diagram=lwr(2.0, 7.0), nu=1e-6, scale=True)
    np.testing.assert_allclose(scaled.l1, plain.l1, rtol=1e-6, atol=1e-9)
    assert scaled.scale_density == pytest.approx(2.0 / measured)


def test_compare_with_collisions_by_the_grains_own_depths(default_run, capsys) -> None:  # type: ignore[no-untyped-def]
    """``--particle-collisions depth``: the particle model collides grains that cross
    within a diameter in depth, one particle a grain, and ``compare.json`` says so (on
    the straight chute alone, through ``compare_models``, which the command writes out;
    the command itself refuses a rule it does not know)."""
    from sandbox import config as cfgmod
    from sandbox.app.cli import main
    from sandbox.compare.models import ModelOptions, compare_models
    from sandbox.store.folder import read_trajectories

    config = cfgmod.load(default_run / "config.toml")
    config = dataclasses.replace(config, chutes=config.chutes[:1])
    traj = read_trajectories(default_run / "trajectories.npz")
    got = compare_models(config, traj, CompareSettings(), options=ModelOptions(8, 1, "depth"))
    r = got["straight"].as_dict()
    part = r["models"]["particles"]
    assert part["collisions"] == "depth" and part["copies"] == 1
    assert "depths within d" in part["collision_fraction_rule"]
    assert max(abs(m) for m in part["mass_lost"]) < 1e-9
    assert part["l1"][0] == pytest.approx(0.0, abs=1e-9)
    assert part["l1"][-1] < r["l1_baseline"][-1]
    args = ["compare", str(default_run), "--particle-collisions", "sometimes"]
    with pytest.raises(SystemExit):
        main(args)
    assert "invalid choice: 'sometimes'" in capsys.readouterr().err


@pytest.mark.parametrize("count", ["1", "0", "-3"])
def test_compare_refuses_fewer_than_two_batches(default_run, capsys, count: str) -> None:  # type: ignore[no-untyped-def]
    from sandbox.app.cli import main

    before = sorted(p.name for p in default_run.iterdir())
    assert main(["compare", str(default_run), "--batches", count]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [f"chute compare: error: --batches = {count} is not allowed: a whole number "
                   ">= 2 (the other batches' mean needs two)"]  # fmt: skip
    assert sorted(p.name for p in default_run.iterdir()) == before  # nothing written


def test_first_batches_keeps_the_rows_of_the_lowest_batch_numbers() -> None:
    from sandbox.compare.batches import first_batches

    batch = np.array([3, 1, 2, 1, 3, 0, 2])
    traj = {"c": {"batch": batch, "x": np.arange(7.0)}}
    got = first_batches(traj, 2)["c"]
    np.testing.assert_array_equal(got["batch"], [1, 1, 0])
    np.testing.assert_array_equal(got["x"], [1.0, 3.0, 5.0])
    assert first_batches(traj, None) is traj
    assert first_batches(traj, 9)["c"]["batch"].size == 7  # more than there are: all


def test_the_hard_disk_gas_reproduces_the_default_runs_chutes_up_to_their_horizon(
    default_run: Path,
) -> None:
    """An independent code path for the simulation: the batch's grains at tau0 as a
    frictionless hard-disk gas (``--particle-collisions disks``, theory §9.9) follow
    pymunk's grains at every later frame of the straight and widening chutes, and up to
    0.30 s on the tapered and bent ones, where their walls converge and bend and strike
    the disks within the gas's steps: L1 / grains at most 0.05 (measured at most 0.002
    to 0.36 s and 0.001 at the last frame on the straight and widening chutes, for
    batches 0-3; up to 0.30 s at most 0.0012 on the tapered
    chute and 0.038 on the bent one over all 16 batches, whose chaos parts them from the
    simulation from 0.32-0.42 s, as it parts the simulation from itself; free flight of
    the same grains reads 0.39-0.44 at the last frame on the straight and widening
    chutes). Four batches a chute."""
    from analysis.fields import l1
    from sandbox import config as cfgmod
    from sandbox.compare.batches import compared_batches
    from sandbox.compare.kinetic import particle_prediction, xi_profile
    from sandbox.store.folder import read_trajectories

    config = cfgmod.load(default_run / "config.toml")
    traj = read_trajectories(default_run / "trajectories.npz")
    s = CompareSettings()
    for chute in config.chutes:
        horizon = 0.30 if chute.name in ("tapered", "bent") else math.inf
        for bg, k0 in compared_batches(traj[chute.name], config, s.tau0_s)[0][:4]:
            taus = bg.tau[k0:]
            taus = taus[taus <= horizon + 1e-3]  # frames are 1e-5 s off the 0.02 s grid
            got = particle_prediction(bg, k0, taus, chute, config, s.cells, s.width_m, "disks")
            sim = [xi_profile(bg.frames[k0 + m], chute, s.cells, s.width_m)
                   for m in range(taus.size)]  # fmt: skip
            dist = l1(got, np.array(sim), 1.0 / s.cells, bg.count)
            assert taus[-1] > min(0.4, horizon - 0.01), (chute.name, taus[-1])
            assert dist.max() <= 0.05, (chute.name, bg.batch, dist.max())


def test_the_forecast_is_the_mean_of_hard_disk_gases_from_moved_starts(
    default_run: Path,
) -> None:
    """``--particle-collisions forecast`` (theory §9.9): the mean of FORECAST_MEMBERS
    hard-disk gases, member m from the batch's grains moved by normal noise of sd f d
    seeded by (batch, m); built here member by member. Where the flow is not chaotic
    (the straight chute) the members stay together and the forecast follows the
    simulation as the single gas does (L1 at most 0.05)."""
    import dataclasses

    from analysis.fields import l1
    from sandbox import config as cfgmod
    from sandbox.compare.batches import compared_batches
    from sandbox.compare.kinetic import particle_prediction, xi_profile
    from sandbox.compare.rules import FORECAST_MEMBERS
    from sandbox.store.folder import read_trajectories

    config = cfgmod.load(default_run / "config.toml")
    traj = read_trajectories(default_run / "trajectories.npz")
    s = CompareSettings()
    chute = config.chutes[0]
    sd = config.physics.overlap_fraction * config.grains.diameter_m
    assert chute.name == "straight" and sd == pytest.approx(1e-5)
    bg, k0 = compared_batches(traj[chute.name], config, s.tau0_s)[0][1]
    taus = bg.tau[k0:]
    got = particle_prediction(bg, k0, taus, chute, config, s.cells, s.width_m, "forecast")
    members = []
    for m in range(FORECAST_MEMBERS):
        g = dict(bg.frames[k0])
        noise = np.random.default_rng([bg.batch, m]).normal(0.0, sd, (2, g["x"].size))
        g["x"], g["y"] = g["x"] + noise[0], g["y"] + noise[1]
        frames = list(bg.frames)
        frames[k0] = g
        moved = dataclasses.replace(bg, frames=tuple(frames))
        members.append(particle_prediction(moved, k0, taus, chute, config, s.cells, s.width_m,
                                           "disks"))  # fmt: skip
    np.testing.assert_allclose(got, sum(members) / FORECAST_MEMBERS, rtol=1e-12, atol=1e-12)
    assert not np.array_equal(members[0], members[1])  # the starts were moved
    sim = [xi_profile(bg.frames[k0 + m], chute, s.cells, s.width_m) for m in range(taus.size)]
    assert l1(got, np.array(sim), 1.0 / s.cells, bg.count).max() <= 0.05


def test_the_compare_table_leads_with_the_default_model() -> None:
    """The terminal's table: per chute a few frames, the default model's L1 (``l1``)
    first, then the class model's and the thesis's, the references, and the default
    model's correlation; a skipped chute says why."""
    from sandbox.app.tables import compare_table

    n = 6
    times = [0.04 + 0.02 * k for k in range(n)]
    bases = {"particles": 0.1, "kinetic": 0.2, "thesis": 0.3, "baseline": 0.4,
             "ensemble": 0.5, "ballistic": 0.6}  # fmt: skip
    series = {name: [base + 0.001 * k for k in range(n)] for name, base in bases.items()}
    chute = {
        "times": times, "default_model": "particles", "l1": series["particles"],
        "l1_baseline": series["baseline"], "l1_ensemble": series["ensemble"],
        "l1_ballistic": series["ballistic"],
        "models": {
            "particles": {"l1": series["particles"], "correlation": [0.9] * n,
                          "collisions": "batch"},
            "kinetic": {"l1": series["kinetic"], "correlation": [0.1] * n},
            "thesis": {"l1": series["thesis"], "correlation": [0.0] * n},
        },
    }  # fmt: skip
    lines = compare_table({"straight": chute, "odd": {"skipped": "one row"}}).splitlines()
    assert "particles" in lines[0] and "(the default model)" in lines[0]
    assert lines[1].split()[3:6] == ["particles", "classes", "thesis"]
    rows = [line.split() for line in lines if line.startswith("straight")]
    assert [r[1] for r in rows] == ["0.08", "0.12", "0.14"]  # frames n//3, 2n//3, n-1
    last = rows[-1]
    assert last[2:8] == ["0.105", "0.205", "0.305", "0.405", "0.505", "0.605"]
    assert last[8] == "0.90"  # the default model's correlation, not the class model's
    assert any("odd" in line and "skipped: one row" in line for line in lines)


def test_batches_meet_counts_each_batchs_grains_near_another_batch_up_to_the_last_frame() -> None:
    """Two batches 0.02 s apart, frames every 0.02 s from tau = 0.04 (batch 0 has one
    frame more than batch 1, so the frames compared end at tau = 0.10 for both). Grain
    0 (batch 0) and grain 2 (batch 1) are 0.5 mm apart at t = 0.08: both count. Grains
    1 and 3 meet at t = 0.12, which is batch 1's tau 0.10 but batch 0's tau 0.12: grain
    3 counts, grain 1 does not. Two grains of one batch close together never count."""
    from sandbox import config as cfgmod
    from sandbox.compare.batches import batches_meet

    config = cfgmod.from_dict({})
    rows = []  # grain_id, batch, t, x, y
    for t in (0.04, 0.06, 0.08, 0.10, 0.12):
        rows += [(0, 0, t, 0.010, 0.5), (1, 0, t, 0.0104 if t == 0.06 else 0.100, 0.5)]
    for t in (0.06, 0.08, 0.10, 0.12):
        rows += [(2, 1, t, 0.0105 if t == 0.08 else 0.200, 0.5),
                 (3, 1, t, 0.1005 if t == 0.12 else 0.300, 0.5)]  # fmt: skip
    cols = np.array(rows)
    traj = {"grain_id": cols[:, 0], "batch": cols[:, 1], "t": cols[:, 2], "x": cols[:, 3],
            "y": cols[:, 4], "vx": 0 * cols[:, 0], "vy": 0 * cols[:, 0]}  # fmt: skip
    assert batches_meet(traj, config, 0.04) == pytest.approx((1 + 2) / 2)  # {0}, {2, 3}
    far = {**traj, "x": np.where(traj["batch"] == 1, traj["x"] + 1.0, traj["x"])}
    assert batches_meet(far, config, 0.04) == 0.0
