"""A run folder's ``checkpoints/``: per chute, the loop state while it runs and its
result once done, so that ``chute run --resume`` loses nothing."""

from __future__ import annotations

import pickle
from pathlib import Path

from ..errors import ResultsError
from ..model.records import ChuteResult
from .folder import write_atomic


class Checkpoints:
    """Per chute, the loop state while it runs (``<chute>.state.pkl``, rewritten every
    ``every_s`` of wall time) and its result once done (``<chute>.result.pkl``).
    Pickles: load only your own runs. Satisfies
    :class:`sandbox.model.pool.CheckpointStore`."""

    def __init__(self, folder: Path, every_s: float = 60.0) -> None:
        self.folder = Path(folder)
        self.every_s = every_s

    def state_path(self, chute: str) -> Path:
        return self.folder / f"{chute}.state.pkl"

    def result_path(self, chute: str) -> Path:
        return self.folder / f"{chute}.result.pkl"

    def state(self, chute: str) -> bytes | None:
        p = self.state_path(chute)
        return p.read_bytes() if p.is_file() else None

    def result(self, chute: str) -> ChuteResult | None:
        p = self.result_path(chute)
        if not p.is_file():
            return None
        r = pickle.loads(p.read_bytes())
        if not isinstance(r, ChuteResult):
            raise ResultsError(f"{p} does not hold a chute result")
        return r

    def save_state(self, chute: str, blob: bytes) -> None:
        self.folder.mkdir(exist_ok=True)
        write_atomic(self.state_path(chute), blob)

    def save_result(self, r: ChuteResult) -> None:
        self.folder.mkdir(exist_ok=True)
        write_atomic(self.result_path(r.chute), pickle.dumps(r))
        self.state_path(r.chute).unlink(missing_ok=True)
