"""Simulate the feed down one chute and record every grain that leaves.

The loop order of :func:`simulate_chute`, per time step ``dt``:

1. release the grains that are due: a batch line at ``k * delay`` (thesis ch. 3), or
   a continuous feed's Poisson arrivals;
2. ``space.step(h)``, then the base friction and air drag; ``t += h``: ``h`` the
   fixed ``physics.dt_s``, or the adaptive step of :mod:`sandbox.model.step`;
3. every ``check_every`` steps (chosen so that no grain moves more than half a
   diameter in between), at each snapshot time and each trajectory time: read all
   bodies at once (``pymunk.batch``), then
   - every 4th read, check that the grains' mechanical energy has not risen,
   - record grains whose centre is past the exit line, with the crossing
     interpolated back along the free flight since (exact for ballistic motion),
   - count grains whose centre is outside a wall, or that crossed a ridge, as
     *escaped* (with positions),
   - remove both from the space,
   - store the snapshot or the trajectory frame of the grains still on the chute;
4. stop when every grain has entered and left, or at ``physics.t_max_s``.

The loop's whole state is one object, :class:`~sandbox.model.state.LoopState`; a
checkpoint of it is data (arrays and a JSON text), from which the space is rebuilt.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..config import ExperimentConfig, Mixture
from ..config.feedline import line_x, resolved_duration_s, resolved_rate_grains_s, transit_s
from ..geometry import Chute
from . import world
from .energy import check_energy
from .feed import batch_velocities, mixture_draws
from .records import (
    EXIT_COLUMNS,
    TRAJECTORY_COLUMNS,
    ChuteResult,
    Progress,
    crossing,
    free_flight_back,
)
from .schedule import AdaptiveSchedule, Schedule, schedule
from .state import LoopState, dump_state, load_state
from .stop import STOP

ENERGY_EVERY = 4
"""The energy invariant compares every 4th read with the one 4 reads before (the sort
that matches the grains of two reads costs as much as the rest of a read)."""

REPORT_EVERY_STEPS = 512
"""Steps between two looks at the wall clock for progress reports and checkpoints."""


@dataclass(frozen=True)
class _Plan:
    """What the loop needs that is fixed for the whole run: the step schedule, the feed
    line and the walls."""

    steps: Schedule
    xs_line: NDArray[np.float64]
    continuous: bool
    rate: float  # continuous feed: grains per second
    planned: int  # grains the feed will release
    at_once: int  # about the most grains on the chute at once (sizes the spatial hash)
    spins: bool  # grains turn in contacts: rotation holds energy too
    wall_left: NDArray[np.float64]
    wall_right: NDArray[np.float64]
    ridges: tuple[NDArray[np.float64], ...]


def _plan(config: ExperimentConfig, chute: Chute) -> _Plan:
    ph, gr, fd = config.physics, config.mixture, config.feed
    xs_line = line_x(chute, fd, config.chute_line_count(chute))
    continuous = fd.kind == "continuous"
    rate = resolved_rate_grains_s(fd, gr) * config.chute_share(chute) if continuous else 0.0
    if continuous:
        planned = int(round(rate * resolved_duration_s(fd, ph)))
    else:
        planned = fd.batches * xs_line.size
    wall_left, wall_right = chute.walls()
    return _Plan(
        steps=schedule(config, chute),
        xs_line=xs_line,
        continuous=continuous,
        rate=rate,
        planned=planned,
        at_once=int(min(planned, rate * transit_s(config.feed, config.physics, chute)))
        if continuous
        else planned,
        # rice turns in any contact; disks only under contact friction
        spins=gr.rice or ph.friction_grain_grain > 0 or ph.friction_grain_wall > 0,
        wall_left=wall_left,
        wall_right=wall_right,
        ridges=chute.ridges(),
    )


def planned_grains(config: ExperimentConfig, chute: Chute) -> int:
    """How many grains the feed releases on ``chute`` (a continuous feed: its rate times
    its duration, rounded), known before the run."""
    return _plan(config, chute).planned


class _Clock:
    """Progress reports and checkpoints by wall time, looked at every
    :data:`REPORT_EVERY_STEPS` steps."""

    def __init__(
        self,
        progress: Callable[[Progress], None] | None,
        progress_every_s: float,
        checkpoint: Callable[[bytes], None] | None,
        checkpoint_every_s: float,
    ) -> None:
        self.progress, self.progress_every_s = progress, progress_every_s
        self.checkpoint, self.checkpoint_every_s = checkpoint, checkpoint_every_s
        self.start = self.last_report = self.last_checkpoint = time.perf_counter()

    def tick(self, st: LoopState, report: Progress) -> None:
        if self.progress is None and self.checkpoint is None:
            return
        now = time.perf_counter()
        if self.progress is not None and now - self.last_report >= self.progress_every_s:
            self.last_report = now
            self.progress(report)
        if self.checkpoint is not None and now - self.last_checkpoint >= self.checkpoint_every_s:
            st.wall_s += now - self.start
            self.start = self.last_checkpoint = now
            self.checkpoint(dump_state(st))

    def wall_s(self, st: LoopState) -> float:
        """Wall time of the whole run, parts before a checkpoint or a resume included."""
        return st.wall_s + time.perf_counter() - self.start


def simulate_chute(
    config: ExperimentConfig,
    chute: Chute,
    rng: np.random.Generator,
    progress: Callable[[Progress], None] | None = None,
    progress_every_s: float = 1.0,
    *,
    checkpoint: Callable[[bytes], None] | None = None,
    checkpoint_every_s: float = 60.0,
    resume: bytes | None = None,
) -> ChuteResult:
    """Run the configured feed down ``chute``; see the module docstring for the loop.

    With ``checkpoint``, the loop state is handed to it (as bytes, see
    :func:`dump_state`) every ``checkpoint_every_s`` of wall time; ``resume``
    continues from such bytes instead of starting afresh (``rng`` is then
    unused: the checkpoint carries its own). Taking a checkpoint does not change
    the run; a resumed run continues from the checkpoint's records in a rebuilt space
    (no contact caches, the bodies added in a new order), so after the checkpoint it
    is statistically, not bit for bit, the unbroken run.
    """
    config = config.for_chute(chute)  # the physics at the chute's own incline
    clock = _Clock(progress, progress_every_s, checkpoint, checkpoint_every_s)
    plan = _plan(config, chute)
    if resume is not None:
        st = load_state(resume, config, chute)
    else:
        space = world.make_space(config.physics, config.mixture, n_grains_hint=plan.at_once)
        world.add_walls(space, chute, config.mixture)
        st = LoopState(space=space, rng=rng)
    reader = world.BodyReader()
    drag = world.resistance(config.physics)
    steps, g = plan.steps, config.physics.g_along_m_s2
    if isinstance(steps, AdaptiveSchedule) and st.step == 0:
        steps.chose(st, reader.read(st.space)[1], released=False)
    while not steps.out_of_time(st):
        if STOP.exc is not None:
            raise STOP.exc
        released = _release(st, config, plan)
        if released and isinstance(steps, AdaptiveSchedule):
            steps.chose(st, reader.read(st.space)[1], released=True)
        h = steps.step(st)
        world.set_step(st.space, h)
        st.space.step(h)
        if drag is not None:
            drag.apply(st.space, h)
        steps.advance(st, h)
        st.drift += 0.5 * (g * h) ** 2
        snap = steps.snapshot_due(st)
        record = steps.trajectory_due(st)
        if steps.read_due(st) or snap is not None or record:
            state = _read(st, reader, config, chute, plan, snap, record)
            steps.chose(st, state, released=False)
        if not st.on_chute and (
            not steps.feeding(st) if plan.continuous else st.next_batch == config.feed.batches
        ):
            break
        if st.step % REPORT_EVERY_STEPS == 0:
            clock.tick(st, _progress(st, chute, plan))
    if progress is not None:
        progress(_progress(st, chute, plan))
    return _result(st, config, chute, plan, clock.wall_s(st))


def _progress(st: LoopState, chute: Chute, plan: _Plan) -> Progress:
    return Progress(chute.name, st.t, st.entered, st.exited, plan.planned)


def _release(st: LoopState, config: ExperimentConfig, plan: _Plan) -> bool:
    """Step 1 of the loop: the grains due now enter the feed line; True when a batch
    line entered."""
    fd, steps = config.feed, plan.steps
    if plan.continuous:
        if steps.feeding(st):
            _feed_continuously(st, config, plan.xs_line, plan.rate * steps.step(st))
    elif st.next_batch < fd.batches and steps.release_due(st, st.next_batch):
        _release_batch(st, config, plan.xs_line)
        return True
    return False


def add_grain(
    st: LoopState,
    mix: Mixture,
    x: float,
    y: float,
    u: float,
    v: float,
    scale: float,
    angle: float,
    type_index: int,
    batch: int,
) -> None:
    """One new grain on the chute, numbered in the order grains enter."""
    body, shape = world.add_grain(
        st.space, mix.types[type_index], x, y, u, v, scale, angle, type_index
    )
    st.on_chute[body.id] = (st.entered, batch, body, shape, scale)
    st.entries.append((body.id, u, v, y, st.drift))  # it enters without spin
    st.entered += 1


def _release_batch(st: LoopState, config: ExperimentConfig, xs_line: NDArray[np.float64]) -> None:
    """A whole batch line (thesis ch. 3): speeds first, then types, sizes and angles."""
    fd, gr = config.feed, config.mixture
    u, v = batch_velocities(st.rng, xs_line.size, fd, xs_line - xs_line[0])
    types, scale, angle = mixture_draws(st.rng, xs_line.size, gr)
    for x0, u0, v0, s0, a0, k0 in zip(xs_line, u, v, scale, angle, types, strict=True):
        add_grain(
            st, gr, float(x0), fd.spawn_y_m, float(u0), float(v0), s0, a0, int(k0), st.next_batch
        )
    st.next_batch += 1


def _feed_continuously(
    st: LoopState, config: ExperimentConfig, xs_line: NDArray[np.float64], per_step: float
) -> None:
    """One step of a continuous feed: grains arrive as a Poisson stream (the count this
    step is Poisson with mean ``rate * dt``) at random places of the feed line, each
    taking a place no grain overlaps; a grain that finds none waits for the next step."""
    fd, gr = config.feed, config.mixture
    st.feed_due += st.rng.poisson(per_step)
    while st.feed_due >= 1:
        for k in st.rng.permutation(xs_line.size):
            x = float(xs_line[k])
            if world.place_is_free(st.space, x, fd.spawn_y_m, gr.reach_m):
                u, v = batch_velocities(st.rng, 1, fd, xs_line[k : k + 1] - xs_line[0])
                types, scale, angle = mixture_draws(st.rng, 1, gr)
                u0, v0, type0 = float(u[0]), float(v[0]), int(types[0])
                add_grain(st, gr, x, fd.spawn_y_m, u0, v0, scale[0], angle[0], type0, 0)
                break
        else:
            return  # the line is full: the rest wait
        st.feed_due -= 1


def _read(
    st: LoopState,
    reader: world.BodyReader,
    config: ExperimentConfig,
    chute: Chute,
    plan: _Plan,
    snap: float | None,
    record: bool,
) -> NDArray[np.float64]:
    """Step 3 of the loop: read every body, check the energy, take out the grains that
    left through the exit or escaped, and store the frames due now (``snap``: the
    snapshot time, if one is due). Returns the state of the grains still on the chute."""
    ids, state = reader.read(st.space)
    st.reads += 1
    past, out = _classify(st, ids, state, chute, plan)
    gone = np.flatnonzero(past | out)
    if st.reads % ENERGY_EVERY == 0:
        g = config.physics.g_along_m_s2
        check_energy(st, ids, state, config.mixture, g, plan.spins, gone)
    t = st.t
    at, escaped = np.flatnonzero(past), np.flatnonzero(out)
    if at.size:
        _record_exits(st, ids[at], state[at], chute, config.physics.g_along_m_s2, t)
    for bid, row in zip(ids[escaped], state[escaped], strict=True):
        st.lanes.pop(int(bid), None)
        _, _, body, shape, _ = st.on_chute.pop(int(bid))
        st.escapes.append((float(row[0]), float(row[1])))
        world.remove(st.space, body, shape)
    if gone.size:  # np.delete: a row mask costs four times as much
        ids, state = np.delete(ids, gone), np.delete(state, gone, axis=0)  # still on the chute
    if snap is not None:
        # read at the first step at or past its time: carried back to it
        back = free_flight_back(state, t - snap, config.physics.g_along_m_s2)
        st.snapshots[snap] = _snapshot(st, ids, back)
    if record:
        _record_trajectories(st, ids, state, config.trajectory_every_grain, t)
    return state


def _snapshot(st: LoopState, ids: NDArray[Any], state: NDArray[np.float64]) -> Any:
    """The grains' ``SNAPSHOT_COLUMNS``: position, angle, type index and size."""
    grains = [st.on_chute[int(b)] for b in ids]
    kinds = np.array([[world.type_index_of(g[3]), g[4]] for g in grains], dtype=np.float64)
    return np.column_stack([state[:, [0, 1, 4]], kinds.reshape(-1, 2)])


