"""A run folder's ``checkpoints/``: per chute, the loop state while it runs and its
result once done, so that ``chute run --resume`` loses nothing.

Both are data, never code: ``.npz`` archives of plain arrays and a JSON text, read
with ``allow_pickle=False`` and checked (the loop state by
:func:`sandbox.model.state.load_state`, which rebuilds the space from it). Files of
an older, pickled layout (``*.pkl``) are never read.
"""

from __future__ import annotations

import io
import json
import math
import zipfile
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import ResultsError
from ..model.records import ChuteResult
from .folder import write_atomic

MAX_CHECKPOINT_BYTES = 2**31
"""A checkpoint larger than this (2 GiB) is refused unread."""

_COUNTS = ("entered", "exited", "remaining", "escaped", "steps")


class Checkpoints:
    """Per chute, the loop state while it runs (``<chute>.state.npz``, rewritten every
    ``every_s`` of wall time) and its result once done (``<chute>.result.npz``).
    Satisfies :class:`sandbox.model.pool.CheckpointStore`."""

    def __init__(self, folder: Path, every_s: float = 60.0) -> None:
        self.folder = Path(folder)
        self.every_s = every_s

    def state_path(self, chute: str) -> Path:
        return self.folder / f"{chute}.state.npz"

    def result_path(self, chute: str) -> Path:
        return self.folder / f"{chute}.result.npz"

    def state(self, chute: str) -> bytes | None:
        return _read(self.state_path(chute))

    def result(self, chute: str) -> ChuteResult | None:
        blob = _read(self.result_path(chute))
        return None if blob is None else result_from_bytes(blob, self.result_path(chute))

    def save_state(self, chute: str, blob: bytes) -> None:
        self.folder.mkdir(exist_ok=True)
        write_atomic(self.state_path(chute), blob)

    def save_result(self, r: ChuteResult) -> None:
        self.folder.mkdir(exist_ok=True)
        write_atomic(self.result_path(r.chute), result_to_bytes(r))
        self.state_path(r.chute).unlink(missing_ok=True)


def _read(path: Path) -> bytes | None:
    """A regular file's bytes (None when absent); a link or a huge file is refused."""
    if not path.exists() and not path.is_symlink():
        return None
    if path.is_symlink() or not path.is_file():
        raise ResultsError(f"{path} is not a regular file: a checkpoint is never followed")
    if path.stat().st_size > MAX_CHECKPOINT_BYTES:
        raise ResultsError(f"{path} is larger than {MAX_CHECKPOINT_BYTES} bytes")
    return path.read_bytes()


def result_to_bytes(r: ChuteResult) -> bytes:
    """A finished chute's result as a ``.npz`` of plain arrays and one JSON text."""
    arrays: dict[str, Any] = {}
    for name, col in r.exits.items():
        arrays[f"exits/{name}"] = np.asarray(col) if name != "type" else np.asarray(col, dtype=str)
    for name, col in r.trajectories.items():
        arrays[f"traj/{name}"] = np.asarray(col)
    times = sorted(r.snapshots)
    for k, t in enumerate(times):
        arrays[f"snapshot/{k}"] = np.asarray(r.snapshots[t], dtype=np.float64)
    meta = {
        "chute": r.chute,
        **{k: int(getattr(r, k)) for k in _COUNTS},
        "t_end_s": r.t_end_s,
        "wall_s": r.wall_s,
        "escape_positions": [list(p) for p in r.escape_positions],
        "snapshot_times": times,
        "invariants": r.invariants,
    }
    arrays["meta"] = np.array(json.dumps(meta))
    buf = io.BytesIO()
    np.savez_compressed(buf, allow_pickle=False, **arrays)
    return buf.getvalue()


def result_from_bytes(blob: bytes, where: Path | str = "checkpoint") -> ChuteResult:
    """The result :func:`result_to_bytes` wrote, checked; a damaged one raises
    :class:`~sandbox.errors.ResultsError` naming ``where``."""
    try:
        with np.load(io.BytesIO(blob), allow_pickle=False) as z:
            arrays = {k: z[k] for k in z.files}
        meta = json.loads(str(arrays.pop("meta")))
        exits = {k.split("/", 1)[1]: v for k, v in arrays.items() if k.startswith("exits/")}
        traj = {k.split("/", 1)[1]: v for k, v in arrays.items() if k.startswith("traj/")}
        times = [float(t) for t in meta["snapshot_times"]]
        result = ChuteResult(
            chute=str(meta["chute"]),
            exits=exits,
            entered=int(meta["entered"]),
            exited=int(meta["exited"]),
            remaining=int(meta["remaining"]),
            escaped=int(meta["escaped"]),
            escape_positions=[(float(x), float(y)) for x, y in meta["escape_positions"]],
            t_end_s=float(meta["t_end_s"]),
            steps=int(meta["steps"]),
            wall_s=float(meta["wall_s"]),
            snapshots={t: arrays[f"snapshot/{k}"] for k, t in enumerate(times)},
            trajectories=traj,
            invariants={str(k): float(v) for k, v in dict(meta["invariants"]).items()},
        )
    except (OSError, ValueError, KeyError, TypeError, EOFError, AttributeError,
            zipfile.BadZipFile) as exc:  # fmt: skip  # a .npy, a torn or foreign file
        raise ResultsError(f"{where} does not hold a chute result ({type(exc).__name__})") from None
    lengths = {len(v) for v in exits.values()}
    if len(lengths) > 1 or not all(math.isfinite(v) for v in result.invariants.values()):
        raise ResultsError(f"{where} does not hold a chute result: its columns are damaged")
    return result
