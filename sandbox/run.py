"""Simulate the feed down one chute and record every grain that leaves.

The loop order of :func:`simulate_chute`, per time step ``dt``:

1. release a batch on the feed line if one is due (batch ``k`` at ``k * delay``);
2. ``space.step(dt)``; ``t += dt``;
3. every ``check_every`` steps (chosen so that no grain moves more than half a
   diameter in between): read all bodies at once (``pymunk.batch``), then
   - record grains whose centre is past the exit line, with the crossing
     interpolated back along the free flight since (exact for ballistic motion),
   - count grains whose centre is outside a wall as *escaped* (with positions),
   - remove both from the space;
4. store a snapshot of the positions at each requested time, and every grain's
   position and velocity every ``trajectory_interval_s`` (the trajectories);
5. stop when every batch has entered and left, or at ``physics.t_max_s``.
"""

from __future__ import annotations

import math
import pickle
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import NDArray

from . import world
from .config import ExperimentConfig
from .feed import (
    batch_velocities,
    duration_s,
    line_x,
    max_speed_m_s,
    mixture_draws,
    rate_grains_s,
)
from .geometry import Chute

ENERGY_EVERY = 4
"""The energy invariant compares every 4th read with the one 4 reads before (the sort
that matches the grains of two reads costs as much as the rest of a read)."""

_GRAINS_ONLY = world.pymunk.ShapeFilter(mask=world.GRAIN_CATEGORY)
"""Point queries of the feed line see grains, not walls."""

EXIT_COLUMNS = ("grain_id", "batch", "t", "x", "y", "vx", "vy", "angle", "omega", "kind")
"""Columns of an exit record, SI units; ``x`` from the left wall at the exit; ``kind``
the grain type's index among the configuration's types."""

TRAJECTORY_COLUMNS = ("grain_id", "batch", "t", "x", "y", "vx", "vy")
"""Columns of a trajectory record, SI units; ``x`` in the chute's frame (as the walls)."""


class StopRequest:
    """A stop asked for by a signal. The signal handler raises at once, but an
    exception raised while pymunk runs a Python callback (the restitution handlers)
    is printed and dropped by pymunk; so the handler also leaves the exception here
    and the run loop raises it at its next step."""

    exc: type[BaseException] | None = None


STOP = StopRequest()


INVARIANT_LIMITS = {"max_overlap_fraction": 0.05, "energy_gain_relative": 1e-4}
"""A run whose invariant exceeds its limit is marked failed. Deepest contact overlap /
diameter (0.002 in the default run) and the largest rise of the grains' summed
mechanical energy between two reads relative to their kinetic energy (about 1e-7
there, from the solver's overlap correction; it cannot rise otherwise without
friction and with e <= 1)."""


class Progress(NamedTuple):
    """What a running chute reports: simulated time and grain counts."""

    chute: str
    t_s: float
    entered: int
    exited: int
    planned: int


@dataclass
class ChuteResult:
    """Everything one chute's run produced (plain arrays, no pymunk)."""

    chute: str
    exits: dict[str, NDArray[np.float64]]
    entered: int
    exited: int
    remaining: int
    escaped: int
    escape_positions: list[tuple[float, float]]
    t_end_s: float
    steps: int
    wall_s: float
    snapshots: dict[float, NDArray[np.float64]] = field(default_factory=dict)
    trajectories: dict[str, NDArray[np.float64]] = field(default_factory=dict)
    invariants: dict[str, float] = field(default_factory=dict)


def violations(result: ChuteResult) -> list[str]:
    """What is wrong with a chute's run, in words: escapes, lost grains, invariants
    beyond :data:`INVARIANT_LIMITS`. Empty for a sound run."""
    out = []
    if result.escaped:
        x, y = result.escape_positions[0]
        out.append(
            f"{result.escaped} grains escaped through a wall (first at x = {x:.4g} m, "
            f"y = {y:.4g} m)"
        )
    accounted = result.exited + result.remaining + result.escaped
    if result.entered != accounted:
        out.append(
            f"grain accounting: {result.entered} entered but {result.exited} exited + "
            f"{result.remaining} remaining + {result.escaped} escaped = {accounted}"
        )
    for key, limit in INVARIANT_LIMITS.items():
        value = result.invariants.get(key, 0.0)
        if not value <= limit:
            out.append(f"{key} = {value:.3g} exceeds its limit {limit:g}")
    return out