def _classify(
    st: LoopState, ids: NDArray[Any], state: NDArray[np.float64], chute: Chute, plan: _Plan
) -> tuple[NDArray[np.bool_], NDArray[np.bool_]]:
    """OnChute past the exit line, and grains that escaped: outside a wall, above the
    chute's top, or through a ridge."""
    y = state[:, 1]
    past = y >= chute.exit_y
    inside_y = np.clip(y, 0.0, chute.exit_y)
    out = (~past) & (
        (state[:, 0] < np.interp(inside_y, plan.wall_left[:, 1], plan.wall_left[:, 0]))
        | (state[:, 0] > np.interp(inside_y, plan.wall_right[:, 1], plan.wall_right[:, 0]))
        | (y < -0.05 * chute.length_m)
    )
    if plan.ridges:
        out |= (~past) & crossed_ridge(st.lanes, ids, state, plan.ridges)
    return past, out


def _record_exits(
    st: LoopState,
    ids: NDArray[Any],
    state: NDArray[np.float64],
    chute: Chute,
    accel: float,
    t: float,
) -> None:
    """Exit records of the grains past the exit line, at the moment each crossed it,
    ``x`` from the left wall at the exit; the grains leave the space."""
    cross = crossing(state, chute.exit_y, accel, t)
    cross[:, 1] -= chute.exit[0]
    for bid, row in zip(ids, cross, strict=True):
        st.lanes.pop(int(bid), None)
        gid, batch, body, shape, _ = st.on_chute.pop(int(bid))
        st.rows.append(np.concatenate([[gid, batch], row, [world.type_index_of(shape)]]))
        world.remove(st.space, body, shape)
        st.exited += 1


