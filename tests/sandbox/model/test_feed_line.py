"""The feed line's part of the adaptive step for a continuous disk feed
(``sandbox.model.ahead.FeedLine``): its bounds against brute force over the inlet's
velocity box, and a feed that keeps the overlap bound with fewer steps than the full
spread of the inlet speeds would take."""

from __future__ import annotations

import dataclasses
import itertools
import math

import numpy as np
import pytest

from sandbox.config import ExperimentConfig, FeedConfig, PhysicsConfig
from sandbox.geometry import StraightChute
from sandbox.model import step as stepmod
from sandbox.model.ahead import SLACK_FRACTION, FeedLine
from sandbox.model.run import simulate_chute

D = 1e-3


def _line(**kw: object) -> FeedLine:
    base: dict[str, object] = dict(xs=np.arange(5) * 2e-3 + 0.01, y=2e-3, u_half=0.1,
                                   v_lo=0.5, v_hi=0.6, reach=0.5 * D, thin=D, rebound=1.5,
                                   wall_w=np.zeros(0), wall_gap=np.zeros(0))  # fmt: skip
    base.update(kw)
    return FeedLine(**base)  # type: ignore[arg-type]


def _continuous(width: float = 0.05, duration: float = 0.12, **physics: object) -> ExperimentConfig:
    return dataclasses.replace(
        ExperimentConfig(),
        name="feed",
        snapshot_times_s=(),
        trajectory_interval_s=0.0,
        physics=dataclasses.replace(PhysicsConfig(), t_max_s=0.3, **physics),  # type: ignore[arg-type]
        feed=dataclasses.replace(
            FeedConfig(),
            kind="continuous",
            rate_grains_s=3000.0,
            duration_s=duration,
            v_mean_m_s=0.5,
        ),
        chutes=(StraightChute(name="s", width_m=width, length_m=0.2),),
    )


def _near_by_brute_force(line: FeedLine, grain: np.ndarray, horizon: float) -> float:
    """The fastest approach of a new grain at any place, with any velocity of a 21 x 21
    grid over the box (corners included), to ``grain``, where the two meet within
    ``horizon``; grains within two reaches of a place occupy it and are left out."""
    best = 0.0
    grid = list(itertools.product(np.linspace(-0.1, 0.1, 21), np.linspace(0.5, 0.6, 21)))
    band = 2 * line.reach + 4 * D
    for xp in line.xs:
        r = grain[:2] - (xp, line.y)
        dist = math.hypot(*r)
        if dist < 2 * line.reach or abs(r[0]) > band or abs(r[1]) > band:
            continue
        nx, ny = r / dist
        gap = dist - 2 * line.reach
        for cu, cv in grid:
            w = (cu - grain[2]) * nx + (cv - grain[3]) * ny
            if w > 0 and gap <= w * horizon + SLACK_FRACTION * D:
                best = max(best, w)
    return best


def test_near_is_the_largest_approach_over_the_velocity_box_by_brute_force() -> None:
    """Grains scattered about the line (some occupying a place, some on either side of
    one, some above it), each alone and all together: ``near`` is the brute force's
    figure, pair by pair in Python."""
    line = _line()
    rng = np.random.default_rng(3)
    n = 60
    state = np.zeros((n, 6))
    state[:, 0] = rng.uniform(0.006, 0.022, n)
    state[:, 1] = line.y + rng.uniform(-2e-3, 6e-3, n)
    state[:, 2] = rng.normal(0.0, 0.1, n)
    state[:, 3] = rng.uniform(0.3, 0.8, n)
    horizon = 4e-3
    each = [_near_by_brute_force(line, state[j], horizon) for j in range(n)]
    assert sum(w > 0 for w in each) >= 8  # the case has meetings
    to_place = np.hypot(state[:, 0, None] - line.xs, (state[:, 1] - line.y)[:, None]).min(axis=1)
    assert (to_place < 2 * line.reach).any()  # and occupants
    for j in range(n):
        assert line.near(state[j : j + 1], horizon) == pytest.approx(each[j], rel=1e-12, abs=1e-15)
    assert line.near(state, horizon) == pytest.approx(max(each), rel=1e-12)
    # a grain within two reaches of a place occupies it: a new grain can only follow
    # it there (``follow``), so ``near`` does not count it
    occupant = np.array([[line.xs[2] + 0.9 * D, line.y, -0.3, 0.5, 0.0, 0.0]])
    lone = dataclasses.replace(line, xs=line.xs[2:3])
    assert lone.near(occupant, horizon) == 0.0
    occupant[0, 0] = line.xs[2] + 1.1 * D  # just outside: a neighbour closing at 0.4 m/s
    assert lone.near(occupant, horizon) == pytest.approx(0.1 + 0.3, rel=1e-12)


