"""The loop state of :func:`sandbox.model.run.simulate_chute`, and checkpoints of it
that are data, not code.

A checkpoint (:func:`dump_state`) is a ``.npz`` archive of plain arrays and one JSON
text: every grain on the chute (id, batch, grain type, size factor, position,
velocity, angle, angular velocity), the records so far (exit rows, escapes,
snapshots, trajectory frames), the counters, the contact logs and the random
generator's state (``bit_generator.state``, a plain dict). It is read with
``allow_pickle=False``, every array checked, and the pymunk space rebuilt from it
through :mod:`sandbox.model.world` (:func:`load_state`): reading a checkpoint from
someone else never runs code from it.

What a resume promises: every grain leaves once; the records from before the
checkpoint are the unbroken run's, bit for bit; after it the run is statistically the
same one (the rebuilt space has no contact caches and adds the bodies in a new order,
so the records are not bit-identical to an unbroken run's).
"""

from __future__ import annotations

import io
import json
import math
import zipfile
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..config import ExperimentConfig
from ..errors import ResultsError
from ..geometry import Chute
from . import world
from .records import EXIT_COLUMNS, SNAPSHOT_COLUMNS, TRAJECTORY_COLUMNS

OnChute = dict[int, tuple[int, int, Any, Any, float]]
"""The grains on the chute: body id -> (grain id, batch, body, shape, size factor)."""

CHECKPOINT_FORMAT = 2
"""Version of the checkpoint layout, in its JSON text (2: the adaptive step's state;
a format-1 checkpoint, of a fixed step, still reads)."""

_COUNTERS = ("entered", "exited", "next_batch", "step", "resumed", "reads")
_FLOATS = ("energy_gain", "energy_scale", "wall_s", "feed_due")
_STEP_COUNTERS = ("next_read", "traj_k", "choices", "snaps_taken")
_STEP_FLOATS = ("t", "dt", "target", "dt_smallest", "approach", "drift", "prev_drift")
BOUNDS = ("tunnel", "overlap", "dt_max", "dt_min", "ramp")
"""What may set an adaptive step (see :mod:`sandbox.model.step`)."""
_GRAIN_FLOATS = ("scale", "x", "y", "vx", "vy", "angle", "omega")


@dataclass
class LoopState:
    """Everything the loop of :func:`simulate_chute` carries from step to step: the
    pymunk space with its bodies, shapes and handlers, the random generator, the grains
    on the chute (``on_chute``: body id -> grain id, batch, body, shape, size factor),
    the records so far and the counters."""

    space: Any
    rng: np.random.Generator
    on_chute: OnChute = field(default_factory=dict)
    rows: list[NDArray[np.float64]] = field(default_factory=list)
    escapes: list[tuple[float, float]] = field(default_factory=list)
    snapshots: dict[float, NDArray[np.float64]] = field(default_factory=dict)
    traj: list[NDArray[np.float64]] = field(default_factory=list)
    entered: int = 0
    exited: int = 0
    next_batch: int = 0
    step: int = 0
    # mechanical energy per unit mass, e = v^2 / 2 - g y, of the grains at the last check
    # (times m / m_nominal where masses differ): between reads the grains present at both
    # may only lose it (no friction, e <= 1); by body id, ascending
    prev_ids: NDArray[Any] = field(default_factory=lambda: np.zeros(0, dtype=np.uintp))
    prev_e: NDArray[np.float64] = field(default_factory=lambda: np.zeros(0))
    # grains that entered since the last check: body id, x and y velocity, depth and
    # the drift (below) when each entered; the next check counts them from there, so
    # that a grain they strike does not seem to gain energy from nowhere
    entries: list[tuple[int, float, float, float, float]] = field(default_factory=list)
    energy_gain: float = 0.0  # the largest rise of the summed e between two reads (J/kg)
    energy_scale: float = 0.0  # the summed kinetic part at that read, for a relative figure
    wall_s: float = 0.0  # wall time of the steps before the last checkpoint
    resumed: int = 0
    feed_due: float = 0.0  # continuous feed: grains owed to the Poisson stream so far
    lanes: dict[int, int] = field(default_factory=dict)  # grain id -> lane among ridges
    reads: int = 0
    # the step (sandbox.model.step): the time now, the last step taken, the target set
    # at the last read and what set it, the step of the next read, the trajectory
    # frames and snapshots taken, the smallest step taken and the steps each bound set
    t: float = 0.0
    dt: float = 0.0
    target: float = 0.0
    bound: str = "dt_max"
    next_read: int = 0
    traj_k: int = 0
    snaps_taken: int = 0
    dt_smallest: float = 0.0
    choices: int = 0  # adaptive steps chosen so far
    # the free-flight energy gain of the integrator per unit mass, (g h)^2 / 2 a step,
    # summed over the steps, now and at the last energy check
    drift: float = 0.0
    prev_drift: float = 0.0
    approach: float = 0.0  # the approach speed of the last choice (m/s)
    bound_steps: dict[str, int] = field(default_factory=dict)


