"""The adaptive step (``sandbox.model.step``): its bounds against closed forms, the
ramp, the events, and the same records for the same seed."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from sandbox.config import ExperimentConfig, FeedConfig, PhysicsConfig
from sandbox.geometry import BentChute, StraightChute
from sandbox.model import schedule as schedmod
from sandbox.model import step as stepmod
from sandbox.model.run import simulate_chute
from sandbox.model.state import LoopState, dump_state, load_state
from tests.sandbox.helpers import small_config

D = 1e-3  # the default disk


def _rule(chute=None, **kw: object) -> stepmod.StepRule:
    cfg = dataclasses.replace(
        ExperimentConfig(), chutes=(chute or StraightChute(name="s", width_m=0.1, length_m=1.0),)
    )
    cfg = dataclasses.replace(cfg, physics=dataclasses.replace(cfg.physics, **kw))  # type: ignore[arg-type]
    rule = stepmod.step_rule(cfg, cfg.chutes[0])
    assert rule is not None
    return rule


def _state(*rows: tuple[float, float, float, float]) -> np.ndarray:
    s = np.zeros((len(rows), 6))
    s[:, :4] = rows
    return s


def test_a_fixed_step_has_no_rule_and_the_default_adapts() -> None:
    assert PhysicsConfig().adaptive and PhysicsConfig().dt_s == 0
    cfg = ExperimentConfig()
    fixed = dataclasses.replace(cfg, physics=PhysicsConfig(dt_s=2e-5))
    assert stepmod.step_rule(fixed, fixed.chutes[0]) is None
    assert isinstance(schedmod.schedule(fixed, fixed.chutes[0]), schedmod.FixedSchedule)
    assert isinstance(schedmod.schedule(cfg, cfg.chutes[0]), schedmod.AdaptiveSchedule)


def test_two_disks_meeting_head_on_set_the_overlap_bound() -> None:
    """Two disks 1 mm apart (gap 0) closing at w = 0.5 m/s, far from the walls and slow
    enough that the tunnelling bound is loose: the target is f d / w exactly."""
    rule = _rule(overlap_fraction=0.01)
    w = 0.5
    state = _state((0.05, 0.5, 0.5 * w, 0.0), (0.05 + 1.2 * D, 0.5, -0.5 * w, 0.0))
    c = rule.choose(state, dt=2e-5)
    assert c.bound == "overlap"
    assert c.approach == pytest.approx(w, rel=1e-12)
    assert c.target == pytest.approx(0.01 * D / w, rel=1e-12)


def test_disks_moving_apart_or_far_apart_do_not_bound_the_step() -> None:
    rule = _rule()
    apart = _state((0.05, 0.5, -0.25, 0.0), (0.05 + 1.2 * D, 0.5, 0.25, 0.0))
    assert rule.choose(apart, dt=2e-5).approach == 0.0
    # closing at 0.5 m/s but 5 cm apart: they do not meet within the horizon
    far = _state((0.02, 0.5, 0.25, 0.0), (0.07, 0.5, -0.25, 0.0))
    assert rule.choose(far, dt=2e-5).approach == 0.0


def test_the_tunnelling_bound_follows_the_fastest_grain() -> None:
    rule = _rule()
    v = 4.5
    c = rule.choose(_state((0.05, 0.5, 0.0, v)), dt=2e-5)
    assert c.bound == "tunnel"
    assert c.target == pytest.approx(stepmod.TUNNEL_FRACTION * D / v, rel=1e-12)
    # and the reads keep no grain moving more than half a diameter between them, over
    # the steps to be taken: from 20 us up by 2% a step towards the target
    steps = [2e-5 * 1.02 ** (k + 1) for k in range(64)]
    reach = np.cumsum(steps) * v
    assert reach[c.read_every - 1] <= 0.5 * D < reach[c.read_every]


def test_reads_count_the_steps_to_be_taken_at_the_tunnelling_bound() -> None:
    """A grain at 4.5 m/s that was at 4.5 / 1.001 m/s at the last read, with the step at
    that read's tunnelling bound d / (4 v_before): the next steps fall to d / (4 v) at
    once (within 5%), and two of them move it exactly half a diameter, so the read
    comes after two steps; steps of the present size would have counted
    2 v_before / v = 1.998 and read at every step."""
    rule = _rule()
    v = 4.5
    dt = stepmod.TUNNEL_FRACTION * D / (v / 1.001)
    c = rule.choose(_state((0.05, 0.5, 0.0, v)), dt=dt)
    assert c.target == pytest.approx(stepmod.TUNNEL_FRACTION * D / v, rel=1e-12)
    assert c.read_every == 2
    assert int(stepmod.READ_FRACTION * D / (v * dt)) == 1
    # and a slow grain is read at most every MAX_READ_STEPS steps
    assert rule.choose(_state((0.05, 0.5, 0.0, 1e-3)), dt=dt).read_every == stepmod.MAX_READ_STEPS


def test_a_grain_sliding_towards_a_bend_sees_the_next_wall_piece() -> None:
    """A grain sliding down along the straight part of a bent chute's right wall, just
    above the bend: its distance to the corner shows no approach, the sloped piece
    ahead does. Its normal speed to that piece is v |sin| of the bend angle, and a
    grain that strikes a wall at w may meet its neighbours at (1 + e) w."""
    chute = BentChute(
        name="b", length_m=1.0, width_m=0.3, shift_m=0.15, bend_start_m=0.35, bend_end_m=0.55
    )
    rule = _rule(chute, restitution_grain_wall=0.4)
    v = 2.0
    right = chute.walls()[1]
    x = float(right[1, 0]) - 0.5 * D  # touching the straight part
    state = _state((x, float(right[1, 1]) - 2e-3, 0.0, v))
    slope = right[2] - right[1]
    normal_speed = v * abs(slope[0]) / math.hypot(*slope)
    c = rule.choose(state, dt=1e-5)
    assert c.approach == pytest.approx(1.4 * normal_speed, rel=1e-12)
    assert c.target == pytest.approx(0.01 * D / (1.4 * normal_speed), rel=1e-12)


def test_a_grain_kicked_by_a_wall_is_met_by_its_follower_at_the_closing_speed_after() -> None:
    """Disk A 0.1 mm from the left wall heads into it at w_a; disk B, 1.5 d further in,
    follows at w_b < w_a, so the pair is parting now. A rebounds at e w_a and B then
    closes on it at w_b + e w_a (hard-disk rebound): the pair's approach is that, and
    A's kick (1 + e) w_a along the wall's normal. A disk beside A along the wall gains
    nothing from A's kick, and a disk meeting no wall has none."""
    rule = _rule(restitution_grain_wall=0.4)
    w_a, w_b, e = 1.0, 0.3, 0.4
    x_a, y = 0.5 * D + 1e-4, 0.5
    horizon = rule.horizon(rule.dt_max, 1e-3)
    state = _state((x_a, y, -w_a, 0.0), (x_a + 1.5 * D, y, -w_b, 0.0), (0.05, y, 0.0, 0.0))
    wall, kick = rule.wall_approach(state, horizon)
    assert wall == pytest.approx((1 + e) * w_a, rel=1e-12)
    np.testing.assert_allclose(kick[0], [(1 + e) * w_a, 0.0], rtol=1e-12)
    np.testing.assert_allclose(kick[1], [(1 + e) * w_b, 0.0], rtol=1e-12)
    assert (kick[2] == 0.0).all()
    assert rule.pair_approach(state, horizon, kick) == pytest.approx(w_b + e * w_a, rel=1e-12)
    assert rule.pair_approach(state, horizon, np.zeros_like(kick)) == 0.0  # parting now
    # B beside A along the wall, closing on it at 0.2 m/s down the chute
    beside = _state((x_a, y, -w_a, 0.0), (x_a, y - 1.5 * D, 0.0, 0.2))
    _, kick = rule.wall_approach(beside, horizon)
    assert rule.pair_approach(beside, horizon, kick) == pytest.approx(0.2, rel=1e-12)