def _record_trajectories(
    st: LoopState, ids: NDArray[Any], state: NDArray[np.float64], every_grain: int, t: float
) -> None:
    """One trajectory frame: id, batch, t, x, y, vx, vy, angle of the grains on the
    chute (with ``every_grain > 1``, of the grains whose id it divides)."""
    tags = np.array([st.on_chute[int(b)][:2] for b in ids], dtype=float).reshape(-1, 2)
    s = state
    if every_grain > 1:
        mine = tags[:, 0].astype(np.int64) % every_grain == 0
        tags, s = tags[mine], s[mine]
    st.traj.append(np.column_stack([tags, np.full(len(s), t), s[:, :4], s[:, 4]]))


def crossed_ridge(
    lanes: dict[int, int],
    ids: NDArray[Any],
    state: NDArray[np.float64],
    ridges: tuple[NDArray[np.float64], ...],
) -> NDArray[np.bool_]:
    """OnChute that changed lane while beside the ridges since the last read: through a
    ridge, as a ridge's ends are the only way round it. ``lanes`` keeps each grain's lane
    (body id -> number of ridges to its left) while it is beside them."""
    x, y = state[:, 0], state[:, 1]
    top = min(float(r[0, 1]) for r in ridges)
    beside = y >= top
    lane = np.zeros(len(x), dtype=np.int64)
    for r in ridges:
        lane += (x > np.interp(y, r[:, 1], r[:, 0])) & (y >= r[0, 1])
    crossed = np.zeros(len(x), dtype=bool)
    for i in np.flatnonzero(beside):
        key = int(ids[i])
        before = lanes.get(key)
        if before is not None and before != lane[i]:
            crossed[i] = True
        lanes[key] = int(lane[i])
    for i in np.flatnonzero(~beside):
        lanes.pop(int(ids[i]), None)
    return crossed


