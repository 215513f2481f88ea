"""Mixtures of grain types: restitution per pair of types (and per type with the walls),
shares of the feed, exit records that name each grain's type, and scores by each type's
outline."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest

from analysis.ejection import EjectorArray
from analysis.linescan import Outline
from analysis.scores import score_exits
from sandbox import config as cfgmod
from sandbox.app.experiment import run_experiment
from sandbox.app.scoring import score_records
from sandbox.config import ExperimentConfig, GrainConfig, Mixture, PhysicsConfig, ScoreConfig
from sandbox.errors import ConfigError, ResultsError
from sandbox.geometry import StraightChute
from sandbox.model import world
from sandbox.model.run import simulate_chute
from sandbox.store.folder import read_exits, read_snapshots
from tests.sandbox.helpers import small_config

SMALL = GrainConfig(name="small", diameter_m=1e-3)
BIG = GrainConfig(name="big", fraction=0.3, diameter_m=2e-3, density_kg_m3=2600.0)
PAIRS = {"small-small": 0.1, "small-big": 0.55, "big-big": 0.8, "big-wall": 0.9}
E_WALL = 0.25  # small-wall: not named, so restitution_grain_wall


def _physics() -> PhysicsConfig:
    return dataclasses.replace(
        PhysicsConfig(),
        restitution_grain_grain=0.4,
        restitution_grain_wall=E_WALL,
        restitution_pairs=dict(PAIRS),
    )


def _mixture() -> Mixture:
    return Mixture((SMALL, BIG), _physics())


def _head_on(ka: int, kb: int) -> tuple[float, dict[tuple[str, str], int]]:
    """Grain of type kb moving at 1 m/s onto grain of type ka at rest: measured e
    (separation / approach speed) and each handler's call count."""
    mix = _mixture()
    space = world.make_space(mix.physics, mix, 2, gravity=False)
    ta, tb = mix.types[ka], mix.types[kb]
    gap = 0.5 * (ta.diameter_m + tb.diameter_m) + 1e-4
    a, _ = world.add_grain(space, ta, 0.0, 0.0, 0.0, 0.0, type_index=ka)
    b, _ = world.add_grain(space, tb, gap, 0.0, -1.0, 0.0, type_index=kb)
    for _ in range(4000):
        space.step(2e-5)
    p0 = a.mass * 0.0 + b.mass * -1.0
    assert a.mass * a.velocity.x + b.mass * b.velocity.x == pytest.approx(p0, rel=1e-12)
    return b.velocity.x - a.velocity.x, {k: c.calls for k, c in world.pair_logs(space).items()}


EVERY_PAIR = {
    ("small", "small"),
    ("small", "big"),
    ("big", "big"),
    ("small", "wall"),
    ("big", "wall"),
}
"""The pairs of the two-type mixture that have a restitution handler each."""


@pytest.mark.parametrize(("ka", "kb"), [(0, 0), (0, 1), (1, 0), (1, 1)])
def test_each_pair_of_types_has_its_own_restitution(ka: int, kb: int) -> None:
    names = ("small", "big")
    pair = tuple(sorted((names[ka], names[kb]), key=names.index))
    e = PAIRS[f"{pair[0]}-{pair[1]}"]
    measured, calls = _head_on(ka, kb)
    assert measured == pytest.approx(e, abs=1e-3)  # as the single-type tests
    # only the handler of this pair ran (both orders of the pair reach the same one)
    assert set(calls) == EVERY_PAIR  # a handler for each pair and each type with the walls
    assert {k: n for k, n in calls.items() if n} == {pair: calls[pair]}
    assert calls[pair] > 0


@pytest.mark.parametrize(("kind", "e"), [(0, E_WALL), (1, PAIRS["big-wall"])])
def test_each_type_has_its_own_wall_restitution(kind: int, e: float) -> None:
    mix = _mixture()
    space = world.make_space(mix.physics, mix, 1, gravity=False)
    world.add_walls(space, StraightChute(name="box", width_m=0.01, length_m=0.02), mix)
    t = mix.types[kind]
    body, _ = world.add_grain(space, t, 0.5 * t.diameter_m + 1e-3, 0.01, -1.0, 0.0, type_index=kind)
    for _ in range(400):
        space.step(2e-5)
    assert body.velocity.x == pytest.approx(e, abs=1e-3)
    calls = {k: c.calls for k, c in world.pair_logs(space).items()}
    assert set(calls) == EVERY_PAIR
    assert {k: n for k, n in calls.items() if n} == {(t.name, "wall"): calls[(t.name, "wall")]}
    assert calls[(t.name, "wall")] > 0