def dump_state(st: LoopState) -> bytes:
    """A checkpoint of the loop state: a ``.npz`` of plain arrays and one JSON text."""
    grains = list(st.on_chute.values())
    arrays: dict[str, NDArray[Any]] = {
        "grain_id": np.array([g[0] for g in grains], dtype=np.int64),
        "batch": np.array([g[1] for g in grains], dtype=np.int64),
        "type_index": np.array([world.type_index_of(g[3]) for g in grains], dtype=np.int64),
        "scale": np.array([g[4] for g in grains], dtype=np.float64),
    }
    bodies = [g[2] for g in grains]
    for name, read in (
        ("x", lambda b: b.position.x),
        ("y", lambda b: b.position.y),
        ("vx", lambda b: b.velocity.x),
        ("vy", lambda b: b.velocity.y),
        ("angle", lambda b: b.angle),
        ("omega", lambda b: b.angular_velocity),
    ):
        arrays[name] = np.array([read(b) for b in bodies], dtype=np.float64)
    arrays["rows"] = np.array(st.rows, dtype=np.float64).reshape(-1, len(EXIT_COLUMNS))
    arrays["escapes"] = np.array(st.escapes, dtype=np.float64).reshape(-1, 2)
    arrays["traj"] = (
        np.concatenate(st.traj) if st.traj else np.zeros((0, len(TRAJECTORY_COLUMNS)))
    ).astype(np.float64)
    times = sorted(st.snapshots)
    arrays["snapshot_times"] = np.array(times, dtype=np.float64)
    for k, t in enumerate(times):
        arrays[f"snapshot_{k}"] = np.asarray(st.snapshots[t], dtype=np.float64)
    logs = world.pair_logs(st.space)
    for k, log in enumerate(logs.values()):
        arrays[f"approaches_{k}"] = log.approaches.astype(np.int64)
    meta = {
        "format": CHECKPOINT_FORMAT,
        "rng": st.rng.bit_generator.state,
        **{k: int(getattr(st, k)) for k in _COUNTERS},
        **{k: float(getattr(st, k)) for k in _FLOATS},
        **{k: int(getattr(st, k)) for k in _STEP_COUNTERS},
        **{k: float(getattr(st, k)) for k in _STEP_FLOATS},
        "bound": st.bound,
        "bound_steps": {k: int(v) for k, v in st.bound_steps.items()},
        "contacts": [
            {
                "pair": list(p),
                "max_depth_m": c.max_depth_m,
                "max_approach_m_s": c.max_approach_m_s,
                "calls": c.calls,
            }
            for p, c in logs.items()
        ],  # fmt: skip
    }
    arrays["meta"] = np.array(json.dumps(meta))
    buf = io.BytesIO()
    np.savez_compressed(buf, allow_pickle=False, **arrays)
    return buf.getvalue()