def _result(
    st: LoopState, config: ExperimentConfig, chute: Chute, plan: _Plan, wall_s: float
) -> ChuteResult:
    """The run's records as plain arrays: exits in time order (ties by grain id), the
    frames, the counts and the invariants."""
    gr = config.mixture
    table = np.array(st.rows) if st.rows else np.empty((0, len(EXIT_COLUMNS)))
    order = np.lexsort((table[:, 0], table[:, 2])) if len(table) else np.arange(0)
    table = table[order]
    exits: dict[str, NDArray[Any]] = {
        name: table[:, i] for i, name in enumerate(EXIT_COLUMNS) if name != "type_index"
    }
    for name in ("grain_id", "batch"):  # whole numbers, as exits.csv has them
        exits[name] = exits[name].astype(np.int64)
    exits["type"] = np.array(gr.names)[table[:, EXIT_COLUMNS.index("type_index")].astype(np.int64)]
    return ChuteResult(
        chute=chute.name,
        exits=exits,
        entered=st.entered,
        exited=st.exited,
        remaining=len(st.on_chute),
        escaped=len(st.escapes),
        escape_positions=st.escapes,
        t_end_s=st.t,
        steps=st.step,
        wall_s=wall_s,
        snapshots=st.snapshots,
        trajectories=_columns(st.traj),
        invariants=_invariants(st, gr),
    )