def crossing(
    state: NDArray[np.float64], line_y: float, accel: float, t: float
) -> NDArray[np.float64]:
    """Back-interpolate rows ``x, y, vx, vy, angle, omega`` (past ``line_y``)
    to the moment each centre crossed ``y = line_y``, under constant
    acceleration ``accel`` along ``y``. Returns rows ``t, x, y, vx, vy, angle,
    omega`` at the crossing."""
    x, y, vx, vy, ang, om = state.T
    dy = y - line_y
    if accel > 0:
        # y(t - tau) = y - vy tau + accel tau^2 / 2 = line_y, smaller root;
        # written to avoid cancellation when accel * dy << vy^2.
        disc = np.sqrt(np.maximum(vy**2 - 2.0 * accel * dy, 0.0))
        tau = 2.0 * dy / (vy + disc)
    else:
        tau = dy / vy
    return np.column_stack(
        [t - tau, x - vx * tau, np.full_like(y, line_y), vx, vy - accel * tau, ang - om * tau, om]
    )


@dataclass
class _State:
    """Everything the loop of :func:`simulate_chute` carries from step to step.

    It pickles as one object (the pymunk space with its bodies, shapes and
    handlers, and the random generator), which is what a checkpoint is.
    ``grains`` maps a grain's body to (grain id, batch, body, shape); body ids
    change when a space is unpickled, so the map is rebuilt on loading.
    """

    space: Any
    rng: np.random.Generator
    grains: dict[int, tuple[int, int, Any, Any]] = field(default_factory=dict)
    rows: list[NDArray[np.float64]] = field(default_factory=list)
    escapes: list[tuple[float, float]] = field(default_factory=list)
    snapshots: dict[float, NDArray[np.float64]] = field(default_factory=dict)
    traj: list[NDArray[np.float64]] = field(default_factory=list)
    entered: int = 0
    exited: int = 0
    next_batch: int = 0
    step: int = 0
    # mechanical energy per unit mass, e = v^2 / 2 - g y, of the grains at the last read
    # (times m / m_nominal where masses differ): between reads the grains present at both
    # may only lose it (no friction, e <= 1)
    prev_ids: NDArray[Any] = field(default_factory=lambda: np.zeros(0, dtype=np.uintp))
    prev_e: NDArray[np.float64] = field(default_factory=lambda: np.zeros(0))
    energy_gain: float = 0.0  # the largest rise of the summed e between two reads (J/kg)
    energy_scale: float = 0.0  # the summed kinetic part at that read, for a relative figure
    wall_s: float = 0.0  # wall time of the steps before the last checkpoint
    resumed: int = 0
    feed_due: float = 0.0  # continuous feed: grains owed to the Poisson stream so far
    lanes: dict[int, int] = field(default_factory=dict)  # grain id -> lane among ridges
    reads: int = 0

    def __getstate__(self) -> dict[str, Any]:
        out = dict(self.__dict__)
        out["grains"] = list(self.grains.values())
        return out

    def __setstate__(self, state: dict[str, Any]) -> None:
        grains = state.pop("grains")
        self.__dict__.update(state)
        self.grains = {g[2].id: g for g in grains}
        # ids of the last read belong to the old bodies: start the energy check afresh
        self.prev_ids = np.zeros(0, dtype=np.uintp)
        self.prev_e = np.zeros(0)
        self.lanes = {}


def dump_state(state: _State) -> bytes:
    """A checkpoint: the loop state, pickled (the pymunk space pickles itself)."""
    return pickle.dumps(state, protocol=pickle.HIGHEST_PROTOCOL)


