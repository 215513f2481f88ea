"""The quick paths of a read against plain ones written out here: the wall approach of
the adaptive step, found only for the (grain, piece) pairs a grain's speed could close,
against every pair; the close pairs of grains, found on a grid, against every pair; the
matching of two reads' bodies against ``np.intersect1d``; the body reader against
pymunk's bodies one by one."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from sandbox.config import ExperimentConfig
from sandbox.geometry import BentChute, ChannelledChute, Chute, StraightChute, TaperedChute
from sandbox.model import energy, world
from sandbox.model import pairs as pairsmod
from sandbox.model import step as stepmod
from sandbox.model.pairs import close_pairs


def _every_pair(
    rule: stepmod.StepRule, state: np.ndarray, horizon: float
) -> tuple[float, np.ndarray]:
    """The wall approach and each grain's kick over every (grain, piece) pair and every
    tip, by the rule's definition (``StepRule.wall_approach``), with no pair left out."""
    best = 0.0
    kick = np.zeros((len(state), 2))
    spin = float(np.abs(state[:, 5]).max()) * rule.reach if rule.spins else 0.0
    slack = stepmod.SLACK_FRACTION * rule.thin
    for g, (x, y, vx, vy, _, _) in enumerate(state):
        fastest = 0.0
        for x0, y0, x1, y1 in rule.segments:
            length = max(math.hypot(x1 - x0, y1 - y0), 1e-300)
            tx, ty = (x1 - x0) / length, (y1 - y0) / length
            nx, ny = -ty, tx
            side = (x - x0) * nx + (y - y0) * ny
            sign = math.copysign(1.0, side) if side else 0.0
            towards = -sign * (vx * nx + vy * ny)
            gap = abs(side) - rule.reach
            when = max(gap, 0.0) / max(towards, 1e-300)
            along = ((x - x0) * tx + (y - y0) * ty) + (vx * tx + vy * ty) * when
            w = (towards if -rule.reach <= along <= length + rule.reach else 0.0) + spin
            if w > 0 and gap <= w * horizon + slack:
                best = max(best, w)
                if w >= fastest:
                    fastest, kick[g] = w, rule.rebound * w * np.array([sign * nx, sign * ny])
        for tx_, ty_ in rule.tips:
            dist = max(math.hypot(x - tx_, y - ty_), 1e-300)
            w = -((x - tx_) * vx + (y - ty_) * vy) / dist + spin
            if w > 0 and dist - rule.reach <= w * horizon + slack:
                best = max(best, w)
                if w >= fastest:
                    out = np.array([x - tx_, y - ty_]) / dist
                    fastest, kick[g] = w, rule.rebound * w * out
    return rule.rebound * best, kick


CHUTES: list[Chute] = [
    StraightChute(name="s", width_m=0.1, length_m=0.5),
    TaperedChute(name="t", length_m=1.0),
    BentChute(name="b", length_m=0.5, width_m=0.1, shift_m=0.05, bend_start_m=0.2, bend_end_m=0.3),
    ChannelledChute(name="c", length_m=0.5, width_m=0.1, channels=4, ridge_start_m=0.2),
]


@pytest.mark.parametrize("chute", CHUTES, ids=[c.name for c in CHUTES])
@pytest.mark.parametrize("spins", [False, True])
def test_the_wall_approach_and_kicks_are_those_of_every_pair(chute: Chute, spins: bool) -> None:
    cfg = dataclasses.replace(ExperimentConfig(), chutes=(chute,))
    rule = stepmod.step_rule(cfg, chute)
    assert rule is not None
    rule = dataclasses.replace(rule, spins=spins)
    rng = np.random.default_rng(7)
    left, right = chute.walls()
    met = 0
    for _ in range(40):
        n = int(rng.integers(1, 60))
        y = rng.uniform(0.0, chute.length_m, n)
        xl = np.interp(y, left[:, 1], left[:, 0])
        xr = np.interp(y, right[:, 1], right[:, 0])
        x = xl + (xr - xl) * rng.beta(0.3, 0.3, n)  # many near the walls
        speed = float(rng.choice([0.05, 0.5, 2.0]))
        state = np.column_stack(
            [x, y, rng.normal(0, speed, n), rng.normal(2, 1, n), np.zeros(n), rng.normal(0, 50, n)]
        )
        horizon = float(rng.choice([1e-4, 4e-3, 2e-2]))
        expected, kick = _every_pair(rule, state, horizon)
        got, got_kick = rule.wall_approach(state, horizon)
        assert got == pytest.approx(expected, rel=1e-12, abs=0)
        np.testing.assert_allclose(got_kick, kick, rtol=1e-12, atol=1e-15)
        met += expected > 0
    assert met >= 10  # the cases meet walls, so the comparison is not of zeros


