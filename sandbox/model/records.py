"""What a chute's run produces, as plain arrays (no pymunk): the exit records, the
result of one chute, its progress reports, and the invariants a sound run keeps."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

EXIT_COLUMNS = ("grain_id", "batch", "t", "x", "y", "vx", "vy", "angle", "omega", "type_index")
"""Columns of an exit record while a run goes, SI units; ``x`` from the left wall at the
exit; ``type_index`` the grain type's index among the configuration's types (a result
holds the type's name instead, as ``type``)."""

SNAPSHOT_COLUMNS = ("x", "y", "angle", "type_index", "scale")
"""Columns of a snapshot (every grain on a chute at one time): position in the chute's
frame, angle (rad), the grain type's index and the grain's size as a multiple of its
type's (``grains.size_spread``). Folders from before mixtures were drawn hold the first
three only."""

TRAJECTORY_COLUMNS = ("grain_id", "batch", "t", "x", "y", "vx", "vy", "angle")
"""Columns of a trajectory record, SI units; ``x`` in the chute's frame (as the walls),
``angle`` a rice grain's long axis from the x axis (radians; 0 for a disk)."""
REQUIRED_TRAJECTORY_COLUMNS = TRAJECTORY_COLUMNS[:7]
"""The columns every ``trajectories.npz`` has (``angle`` is recorded since 0.1.0; an
older folder's trajectories read without it)."""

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
    beyond :data:`INVARIANT_LIMITS`. Empty for a sound run.

    >>> r = ChuteResult("s", {}, entered=3, exited=2, remaining=0, escaped=1,
    ...                 escape_positions=[(0.1, 0.5)], t_end_s=1.0, steps=10, wall_s=0.1)
    >>> violations(r)
    ['1 grains escaped through a wall (first at x = 0.1 m, y = 0.5 m)']
    """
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
    omega`` at the crossing.

    >>> row = np.array([[0.0, 1.05, 0.0, 1.0, 0.0, 0.0]])  # 5 cm past at 1 m/s, no gravity
    >>> crossing(row, 1.0, 0.0, 2.0)[0, :3].round(12).tolist()
    [1.95, 0.0, 1.0]
    """
    y, vy = state[:, 1], state[:, 3]
    dy = y - line_y
    if accel > 0:
        # y(t - tau) = y - vy tau + accel tau^2 / 2 = line_y, smaller root;
        # written to avoid cancellation when accel * dy << vy^2.
        disc = np.sqrt(np.maximum(vy**2 - 2.0 * accel * dy, 0.0))
        tau = 2.0 * dy / (vy + disc)
    else:
        tau = dy / vy
    back = free_flight_back(state, tau, accel)
    back[:, 1] = line_y  # exactly, rather than through the rounding of the flight
    return np.column_stack([t - tau, back])


def free_flight_back(
    state: NDArray[np.float64], tau: float | NDArray[np.float64], accel: float
) -> NDArray[np.float64]:
    """Rows ``x, y, vx, vy, angle, omega`` carried back ``tau`` seconds (a number, or
    one per row) along free flight under ``accel`` along ``y``: exact for a grain in
    no contact over that time. A new array; ``tau = 0`` gives a copy."""
    x, y, vx, vy, ang, om = state.T
    return np.column_stack(
        [x - vx * tau, y - (vy * tau - 0.5 * accel * tau * tau), vx, vy - accel * tau,
         ang - om * tau, om]
    )  # fmt: skip