def _config(**kw: object) -> ExperimentConfig:
    base = small_config()
    return dataclasses.replace(
        base,
        physics=_physics(),
        grains=SMALL,
        grain_types=(BIG,),
        feed=dataclasses.replace(base.feed, spacing_m=3e-3, batches=6, delay_s=0.03),
        score=ScoreConfig(frames=4, box_m=0.005),
        **kw,  # type: ignore[arg-type]
    )


def test_feed_shares_follow_the_fractions_and_exits_name_the_types(tmp_path: Path) -> None:
    config = _config()
    run_experiment(config, tmp_path / "run", show_progress=False)
    ex = read_exits(tmp_path / "run" / "exits.csv")
    again = simulate_chute(config, config.chutes[0], np.random.default_rng(0))
    n_big = n = 0
    for chute in config.chutes:
        types = ex[chute.name]["type"]
        assert set(types) <= {"small", "big"}
        n_big += int(np.sum(types == "big"))
        n += types.size
    # binomial count of big grains: within 3.5 standard deviations of n * 0.3
    assert abs(n_big - 0.3 * n) < 3.5 * math.sqrt(n * 0.3 * 0.7)
    rows = (tmp_path / "run" / "exits.csv").read_text().splitlines()
    assert rows[0].endswith(",type")
    assert len(rows) - 1 == n  # a row for every grain that left
    assert {r.split(",")[4] for r in rows[1:]} == {"disk"}
    # the same seed gives the same types and records
    other = simulate_chute(config, config.chutes[0], np.random.default_rng(0))
    assert np.array_equal(again.exits["type"], other.exits["type"])
    assert set(other.exits) == set(again.exits) and len(other.exits["t"]) > 0
    for k in other.exits:
        np.testing.assert_array_equal(again.exits[k], other.exits[k])


def test_energy_invariant_holds_for_grains_of_two_densities() -> None:
    config = _config()
    r = simulate_chute(config, config.chutes[0], np.random.default_rng(3))
    assert r.invariants["energy_gain_relative"] < 1e-5
    assert r.exited == r.entered


def test_equal_outlines_score_as_one_type() -> None:
    """Two types of the same 1 mm disk: the per-type outline path must give the disk
    path's hits, touching groups and c, and its Monte Carlo null the exact one."""
    config = _config()
    ex = simulate_chute(config, config.chutes[0], np.random.default_rng(5)).exits
    args = (ex["x"], ex["t"], ex["vy"], config.chutes[0].exit_width_m)
    kw = {"frames": 4, "box_m": 0.01, "radius_m": 5e-4, "ejector": EjectorArray()}
    one = score_exits(*args, **kw)  # type: ignore[arg-type]
    kinds = (ex["type"] == "big").astype(np.int64)
    two = score_exits(
        *args,
        **kw,  # type: ignore[arg-type]
        angle=np.zeros(ex["x"].size),
        outline=(Outline.disk(5e-4), Outline.disk(5e-4)),
        type_index=kinds,
    )
    assert two.outlines == "per grain type"
    assert (two.collateral_hits, two.yield_loss, two.cluster_sizes) == (
        one.collateral_hits,
        one.yield_loss,
        one.cluster_sizes,
    )
    assert two.c == one.c and two.c_km == one.c_km
    null_one = one.collateral_hits / one.collateral_index
    null_two = two.collateral_hits / two.collateral_index
    se = null_two * two.collateral_index_se / two.collateral_index
    assert abs(null_two - null_one) < 3 * se


def test_a_mixture_is_scored_by_each_types_outline() -> None:
    config = dataclasses.replace(_config(), chutes=small_config().chutes[:1])
    ex = simulate_chute(config, config.chutes[0], np.random.default_rng(5)).exits
    scores = score_records(config, {c.name: ex for c in config.chutes})
    assert scores[config.chutes[0].name].outlines == "per grain type"
    bad = dict(ex, type=np.where(ex["type"] == "big", "pebble", ex["type"]))
    with pytest.raises(ResultsError, match="pebble"):
        score_records(config, {c.name: bad for c in config.chutes})