def test_new_grains_of_the_feed_bound_the_step_near_a_release() -> None:
    rule = _rule()
    slow = _state((0.05, 0.5, 0.0, 0.05))
    assert rule.choose(slow, dt=2e-5).approach == 0.0
    near = rule.choose(slow, dt=2e-5, release_in=0.0)
    # the full spread of the default inlet speeds: 2 x 0.1 across, 0.1 down
    assert near.approach == pytest.approx(math.hypot(0.2, 0.1), rel=1e-12)


def test_the_step_falls_by_at_most_five_and_rises_by_at_most_two_percent_a_step() -> None:
    cfg = ExperimentConfig()
    sched = schedmod.schedule(cfg, cfg.chutes[0])
    st = LoopState(space=None, rng=np.random.default_rng(0))
    st.dt, st.target = 5e-5, 5e-6
    steps = []
    for k in range(300):
        if k == 100:
            st.target = 1e-4
        h = sched.step(st)
        sched.advance(st, h)
        steps.append(h)
    ratios = np.array(steps[1:]) / np.array(steps[:-1])
    assert ratios.min() == pytest.approx(1 / stepmod.RAMP_DOWN, rel=1e-12)
    assert ratios.max() == pytest.approx(stepmod.RAMP, rel=1e-12)
    assert steps[99] == 5e-6  # reached, then held
    # the fall took log(10) / log(1.05) = 47.2 steps: 48 steps
    assert int(np.argmax(np.array(steps) == 5e-6)) == 47
    assert steps[-1] == 1e-4 and st.t == pytest.approx(sum(steps), rel=1e-12)


