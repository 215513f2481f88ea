"""When things happen in a run's loop: the step to take, and when grains are released,
snapshots and trajectories recorded and the bodies read. :class:`FixedSchedule` for a
fixed ``physics.dt_s``, :class:`AdaptiveSchedule` for the step chosen by
:class:`~sandbox.model.step.StepRule` as the run goes."""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from ..config import ExperimentConfig
from ..config.feedline import max_speed_m_s, resolved_duration_s
from ..geometry import Chute
from .state import LoopState
from .step import APPROACH_EVERY, READ_FRACTION, StepRule, ramp, step_rule


class FixedSchedule:
    """A fixed step ``dt``: events on whole step numbers, as a configuration's times
    rounded to the step (the loop of a fixed step before the step could adapt)."""

    def __init__(self, config: ExperimentConfig, chute: Chute, dt: float) -> None:
        fd, ph = config.feed, config.physics
        self.dt = dt
        self.feed_steps = (
            int(round(resolved_duration_s(fd, ph) / dt)) if fd.kind == "continuous" else 0
        )
        self.check_every = max(
            1, int(READ_FRACTION * config.mixture.thin_m / (max_speed_m_s(fd, ph, chute) * dt))
        )
        self.release_steps = [int(round(k * fd.delay_s / dt)) for k in range(fd.batches)]
        self.snap_steps = {int(round(ts / dt)): ts for ts in config.snapshot_times_s}
        ti = config.trajectory_interval_s
        self.traj_every = int(round(ti / dt)) if ti else 0
        self.max_steps = int(math.ceil(ph.t_max_s / dt))

    def step(self, st: LoopState) -> float:
        return self.dt

    def advance(self, st: LoopState, h: float) -> None:
        st.step += 1
        st.t = st.step * self.dt

    def release_due(self, st: LoopState, batch: int) -> bool:
        return st.step >= self.release_steps[batch]

    def feeding(self, st: LoopState) -> bool:
        return st.step < self.feed_steps

    def snapshot_due(self, st: LoopState) -> float | None:
        return self.snap_steps.get(st.step)

    def trajectory_due(self, st: LoopState) -> bool:
        return self.traj_every > 0 and st.step % self.traj_every == 0

    def read_due(self, st: LoopState) -> bool:
        return st.step % self.check_every == 0

    def chose(self, st: LoopState, state: NDArray[np.float64], released: bool) -> None:
        """A fixed step has nothing to choose."""

    def out_of_time(self, st: LoopState) -> bool:
        return st.step >= self.max_steps


class AdaptiveSchedule:
    """The adaptive step of :class:`StepRule`: each step moves towards the target by at
    most :data:`RAMP` up and :data:`RAMP_DOWN` down; an event (a release, a snapshot, a
    trajectory frame, the feed's end) happens at the first step that reaches its time,
    as with a fixed step; reads every ``Choice.read_every`` steps, each setting the
    target."""

    def __init__(self, config: ExperimentConfig, chute: Chute, rule: StepRule) -> None:
        fd, ph = config.feed, config.physics
        self.rule = rule
        self.continuous = fd.kind == "continuous"
        self.feed_end = resolved_duration_s(fd, ph) if self.continuous else 0.0
        self.release_times = [k * fd.delay_s for k in range(fd.batches)]
        self.snap_times = sorted(float(ts) for ts in config.snapshot_times_s)
        self.traj_interval = config.trajectory_interval_s
        self.t_max = ph.t_max_s

    def step(self, st: LoopState) -> float:
        """The step to take now: the last one moved towards the target."""
        if st.dt == 0:  # the first step: the target itself
            return st.target
        return ramp(st.dt, st.target)

    def advance(self, st: LoopState, h: float) -> None:
        st.step += 1
        st.t += h
        label = st.bound if h == st.target else "ramp"
        st.bound_steps[label] = st.bound_steps.get(label, 0) + 1
        st.dt = h
        st.dt_smallest = min(st.dt_smallest, h) if st.dt_smallest > 0 else h

    def release_due(self, st: LoopState, batch: int) -> bool:
        return st.t >= self.release_times[batch]

    def feeding(self, st: LoopState) -> bool:
        return st.t < self.feed_end

    def snapshot_due(self, st: LoopState) -> float | None:
        if st.snaps_taken < len(self.snap_times) and st.t >= self.snap_times[st.snaps_taken]:
            st.snaps_taken += 1
            return self.snap_times[st.snaps_taken - 1]
        return None

    def trajectory_due(self, st: LoopState) -> bool:
        if self.traj_interval > 0 and st.t >= (st.traj_k + 1) * self.traj_interval:
            st.traj_k = int(st.t / self.traj_interval)
            return True
        return False

    def read_due(self, st: LoopState) -> bool:
        return st.step >= st.next_read

    def _release_in(self, st: LoopState) -> float:
        """How far (s) the nearest release is, ahead or behind (0: feeding now)."""
        if self.continuous:
            return 0.0 if self.feeding(st) else math.inf
        return min((abs(t - st.t) for t in self.release_times), default=math.inf)

    def chose(self, st: LoopState, state: NDArray[np.float64], released: bool) -> None:
        """Set the target from a read ``state`` (also right after a release)."""
        fresh = released or st.choices % APPROACH_EVERY == 0
        dt = st.dt if st.dt > 0 else self.rule.dt_max
        c = self.rule.choose(state, dt, None if fresh else st.approach, self._release_in(st))
        st.choices += 1
        st.target, st.bound, st.approach = c.target, c.bound, c.approach
        st.next_read = st.step + c.read_every

    def out_of_time(self, st: LoopState) -> bool:
        return st.t >= self.t_max


Schedule = FixedSchedule | AdaptiveSchedule


def schedule(config: ExperimentConfig, chute: Chute) -> Schedule:
    """The step schedule of ``config`` on ``chute``: fixed or adaptive."""
    rule = step_rule(config, chute)
    if rule is None:
        return FixedSchedule(config, chute, config.physics.dt_s)
    return AdaptiveSchedule(config, chute, rule)