def test_mixture_config_round_trips_and_bad_mixtures_are_refused() -> None:
    config = _config()
    assert cfgmod.from_dict(cfgmod.to_dict(config)) == config
    text = cfgmod.to_toml(config)
    assert "small-big = 0.55" in text

    def load(**changes: object) -> None:
        data = cfgmod.to_dict(config)
        for key, value in changes.items():
            section, _, field = key.partition("__")
            if field:
                data[section][field] = value
            else:
                data[section] = value
        cfgmod.from_dict(data)

    cases = [
        ({"physics__restitution_pairs": {"small-pebble": 0.5}}, "grain types"),
        (
            {"physics__restitution_pairs": {"small-big": 0.5, "big-small": 0.6}},
            "one value per pair",
        ),
        ({"physics__restitution_pairs": {"wall-big": 0.5}}, "a-wall"),
        ({"physics__restitution_pairs": {"small-big": 1.5}}, "restitution_pairs.small-big"),
        ({"grain_types": [{"name": "big", "fraction": 1.0}]}, "less than 1"),
        ({"grain_types": [{"name": "small", "fraction": 0.2}]}, "no other grain type"),
        ({"grain_types": [{"name": "big", "fraction": 0.0}]}, "> 0"),
        ({"grain_types": [{"name": "wall", "fraction": 0.1}]}, "other than 'wall'"),
        ({"grain_types": [{"name": "b", "fraction": 0.1, "diameter_m": -1}]}, "grain_types[0]"),
        ({"grains__fraction": 0.5}, "grains.fraction"),
    ]
    for change, words in cases:
        with pytest.raises(ConfigError) as err:
            load(**change)
        assert words in str(err.value), (change, str(err.value))


def test_a_single_type_writes_the_files_it_wrote_before(tmp_path: Path) -> None:
    """One type: the exit file gains only the type column, named by [grains].name."""
    config = dataclasses.replace(small_config(), score=ScoreConfig(frames=4, box_m=0.005))
    run_experiment(config, tmp_path / "one", show_progress=False)
    ex = read_exits(tmp_path / "one" / "exits.csv")
    assert set(ex) == {c.name for c in config.chutes}
    assert [set(e["type"]) for e in ex.values()] == [{"grain"}] * len(config.chutes)
    # a file from before mixtures (no type column) reads as one type
    path = tmp_path / "one" / "exits.csv"
    lines = path.read_text().splitlines()
    path.write_text("\n".join(line.rsplit(",", 1)[0] for line in lines) + "\n")
    old = read_exits(path)
    assert set(old) == set(ex)
    assert [set(e["type"]) for e in old.values()] == [{""}] * len(config.chutes)
    scores = score_records(config, old)
    assert set(scores) == {c.name for c in config.chutes}


def test_snapshots_carry_each_grains_type_and_size_and_are_drawn_by_them(tmp_path: Path) -> None:
    from matplotlib.collections import EllipseCollection

    from sandbox.draw.figures import snapshot_figure
    from sandbox.model.records import SNAPSHOT_COLUMNS

    spread = dataclasses.replace(SMALL, size_spread=0.2)
    config = dataclasses.replace(_config(snapshot_times_s=(0.15,)), grains=spread)
    run_experiment(config, tmp_path / "run", show_progress=False)
    snaps = read_snapshots(tmp_path / "run" / "snapshots.npz")
    pos = np.concatenate([s[0.15] for s in snaps.values()])
    assert pos.shape[1] == len(SNAPSHOT_COLUMNS) == 5
    kinds, scale = pos[:, 3], pos[:, 4]
    assert set(kinds.tolist()) == {0.0, 1.0}  # both types on the chutes
    assert np.all(scale[kinds == 1] == 1.0)  # "big" has no size spread
    small = scale[kinds == 0]
    assert small.min() >= 0.8 and small.max() <= 1.2 and small.std() > 0.05
    # drawn: each grain at its own size, each type in its own colour
    types = [(t.name, t.diameter_m, None) for t in config.types]
    fig, _ = snapshot_figure(config.chutes, snaps, 1e-3, None, types)
    drawn = [c for ax in fig.axes for c in ax.collections if isinstance(c, EllipseCollection)]
    colours = {tuple(np.round(c, 3)) for coll in drawn for c in coll.get_facecolor()}
    assert len(colours) == 2
    widths = np.concatenate([coll.get_widths() for coll in drawn])
    expected = np.where(pos[:, 3] == 0, 1e-3, 2e-3) * pos[:, 4]
    # grains under the figure's least visible size are drawn at it, the rest at their own
    np.testing.assert_allclose(np.sort(widths), np.maximum(np.sort(expected), widths.min()))
    assert widths.max() == pytest.approx(expected.max())
