"""Invariants every run reports: energy, overlaps, grain accounting."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from sandbox.config import GrainConfig, PhysicsConfig
from sandbox.geometry import StraightChute
from sandbox.model import world
from sandbox.model.energy import check_energy
from sandbox.model.run import add_grain, simulate_chute
from sandbox.model.state import LoopState
from tests.sandbox.helpers import small_config

GRAINS = GrainConfig()


def _gas(e: float, steps: int = 20000) -> tuple[float, float, float]:
    """Kinetic energy before and after many collisions of 60 disks in a closed box."""
    physics = dataclasses.replace(
        PhysicsConfig(), restitution_grain_grain=e, restitution_grain_wall=e
    )
    space = world.make_space(physics, GRAINS, 60, gravity=False)
    # a closed box: the chute's walls plus a top and a bottom wall
    world.add_walls(space, StraightChute(name="box", width_m=0.03, length_m=0.03), GRAINS)
    for a, b in (((0.0, 0.0), (0.03, 0.0)), ((0.0, 0.03), (0.03, 0.03))):
        seg = world.pymunk.Segment(space.static_body, a, b, 0.0)
        seg.collision_type = world.WALL
        seg.elasticity = 0.0
        space.add(seg)
    rng = np.random.default_rng(2)
    bodies = []
    g = (np.arange(6) + 0.5) * 0.005
    for x in g:
        for y in g[:5] + 0.001:
            u, v = rng.normal(0, 0.2, 2)
            bodies.append(world.add_disk(space, GRAINS, float(x), float(y), float(u), float(v))[0])
    bodies = bodies[:60]

    def ke() -> float:
        return float(sum(b.mass * (b.velocity.x**2 + b.velocity.y**2) / 2 for b in bodies))

    k0 = ke()
    least = k0
    for _ in range(steps // 100):
        for _ in range(100):
            space.step(2e-5)
        least = min(least, ke())
    calls = sum(log.calls for log in world.contact_logs(space))
    assert calls > 100  # collisions did happen
    return k0, ke(), least


def test_elastic_collisions_conserve_kinetic_energy() -> None:
    k0, k1, _ = _gas(1.0)
    # restitution set on each arbiter to exactly 1 keeps the kinetic energy of thousands of
    # contacts to round-off (measured 2e-16); the tolerance leaves room for other platforms
    assert k1 == pytest.approx(k0, rel=1e-9)


def test_inelastic_collisions_only_lose_energy() -> None:
    k0, k1, least = _gas(0.4)
    assert k1 < k0
    assert k1 <= least * (1 + 1e-3)  # never rises again above the lowest seen, beyond noise


def test_every_run_reports_its_invariants() -> None:
    cfg = small_config()
    for chute in cfg.chutes:
        r = simulate_chute(cfg, chute, np.random.default_rng(1))
        inv = r.invariants
        assert r.entered == r.exited + r.remaining + r.escaped and r.escaped == 0
        # overlaps stay below 5% of the diameter (collision slop is 1%); measured ~0.2%
        assert 0 < inv["max_overlap_fraction"] < 0.05
        # mechanical energy v^2/2 - g y of the grains present never rises between reads
        # beyond the solver's overlap correction: measured ~1e-7 relative
        assert inv["energy_gain_relative"] < 1e-5


def test_a_run_beyond_an_invariant_limit_is_marked_failed(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """The limits are far above what sound runs show; lowered below the measured values,
    the same run must be flagged, with the reason in the manifest and the summary."""
    from sandbox.app.experiment import run_experiment
    from sandbox.model import records
    from sandbox.store.folder import read_json

    monkeypatch.setitem(records.INVARIANT_LIMITS, "max_overlap_fraction", 1e-9)
    out = tmp_path / "run"
    from sandbox.config import ScoreConfig

    small = small_config()
    cfg = dataclasses.replace(
        small,
        feed=dataclasses.replace(small.feed, batches=6),
        score=ScoreConfig(frames=4, box_m=0.005),
    )
    summary = run_experiment(cfg, out, workers=1, show_progress=False)
    manifest = read_json(out / "manifest.json")
    assert manifest["status"] == "failed"
    assert "max_overlap_fraction" in manifest["error"] and "exceeds its limit" in manifest["error"]
    for c in summary["chutes"].values():
        assert any("max_overlap_fraction" in v for v in c["violations"])
    assert (out / "exits.csv").exists()  # the results stay for inspection


def test_violations_in_words() -> None:
    from sandbox.model.records import ChuteResult, violations

    r = ChuteResult("c", {}, 10, 7, 1, 1, [(0.5, 0.25)], 1.0, 10, 0.1)
    words = violations(r)
    assert words[0].startswith("1 grains escaped through a wall (first at x = 0.5 m")
    assert "grain accounting: 10 entered but 7 exited + 1 remaining + 1 escaped = 9" in words[1]
    ok = ChuteResult("c", {}, 9, 9, 0, 0, [], 1.0, 10, 0.1, invariants={"energy_gain_relative": 0})
    assert violations(ok) == []


def test_trajectories_of_a_subset_of_grains() -> None:
    cfg = dataclasses.replace(small_config(), trajectory_every_grain=3)
    full = simulate_chute(small_config(), cfg.chutes[0], np.random.default_rng(0))
    part = simulate_chute(cfg, cfg.chutes[0], np.random.default_rng(0))
    ids = part.trajectories["grain_id"].astype(int)
    assert ids.size > 0 and np.all(ids % 3 == 0)
    keep = full.trajectories["grain_id"].astype(int) % 3 == 0
    for k in part.trajectories:  # the same rows as the full record's, for those grains
        np.testing.assert_array_equal(part.trajectories[k], full.trajectories[k][keep])
    assert all(np.array_equal(part.exits[k], full.exits[k]) for k in full.exits)


def test_energy_invariant_weighs_grains_of_different_mass() -> None:
    """Grains of sizes 0.6-1.4 x nominal (masses 0.36-1.96 x) in a dense, nearly
    inelastic batch: a heavy grain hitting a light one raises the plain sum of v^2 / 2
    while the mass-weighted sum falls. The run's energy figure must be the weighted
    one: below 1e-5 of the kinetic energy, as for equal grains (3.7e-6 on this feed;
    the unweighted sum read 7.3e-5), and the same to the last digit on a rerun."""
    base = small_config()
    config = dataclasses.replace(
        base,
        grains=GrainConfig(diameter_m=1e-3, size_spread=0.4),
        feed=dataclasses.replace(base.feed, batches=6, u_fluctuation_m_s=0.05, spacing_m=1.5e-3),
        physics=dataclasses.replace(base.physics, restitution_grain_grain=0.1),
    )
    runs = [simulate_chute(config, config.chutes[0], np.random.default_rng(1)) for _ in range(2)]
    assert runs[0].invariants["energy_gain_relative"] < 1e-5
    assert runs[0].invariants == runs[1].invariants


@pytest.mark.parametrize("counted", [True, False])
def test_a_grain_that_enters_and_strikes_a_counted_one_is_counted_from_its_entry(
    counted: bool,
) -> None:
    """Disk A, counted at a check, moves at 0.1 m/s; disk B enters 1.2 d behind it at
    1.1 m/s, as a continuous feed's new grain may, and strikes it before the next
    check. A alone gains (A'^2 - 0.1^2) / 2 with A' = (0.1 + 1.1) / 2 + e (1.1 - 0.1) / 2
    = 0.8 m/s (e = 0.4; B leaves at 0.4): 0.315 J/kg, which the check without B would
    report; the pair loses (1 - e^2) (1.0)^2 / 4 = 0.21 J/kg, and with B counted from
    its entry the check sees no rise."""
    mix = small_config().mixture
    physics = dataclasses.replace(PhysicsConfig(), restitution_grain_grain=0.4)
    space = world.make_space(physics, mix, 2, gravity=False)
    st = LoopState(space=space, rng=np.random.default_rng(0))
    reader, none = world.BodyReader(), np.zeros(0, dtype=np.intp)
    d = mix.types[0].diameter_m
    add_grain(st, mix, 0.0, 0.01, 0.0, 0.1, 1.0, 0.0, 0, 0)
    check_energy(st, *reader.read(space), mix, 0.0, False, none)  # A counted
    add_grain(st, mix, 0.0, 0.01 - 1.2 * d, 0.0, 1.1, 1.0, 0.0, 0, 0)  # B enters behind A
    for _ in range(100):  # 2 ms: B meets A after 0.2 ms
        space.step(2e-5)
    if not counted:
        st.entries.clear()
    ids, state = reader.read(space)
    assert np.sort(state[:, 3]) == pytest.approx([0.4, 0.8], rel=1e-3)  # the impact happened
    check_energy(st, ids, state, mix, 0.0, False, none)
    if counted:
        assert st.energy_gain == 0.0
    else:
        assert st.energy_gain == pytest.approx(0.5 * (0.8**2 - 0.1**2), rel=1e-3)