def _invariants(st: LoopState, gr: Mixture) -> dict[str, float]:
    gg, gw = world.contact_logs(st.space)
    invariants = {
        "max_overlap_fraction": max(gg.max_depth_m, gw.max_depth_m) / gr.thin_m,
        "max_approach_grain_grain_m_s": gg.max_approach_m_s,
        "p99_approach_grain_grain_m_s": gg.approach_quantile(0.99),
        "max_approach_grain_wall_m_s": gw.max_approach_m_s,
        "energy_gain_max_j_per_kg": st.energy_gain,
        "energy_gain_relative": st.energy_gain / st.energy_scale if st.energy_scale > 0 else 0.0,
    }
    if st.bound_steps:  # an adaptive step: its sizes, and what set them
        invariants["dt_mean_s"] = st.t / st.step if st.step else 0.0
        invariants["dt_smallest_s"] = st.dt_smallest
        total = sum(st.bound_steps.values())
        for name in sorted(st.bound_steps):
            invariants[f"steps_set_by_{name}"] = st.bound_steps[name] / total
    if st.resumed:
        invariants["resumed"] = st.resumed
    return invariants


def _columns(frames: list[NDArray[np.float64]]) -> dict[str, NDArray[np.float64]]:
    table = np.concatenate(frames) if frames else np.empty((0, len(TRAJECTORY_COLUMNS)))
    out = {name: table[:, i] for i, name in enumerate(TRAJECTORY_COLUMNS)}
    for name in ("grain_id", "batch"):
        out[name] = out[name].astype(np.int64)
    return out