def load_state(blob: bytes) -> _State:
    """The loop state from :func:`dump_state`; counted as one more resume."""
    state = pickle.loads(blob)
    if not isinstance(state, _State):
        raise TypeError(f"not a chute checkpoint: {type(state).__name__}")
    state.resumed += 1
    return state


def _crossed_ridge(
    lanes: dict[int, int],
    ids: NDArray[Any],
    state: NDArray[np.float64],
    ridges: tuple[NDArray[np.float64], ...],
) -> NDArray[np.bool_]:
    """Grains that changed lane while beside the ridges since the last read: through a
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


def _mass_ratio(
    grains: dict[int, tuple[int, int, Any, Any]], ids: NDArray[Any], gr: Any
) -> NDArray[np.float64] | float:
    """Each read body's mass over the nominal grain's (1 when every grain has it): the
    energy invariant weighs each grain's energy per unit mass by it, since a collision
    conserves the sum of m e, not of e (a heavy grain hitting a light one raises the
    plain sum of v^2 / 2)."""
    if gr.uniform:
        return 1.0
    m0 = gr.types[0].mass_nominal_kg
    return np.array([grains[int(b)][2].mass / m0 for b in ids])


def _moment_per_mass(
    grains: dict[int, tuple[int, int, Any, Any]], ids: NDArray[Any], gr: Any
) -> NDArray[np.float64] | float:
    """I / m of each read body (one number when every grain has the nominal size)."""
    if gr.uniform:
        body = next(iter(grains.values()))[2] if grains else None
        return body.moment / body.mass if body is not None else 0.0
    return np.array([grains[int(b)][2].moment / grains[int(b)][2].mass for b in ids])


def _feed_continuously(
    st: _State,
    space: Any,
    gr: Any,
    fd: Any,
    xs_line: NDArray[np.float64],
    per_step: float,
) -> None:
    """One step of a continuous feed: grains arrive as a Poisson stream (the count this
    step is Poisson with mean ``rate * dt``) at random places of the feed line, each
    taking a place no grain overlaps; a grain that finds none waits for the next step."""
    st.feed_due += st.rng.poisson(per_step)
    while st.feed_due >= 1:
        order = st.rng.permutation(xs_line.size)
        placed = False
        for k in order:
            x = float(xs_line[k])
            if space.point_query_nearest((x, fd.spawn_y_m), gr.reach_m, _GRAINS_ONLY) is None:
                u, v = batch_velocities(st.rng, 1, fd, xs_line[k : k + 1] - xs_line[0])
                kind, scale, angle = mixture_draws(st.rng, 1, gr)
                body, shape = world.add_grain(
                    space,
                    gr.types[kind[0]],
                    x,
                    fd.spawn_y_m,
                    float(u[0]),
                    float(v[0]),
                    scale[0],
                    angle[0],
                    int(kind[0]),
                )
                st.grains[body.id] = (st.entered, 0, body, shape)
                st.entered += 1
                placed = True
                break
        if not placed:
            return  # the line is full: the rest wait
        st.feed_due -= 1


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
    the run; a resumed run continues from the checkpoint's records, but Chipmunk's
    contact caches are not pickled, so it is not bit-identical to an unbroken run.
    """
    ph, gr, fd = config.physics, config.mixture, config.feed
    start = time.perf_counter()
    xs_line = line_x(chute, fd)
    continuous = fd.kind == "continuous"
    if continuous:
        rate, feed_steps = rate_grains_s(config), int(round(duration_s(config) / ph.dt_s))
        planned = int(round(rate * duration_s(config)))
    else:
        planned = fd.batches * xs_line.size
    if resume is not None:
        st = load_state(resume)
    else:
        space = world.make_space(ph, gr, n_grains_hint=planned)
        world.add_walls(space, chute, gr)
        st = _State(space=space, rng=rng)
    space = st.space
    reader = world.BodyReader()
    drag = world.resistance(ph)
    ridges = chute.ridges()

    dt = ph.dt_s
    check_every = max(1, int(0.5 * gr.thin_m / (max_speed_m_s(config, chute) * dt)))
    release_steps = [int(round(k * fd.delay_s / dt)) for k in range(fd.batches)]
    snap_steps = {int(round(ts / dt)): ts for ts in config.snapshot_times_s}
    traj_every = (
        int(round(config.trajectory_interval_s / dt)) if config.trajectory_interval_s else 0
    )
    max_steps = int(math.ceil(ph.t_max_s / dt))
    # rice turns in any contact; disks only under contact friction
    spins = gr.rice or ph.friction_grain_grain > 0 or ph.friction_grain_wall > 0
    wall_left, wall_right = chute.walls()
    exit_left = chute.exit[0]
    accel = ph.g_along_m_s2
    grains = st.grains
    last_report = last_checkpoint = start

    while st.step < max_steps:
        if STOP.exc is not None:
            raise STOP.exc
        if continuous:
            if st.step < feed_steps:
                _feed_continuously(st, space, gr, fd, xs_line, rate * dt)
        elif st.next_batch < fd.batches and st.step >= release_steps[st.next_batch]:
            u, v = batch_velocities(st.rng, xs_line.size, fd, xs_line - xs_line[0])
            kinds, scale, angle = mixture_draws(st.rng, xs_line.size, gr)
            for x0, u0, v0, s0, a0, k0 in zip(xs_line, u, v, scale, angle, kinds, strict=True):
                body, shape = world.add_grain(
                    space,
                    gr.types[k0],
                    float(x0),
                    fd.spawn_y_m,
                    float(u0),
                    float(v0),
                    s0,
                    a0,
                    int(k0),
                )
                grains[body.id] = (st.entered, st.next_batch, body, shape)
                st.entered += 1
            st.next_batch += 1
        space.step(dt)
        if drag is not None:
            drag.apply(space, dt)
        st.step += 1
        step = st.step
        t = step * dt
        record = traj_every > 0 and step % traj_every == 0
        if step % check_every == 0 or step in snap_steps or record:
            ids, state = reader.read(space)
            st.reads += 1
            energy = st.reads % ENERGY_EVERY == 0
            if energy:
                kinetic = 0.5 * (state[:, 2] ** 2 + state[:, 3] ** 2)
                if spins:  # rotation holds energy too: I omega^2 / 2 per unit mass
                    kinetic = kinetic + 0.5 * _moment_per_mass(grains, ids, gr) * state[:, 5] ** 2
                e_now = kinetic - accel * state[:, 1]
                weight = _mass_ratio(grains, ids, gr)
                if not isinstance(weight, float):
                    kinetic, e_now = weight * kinetic, weight * e_now
                common, ia, ib = np.intersect1d(
                    ids, st.prev_ids, assume_unique=True, return_indices=True
                )
                if common.size:
                    # exact sums: the read order of bodies varies between runs, and a
                    # rounded sum would make this figure differ in its last digits
                    gain = math.fsum(e_now[ia]) - math.fsum(st.prev_e[ib])
                    if gain > st.energy_gain:
                        st.energy_gain = gain
                        st.energy_scale = math.fsum(kinetic[ia])
            y = state[:, 1]
            past = y >= chute.exit_y
            inside_y = np.clip(y, 0.0, chute.exit_y)
            out = (~past) & (
                (state[:, 0] < np.interp(inside_y, wall_left[:, 1], wall_left[:, 0]))
                | (state[:, 0] > np.interp(inside_y, wall_right[:, 1], wall_right[:, 0]))
                | (y < -0.05 * chute.length_m)
            )
            if ridges:
                out |= (~past) & _crossed_ridge(st.lanes, ids, state, ridges)
            if past.any():
                cross = crossing(state[past], chute.exit_y, accel, t)
                cross[:, 1] -= exit_left
                for bid, row in zip(ids[past], cross, strict=True):
                    st.lanes.pop(int(bid), None)
                    gid, batch, body, shape = grains.pop(int(bid))
                    st.rows.append(np.concatenate([[gid, batch], row, [world.kind_of(shape)]]))
                    world.remove(space, body, shape)
                    st.exited += 1
            for bid, row in zip(ids[out], state[out], strict=True):
                st.lanes.pop(int(bid), None)
                _, _, body, shape = grains.pop(int(bid))
                st.escapes.append((float(row[0]), float(row[1])))
                world.remove(space, body, shape)
            keep = ~(past | out)  # the grains still on the chute
            if energy:
                st.prev_ids, st.prev_e = ids[keep], e_now[keep]
            if step in snap_steps:
                st.snapshots[snap_steps[step]] = state[keep][:, [0, 1, 4]].copy()
            if record:
                tags = np.array([grains[int(b)][:2] for b in ids[keep]], dtype=float).reshape(-1, 2)
                s = state[keep]
                if config.trajectory_every_grain > 1:  # a subset: every k-th grain id
                    mine = tags[:, 0].astype(np.int64) % config.trajectory_every_grain == 0
                    tags, s = tags[mine], s[mine]
                st.traj.append(
                    np.column_stack([tags, np.full(len(s), t), s[:, 0], s[:, 1], s[:, 2], s[:, 3]])
                )
        if not grains and (st.step >= feed_steps if continuous else st.next_batch == fd.batches):
            break
        if step % 512 == 0 and (progress is not None or checkpoint is not None):
            now = time.perf_counter()
            if progress is not None and now - last_report >= progress_every_s:
                last_report = now
                progress(Progress(chute.name, t, st.entered, st.exited, planned))
            if checkpoint is not None and now - last_checkpoint >= checkpoint_every_s:
                st.wall_s += now - start
                start = last_checkpoint = now
                checkpoint(dump_state(st))
    if progress is not None:
        progress(Progress(chute.name, st.step * dt, st.entered, st.exited, planned))

    table = np.array(st.rows) if st.rows else np.empty((0, len(EXIT_COLUMNS)))
    order = np.lexsort((table[:, 0], table[:, 2])) if len(table) else np.arange(0)
    table = table[order]
    exits: dict[str, NDArray[Any]] = {
        name: table[:, i] for i, name in enumerate(EXIT_COLUMNS) if name != "kind"
    }
    exits["type"] = np.array(gr.names)[table[:, EXIT_COLUMNS.index("kind")].astype(np.int64)]
    gg, gw = world.contact_logs(space)
    invariants = {
        "max_overlap_fraction": max(gg.max_depth_m, gw.max_depth_m) / gr.thin_m,
        "max_approach_grain_grain_m_s": gg.max_approach_m_s,
        "p99_approach_grain_grain_m_s": gg.approach_quantile(0.99),
        "max_approach_grain_wall_m_s": gw.max_approach_m_s,
        "energy_gain_max_j_per_kg": st.energy_gain,
        "energy_gain_relative": st.energy_gain / st.energy_scale if st.energy_scale > 0 else 0.0,
    }
    if st.resumed:
        invariants["resumed"] = st.resumed
    return ChuteResult(
        chute=chute.name,
        exits=exits,
        entered=st.entered,
        exited=st.exited,
        remaining=len(grains),
        escaped=len(st.escapes),
        escape_positions=st.escapes,
        t_end_s=st.step * dt,
        steps=st.step,
        wall_s=st.wall_s + time.perf_counter() - start,
        snapshots=st.snapshots,
        trajectories=_columns(st.traj),
        invariants=invariants,
    )


def _columns(frames: list[NDArray[np.float64]]) -> dict[str, NDArray[np.float64]]:
    table = np.concatenate(frames) if frames else np.empty((0, len(TRAJECTORY_COLUMNS)))
    return {name: table[:, i] for i, name in enumerate(TRAJECTORY_COLUMNS)}