def _adaptive_small() -> ExperimentConfig:
    cfg = small_config()
    return dataclasses.replace(cfg, snapshot_times_s=(0.05, 0.2), trajectory_interval_s=0.01)


def test_the_same_seed_gives_the_same_records_bit_for_bit() -> None:
    cfg = _adaptive_small()
    a = simulate_chute(cfg, cfg.chutes[0], np.random.default_rng(5))
    b = simulate_chute(cfg, cfg.chutes[0], np.random.default_rng(5))
    assert a.steps == b.steps and a.t_end_s == b.t_end_s
    for name in a.exits:
        np.testing.assert_array_equal(a.exits[name], b.exits[name])
    for name in a.trajectories:
        np.testing.assert_array_equal(a.trajectories[name], b.trajectories[name])
    assert a.invariants == {**b.invariants}


def test_events_happen_at_the_first_step_that_reaches_them() -> None:
    cfg = _adaptive_small()
    r = simulate_chute(cfg, cfg.chutes[0], np.random.default_rng(5))
    assert set(r.snapshots) == {0.05, 0.2}
    t = np.unique(r.trajectories["t"])
    k = np.floor(t / 0.01 + 1e-9)
    # one frame per interval, each within one (largest) step after the interval's start
    assert len(np.unique(k)) == len(k)
    assert np.all(t - k * 0.01 < cfg.physics.dt_max_s + 1e-15)
    assert r.invariants["dt_mean_s"] > 2e-5  # it did take larger steps than the old fixed one


def test_free_flight_gains_no_energy_beyond_the_integrators_own() -> None:
    """One grain down a frictionless chute: Chipmunk's (g h)^2 / 2 per step is taken out,
    so the energy invariant reads round-off, whatever the steps were."""
    cfg = dataclasses.replace(
        small_config(),
        feed=dataclasses.replace(FeedConfig(), batches=1, spacing_m=0.1, u_fluctuation_m_s=0.0),
        chutes=(StraightChute(name="one", width_m=0.1, length_m=0.5),),
    )
    r = simulate_chute(cfg, cfg.chutes[0], np.random.default_rng(0))
    assert r.exited == 1
    assert r.invariants["energy_gain_max_j_per_kg"] < 1e-12


def test_a_checkpoint_carries_the_step_and_resumes_it() -> None:
    cfg = _adaptive_small()
    blobs: list[bytes] = []
    simulate_chute(
        cfg,
        cfg.chutes[0],
        np.random.default_rng(5),
        checkpoint=blobs.append,
        checkpoint_every_s=0.0,
    )
    assert len(blobs) > 2
    mid = blobs[len(blobs) // 2]
    st = load_state(mid, cfg, cfg.chutes[0])
    assert st.t > 0 and st.dt > 0 and st.target > 0 and st.bound_steps
    again = load_state(dump_state(st), cfg, cfg.chutes[0])
    assert (again.t, again.dt, again.target, again.next_read) == (
        st.t,
        st.dt,
        st.target,
        st.next_read,
    )
    r = simulate_chute(cfg, cfg.chutes[0], np.random.default_rng(99), resume=mid)
    assert r.entered == r.exited + r.remaining + r.escaped and r.exited > 0
    assert r.invariants["resumed"] == 1


@pytest.mark.parametrize("f", [0.005, 0.01])
def test_head_on_impacts_overlap_at_most_f_d(f: float) -> None:
    """App. B's cosine feed: neighbours 2 mm apart move at +-A across and meet head on
    at 2A = 1 m/s. A contact found once the disks overlap is ``w dt`` deep, so a fixed
    20 us step overlaps 0.02 d; the adaptive step keeps it to f d."""
    base = dataclasses.replace(
        ExperimentConfig(),
        snapshot_times_s=(),
        feed=dataclasses.replace(
            FeedConfig(),
            batches=1,
            spacing_m=2e-3,
            u_distribution="cosine",
            u_fluctuation_m_s=0.5,
            u_wavelength_m=4e-3,
            v_fluctuation_m_s=0.0,
        ),
        chutes=(StraightChute(name="s", width_m=0.021, length_m=0.1),),
    )

    def overlap(physics: PhysicsConfig) -> float:
        cfg = dataclasses.replace(base, physics=physics)
        r = simulate_chute(cfg, cfg.chutes[0], np.random.default_rng(0))
        assert r.invariants["max_approach_grain_grain_m_s"] == pytest.approx(1.0, rel=0.05)
        return r.invariants["max_overlap_fraction"]

    assert overlap(PhysicsConfig(dt_s=2e-5)) == pytest.approx(0.02, rel=0.1)
    assert overlap(PhysicsConfig(overlap_fraction=f)) <= f * (1 + 1e-6)