def test_two_reads_are_matched_as_intersect1d_matches_them() -> None:
    rng = np.random.default_rng(3)
    for _ in range(500):
        ids = (rng.permutation(200)[: rng.integers(0, 80)] * 16 + 4096).astype(np.uintp)
        prev = (rng.permutation(200)[: rng.integers(0, 80)] * 16 + 4096).astype(np.uintp)
        ids, prev = np.sort(ids), np.sort(prev)  # as the energy check keeps them
        _, ia0, ib0 = np.intersect1d(ids, prev, assume_unique=True, return_indices=True)
        ia, ib = energy.common_ids(ids, prev)
        assert sorted(zip(ia.tolist(), ib.tolist(), strict=True)) == sorted(
            zip(ia0.tolist(), ib0.tolist(), strict=True)
        )
        assert np.array_equal(ids[ia], prev[ib])


def test_the_exact_sum_is_the_correctly_rounded_one() -> None:
    x = np.array([1e16, 1.0, -1e16, 1e-3] * 50)
    assert energy.exact_sum(x) == math.fsum(x.tolist()) == pytest.approx(50.05, rel=1e-15)
    assert energy.exact_sum(x[::-1]) == energy.exact_sum(x)


def test_the_reader_gives_every_dynamic_body_and_not_the_static_one() -> None:
    cfg = ExperimentConfig()
    space = world.make_space(cfg.physics, cfg.mixture, 50)
    world.add_walls(space, cfg.chutes[0], cfg.mixture)
    bodies = []
    for k in range(50):
        body, _ = world.add_grain(
            space,
            cfg.mixture.types[0],
            0.01 + 0.002 * k,
            0.1 + 1e-4 * k,
            0.1 * k,
            1.0 - 0.01 * k,
            1.0,
            0.0,
            0,
        )
        body.angle, body.angular_velocity = 0.1 * k, -0.2 * k
        bodies.append(body)
    space.remove(bodies[17], *bodies[17].shapes)  # a hole in pymunk's list of bodies
    del bodies[17]
    ids, state = world.BodyReader().read(space)
    assert space.static_body.id not in ids.tolist()
    by_id = {int(i): row for i, row in zip(ids, state, strict=True)}
    assert sorted(by_id) == sorted(b.id for b in bodies)
    for b in bodies:
        want = [b.position.x, b.position.y, b.velocity.x, b.velocity.y, b.angle, b.angular_velocity]
        assert by_id[b.id].tolist() == want


def _close_by_every_pair(pos: np.ndarray, r: float) -> set[tuple[int, int]]:
    n = len(pos)
    d = pos[None, :, :] - pos[:, None, :]
    close = d[..., 0] * d[..., 0] + d[..., 1] * d[..., 1] <= r * r
    i, j = np.nonzero(np.triu(close, 1))
    assert n < 2 or np.all(i < j)
    return set(zip(i.tolist(), j.tolist(), strict=True))


@pytest.mark.parametrize("sprawl", [False, True], ids=["grid", "tree"])
def test_the_close_pairs_are_those_of_every_pair(sprawl: bool) -> None:
    """Clumps and lone grains, pairs exactly ``r`` apart along a cell's edge and points on
    cell boundaries; ``sprawl`` spreads a few points far enough apart that the grid would
    be too large and the k-d tree finds them."""
    rng = np.random.default_rng(11)
    r = 5e-3
    total = 0
    for _ in range(60):
        n = int(rng.integers(0, 300))
        pos = np.concatenate(
            [
                rng.normal(0.0, 0.01, (n // 2, 2)),  # a dense clump
                rng.uniform(-0.05, 0.05, (n - n // 2, 2)),
                r * rng.integers(-4, 4, (6, 2)).astype(float),  # on the grid of cells
                [[0.0125, 0.0], [0.0125 + r, 0.0], [0.0, 0.0125], [0.0, 0.0125 + r]],
            ]
        )
        if sprawl:
            pos = np.concatenate([pos, [[1e3, -1e3], [-1e3, 1e3]]])
        rng.shuffle(pos)
        a, b = close_pairs(pos, r)
        got = list(zip(a.tolist(), b.tolist(), strict=True))
        assert len(got) == len(set(got))  # each pair once
        assert set(got) == _close_by_every_pair(pos, r)
        total += len(got)
    assert total > 10_000  # the cases have pairs, so the comparison is not of empties
    assert close_pairs(np.zeros((1, 2)), r)[0].size == 0


def test_the_grid_and_the_tree_find_the_same_pairs(monkeypatch: pytest.MonkeyPatch) -> None:
    rng = np.random.default_rng(5)
    pos = rng.uniform(0.0, 0.3, (2000, 2))
    grid = set(zip(*(x.tolist() for x in close_pairs(pos, 0.01)), strict=True))
    monkeypatch.setattr(pairsmod, "GRID_CELLS_PER_POINT", -10)  # always the tree
    tree = set(zip(*(x.tolist() for x in close_pairs(pos, 0.01)), strict=True))
    assert grid == tree and len(grid) > 1000