def load_state(blob: bytes, config: ExperimentConfig, chute: Chute) -> LoopState:
    """The loop state of a checkpoint from :func:`dump_state`, its space rebuilt for
    ``config`` and ``chute``; counted as one more resume. A damaged or foreign
    checkpoint raises :class:`~sandbox.errors.ResultsError` saying what is wrong."""
    try:
        with np.load(io.BytesIO(blob), allow_pickle=False) as z:
            arrays = {k: z[k] for k in z.files}
        meta = json.loads(str(arrays.pop("meta")))
    except (OSError, ValueError, KeyError, EOFError, TypeError, AttributeError,
            zipfile.BadZipFile) as exc:  # fmt: skip  # a .npy, a torn or foreign file
        raise ResultsError(f"not a chute checkpoint ({type(exc).__name__})") from None
    fmt = _get(meta, "format")
    if not isinstance(meta, dict) or fmt not in (1, CHECKPOINT_FORMAT):
        raise ResultsError(f"a checkpoint of format {fmt!r}, not {CHECKPOINT_FORMAT}")
    st = LoopState(space=None, rng=_generator(meta.get("rng")))
    for k in _COUNTERS:
        setattr(st, k, _whole(meta, k))
    for k in _FLOATS:
        setattr(st, k, _finite(meta, k))
    if fmt == 1:  # before the step could adapt: a fixed step
        if config.physics.adaptive:
            raise ResultsError("a checkpoint of a fixed step, resumed with an adaptive one")
        st.t = st.step * config.physics.dt_s
    else:
        _restore_step(st, meta)
    st.space = world.make_space(config.physics, config.mixture, n_grains_hint=max(1, st.entered))
    world.add_walls(st.space, chute, config.mixture)
    _restore_logs(st.space, meta.get("contacts"), arrays)
    _restore_grains(st, config, arrays)
    _restore_records(st, arrays)
    st.resumed += 1
    return st


def _restore_step(st: LoopState, meta: dict[str, Any]) -> None:
    """The adaptive step's part of the loop state, checked."""
    for k in _STEP_COUNTERS:
        setattr(st, k, _whole(meta, k))
    for k in _STEP_FLOATS:
        setattr(st, k, _finite(meta, k))
    if meta.get("bound") not in BOUNDS:
        raise ResultsError(f"checkpoint: bound = {meta.get('bound')!r} is not one of {BOUNDS}")
    st.bound = str(meta["bound"])
    steps = meta.get("bound_steps")
    if not isinstance(steps, dict) or not set(steps) <= set(BOUNDS):
        raise ResultsError(f"checkpoint: bound_steps = {steps!r} is not a table of {BOUNDS}")
    st.bound_steps = {k: _whole(steps, k) for k in steps}


def _get(meta: Any, key: str) -> Any:
    return meta.get(key) if isinstance(meta, dict) else None


def _whole(meta: dict[str, Any], key: str) -> int:
    v = meta.get(key)
    if isinstance(v, bool) or not isinstance(v, int) or v < 0:
        raise ResultsError(f"checkpoint: {key} = {v!r} is not a whole number >= 0")
    return v


def _finite(meta: dict[str, Any], key: str) -> float:
    v = meta.get(key)
    if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
        raise ResultsError(f"checkpoint: {key} = {v!r} is not a finite number")
    return float(v)


def _generator(state: Any) -> np.random.Generator:
    """The random generator from its ``bit_generator.state`` (PCG64 only)."""
    if not isinstance(state, dict) or state.get("bit_generator") != "PCG64":
        raise ResultsError("checkpoint: the random generator's state is not a PCG64 state")
    gen = np.random.Generator(np.random.PCG64())
    try:
        gen.bit_generator.state = state
    except (TypeError, ValueError, KeyError) as exc:
        raise ResultsError(f"checkpoint: the random generator's state is damaged: {exc}") from None
    return gen


def _snapshot_columns(a: NDArray[np.float64]) -> NDArray[np.float64]:
    """A checkpoint's snapshot with every ``SNAPSHOT_COLUMNS`` column; one written before
    snapshots carried the type and size (x, y, angle only) gets type 0 and size 1."""
    if a.shape[1] == 3:
        return np.column_stack([a, np.zeros(len(a)), np.ones(len(a))])
    if a.shape[1] != len(SNAPSHOT_COLUMNS):
        raise ResultsError(f"checkpoint: a snapshot is damaged (shape {a.shape})")
    return a