def test_follow_bounds_every_grain_entering_behind_a_leader() -> None:
    """A leader enters at a place with a velocity of the box and flies freely (gravity
    down the chute); a follower enters at the same place with any velocity of the box
    once the leader has left it. No approach along their line of centres exceeds
    ``follow``; without gravity the largest comes within 25% of it (the cone is an
    upper bound, not the exact supremum)."""
    line = _line()
    box_u, box_v = np.linspace(-0.1, 0.1, 41), np.linspace(0.5, 0.6, 11)
    for g in (0.0, 8.5):
        best = 0.0
        for ul, vl in itertools.product(box_u, box_v):
            for t in (2e-3, 5e-3, 2e-2):
                r = np.array([ul * t, vl * t + 0.5 * g * t * t])
                if math.hypot(*r) < 2 * line.reach:
                    continue  # the place is not free yet
                n = r / math.hypot(*r)
                rel_u = box_u[:, None] - ul
                rel_v = box_v[None, :] - (vl + g * t)
                best = max(best, float((rel_u * n[0] + rel_v * n[1]).max()))
        assert best <= line.follow * (1 + 1e-12)
        if g == 0.0:
            assert best > 0.75 * line.follow
    # the closed form: the cone of atan(0.1 / 0.5) about down the chute
    cone = math.atan2(0.1, 0.5)
    assert line.follow == pytest.approx(0.1 * math.cos(cone) + 0.2 * math.sin(cone), rel=1e-12)
    # whatever may slow the grains opens the cone to the whole half-plane
    assert _line(slows=True).follow == pytest.approx(math.hypot(0.2, 0.1), rel=1e-12)


def test_the_floor_takes_neighbouring_places_and_walls_within_the_window() -> None:
    touching = _line(xs=np.array([0.01, 0.011]))  # places one diameter apart: gap 0
    assert touching.floor(1e-4) == pytest.approx(touching.full, rel=1e-12)
    apart = _line()  # 2 mm apart: a 1 mm gap closes at 0.22 m/s in 4 ms, not in 1 ms
    assert apart.floor(1e-3) == pytest.approx(apart.follow, rel=1e-12)
    assert apart.floor(5e-3) == pytest.approx(apart.full, rel=1e-12)
    # a place half a diameter from a wall: the new grain meets it at u_half, times 1 + e_w
    cfg = _continuous()
    rule = stepmod.step_rule(cfg, cfg.chutes[0])
    assert rule is not None and rule.line is not None
    edge = dataclasses.replace(rule.line, xs=np.array([0.5 * D + 1e-6]))
    w, gap = rule.wall_meetings(stepmod.corner_states(edge), 1e9)
    edge = dataclasses.replace(edge, wall_w=w, wall_gap=gap)
    a = FeedConfig().u_fluctuation_m_s  # a uniform draw on [-a, a] by default
    assert FeedConfig().u_distribution == "uniform"
    assert edge.floor(1e-3) == pytest.approx(rule.rebound * a, rel=1e-12)


def test_only_a_continuous_disk_feed_has_a_line() -> None:
    batch = ExperimentConfig()
    assert stepmod.step_rule(batch, batch.chutes[0]).line is None  # type: ignore[union-attr]
    cont = _continuous()
    rice = dataclasses.replace(
        cont, grains=dataclasses.replace(cont.grains, shape="rice"),
        feed=dataclasses.replace(cont.feed, spacing_m=5e-3, spawn_y_m=4e-3, rate_grains_s=500.0),
    )  # fmt: skip
    assert stepmod.step_rule(rice, rice.chutes[0]).line is None  # type: ignore[union-attr]
    line = stepmod.step_rule(cont, cont.chutes[0]).line  # type: ignore[union-attr]
    assert line is not None and line.u_half == FeedConfig().u_fluctuation_m_s
    normal = dataclasses.replace(cont, feed=dataclasses.replace(cont.feed, u_distribution="normal"))
    line = stepmod.step_rule(normal, normal.chutes[0]).line  # type: ignore[union-attr]
    assert line is not None and line.u_half == pytest.approx(3 * FeedConfig().u_fluctuation_m_s)


def test_a_continuous_feed_keeps_the_overlap_bound_with_fewer_steps(monkeypatch) -> None:
    """The same feed with the line's bound and with the inlet speeds' full spread (the
    rule before): both keep every contact's overlap within f d; the line takes fewer
    steps. The same seed gives the same records."""
    cfg = _continuous(width=0.1)
    a = simulate_chute(cfg, cfg.chutes[0], np.random.default_rng(2))
    again = simulate_chute(cfg, cfg.chutes[0], np.random.default_rng(2))
    for name in a.exits:
        np.testing.assert_array_equal(a.exits[name], again.exits[name])
    rule = stepmod.step_rule

    def without_line(config: ExperimentConfig, chute: object) -> object:
        return dataclasses.replace(rule(config, chute), line=None)  # type: ignore[arg-type]

    monkeypatch.setattr(stepmod, "step_rule", without_line)
    b = simulate_chute(cfg, cfg.chutes[0], np.random.default_rng(2))
    f = cfg.physics.overlap_fraction
    assert a.exited > 100 and b.exited > 100
    assert a.invariants["max_overlap_fraction"] <= f * (1 + 1e-6)
    assert b.invariants["max_overlap_fraction"] <= f * (1 + 1e-6)
    assert a.steps < 0.97 * b.steps  # measured 4458 against 4760 (0.94)
