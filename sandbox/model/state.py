"""The loop state of :func:`sandbox.model.run.simulate_chute`: everything the loop
carries from step to step, as one picklable object, which is what a checkpoint is."""

from __future__ import annotations

import pickle
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

OnChute = dict[int, tuple[int, int, Any, Any]]
"""The grains on the chute: body id -> (grain id, batch, body, shape)."""


@dataclass
class LoopState:
    """Everything the loop of :func:`simulate_chute` carries from step to step.

    It pickles as one object (the pymunk space with its bodies, shapes and
    handlers, and the random generator), which is what a checkpoint is.
    ``on_chute`` maps a grain's body to (grain id, batch, body, shape); body ids
    change when a space is unpickled, so the map is rebuilt on loading.
    """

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
        out["on_chute"] = list(self.on_chute.values())
        return out

    def __setstate__(self, state: dict[str, Any]) -> None:
        on_chute = state.pop("on_chute")
        self.__dict__.update(state)
        self.on_chute = {g[2].id: g for g in on_chute}
        # ids of the last read belong to the old bodies: start the energy check afresh
        self.prev_ids = np.zeros(0, dtype=np.uintp)
        self.prev_e = np.zeros(0)
        self.lanes = {}


def dump_state(state: LoopState) -> bytes:
    """A checkpoint: the loop state, pickled (the pymunk space pickles itself)."""
    return pickle.dumps(state, protocol=pickle.HIGHEST_PROTOCOL)


def load_state(blob: bytes) -> LoopState:
    """The loop state from :func:`dump_state`; counted as one more resume."""
    state = pickle.loads(blob)
    if not isinstance(state, LoopState):
        raise TypeError(f"not a chute checkpoint: {type(state).__name__}")
    state.resumed += 1
    return state