def _array(arrays: dict[str, NDArray[Any]], name: str, kind: str, shape: tuple[int, ...]) -> Any:
    """An array of the checkpoint, checked: its kind (``f`` or ``i``), shape (-1: any
    length) and, for floats, finite values."""
    a = arrays.get(name)
    if a is None:
        raise ResultsError(f"checkpoint: no {name!r} array")
    ok_kind = a.dtype.kind == kind or (kind == "f" and a.dtype.kind == "i")
    ok_shape = a.ndim == len(shape) and all(
        s in (-1, n) for s, n in zip(shape, a.shape, strict=True)
    )
    if not (ok_kind and ok_shape) or (a.dtype.kind == "f" and not np.all(np.isfinite(a))):
        raise ResultsError(f"checkpoint: {name!r} is damaged (dtype {a.dtype}, shape {a.shape})")
    return a


def _restore_logs(space: Any, contacts: Any, arrays: dict[str, NDArray[Any]]) -> None:
    logs = world.pair_logs(space)
    if not isinstance(contacts, list) or [tuple(c.get("pair", ())) for c in contacts] != list(logs):
        raise ResultsError("checkpoint: its contact logs are not this configuration's pairs")
    for k, (c, log) in enumerate(zip(contacts, logs.values(), strict=True)):
        log.max_depth_m = _finite(c, "max_depth_m")
        log.max_approach_m_s = _finite(c, "max_approach_m_s")
        log.calls = _whole(c, "calls")
        log.approaches[:] = _array(arrays, f"approaches_{k}", "i", log.approaches.shape)


def _restore_grains(
    st: LoopState, config: ExperimentConfig, arrays: dict[str, NDArray[Any]]
) -> None:
    """The grains back on the chute, each rebuilt by :func:`world.add_grain`."""
    mix = config.mixture
    ints = {k: _array(arrays, k, "i", (-1,)) for k in ("grain_id", "batch", "type_index")}
    floats = {k: _array(arrays, k, "f", (-1,)) for k in _GRAIN_FLOATS}
    n = len(ints["grain_id"])
    if any(len(a) != n for a in (*ints.values(), *floats.values())):
        raise ResultsError("checkpoint: the grains' arrays differ in length")
    types = ints["type_index"]
    if n and (types.min() < 0 or types.max() >= len(mix.types)):
        raise ResultsError(f"checkpoint: grain types outside the {len(mix.types)} configured")
    scale = floats["scale"]
    if n and (scale.min() <= 0 or scale.max() > 2):
        raise ResultsError("checkpoint: a grain's size factor is outside (0, 2]")
    for i in range(n):
        k = int(types[i])
        body, shape = world.add_grain(
            st.space, mix.types[k], float(floats["x"][i]), float(floats["y"][i]),
            float(floats["vx"][i]), float(floats["vy"][i]), float(scale[i]),
            float(floats["angle"][i]), k,
        )  # fmt: skip
        body.angle = float(floats["angle"][i])
        body.angular_velocity = float(floats["omega"][i])
        st.on_chute[body.id] = (int(ints["grain_id"][i]), int(ints["batch"][i]), body, shape,
                                float(scale[i]))  # fmt: skip


def _restore_records(st: LoopState, arrays: dict[str, NDArray[Any]]) -> None:
    st.rows = list(_array(arrays, "rows", "f", (-1, len(EXIT_COLUMNS))))
    st.escapes = [(float(x), float(y)) for x, y in _array(arrays, "escapes", "f", (-1, 2))]
    traj = _array(arrays, "traj", "f", (-1, len(TRAJECTORY_COLUMNS)))
    st.traj = [traj] if len(traj) else []
    times = _array(arrays, "snapshot_times", "f", (-1,))
    st.snapshots = {
        float(t): _snapshot_columns(_array(arrays, f"snapshot_{k}", "f", (-1, -1)))
        for k, t in enumerate(times)
    }
