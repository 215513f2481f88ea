"""The energy invariant of a run: between two reads the grains present at both may
only lose mechanical energy (no friction, e <= 1), beyond the integrator's own
free-flight gain (``docs/theory.md`` §3.5)."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..config import Mixture
from .state import LoopState, OnChute


def check_energy(
    st: LoopState,
    ids: NDArray[Any],
    state: NDArray[np.float64],
    gr: Mixture,
    accel: float,
    spins: bool,
    gone: NDArray[np.intp],
) -> None:
    """Keep the largest rise of the summed mechanical energy of the grains present at
    this read and the last checked one, or that entered since (counted from their
    energy as they entered), beyond the integrator's own: Chipmunk moves a body with
    its velocity before gravity changes it, so free flight gains exactly
    ``(g h)^2 / 2`` per unit mass in a step ``h`` (``st.drift`` sums it). Then remember
    the energy of the grains that stay (all but the rows ``gone``), by body id in
    ascending order for the next check.

    Without the grains that entered, a new grain of a continuous feed that struck a
    counted neighbour within one interval gave it energy the check could not see
    leave anywhere: a narrow chute's run read a rise of 3.2e-4 (0.017 J/kg on one grain
    at the inlet, a diameter from a grain that had just entered) and failed."""
    _count_entries(st, gr, accel)
    kinetic = 0.5 * (state[:, 2] ** 2 + state[:, 3] ** 2)
    if spins:  # rotation holds energy too: I omega^2 / 2 per unit mass
        kinetic = kinetic + 0.5 * _moment_per_mass(st.on_chute, ids, gr) * state[:, 5] ** 2
    e_now = kinetic - accel * state[:, 1]
    weight = _mass_ratio(st.on_chute, ids, gr)
    if not isinstance(weight, float):
        kinetic, e_now = weight * kinetic, weight * e_now
    order = np.argsort(ids)
    ia, ib = common_ids(ids[order], st.prev_ids)
    ia = order[ia]
    if ia.size:
        # exact sums: the read order of bodies varies between runs, and a
        # rounded sum would make this figure differ in its last digits
        mass = float(ia.size) if isinstance(weight, float) else exact_sum(weight[ia])
        drift = mass * (st.drift - st.prev_drift)
        gain = exact_sum(e_now[ia]) - exact_sum(st.prev_e[ib]) - drift
        if gain > st.energy_gain:
            st.energy_gain = gain
            st.energy_scale = exact_sum(kinetic[ia])
    if gone.size:
        stays = np.ones(len(ids), dtype=bool)
        stays[gone] = False
        order = order[stays[order]]
    st.prev_ids, st.prev_e, st.prev_drift = ids[order], e_now[order], st.drift


def _count_entries(st: LoopState, gr: Mixture, accel: float) -> None:
    """Add the grains that entered since the last check to its energies, each at its
    energy as it entered plus the drift it has not yet had since the last check
    (``e + drift_entered - prev_drift``, so that the drift the check takes out since
    then leaves only its own), and clear the list. A grain that left since is
    skipped."""
    rows = [r for r in st.entries if r[0] in st.on_chute]
    st.entries = []
    if not rows:
        return
    ids = np.array([r[0] for r in rows], dtype=st.prev_ids.dtype)
    u, v, y, drift = (np.array([r[k] for r in rows], dtype=np.float64) for k in range(1, 5))
    e = 0.5 * (u * u + v * v) - accel * y + (drift - st.prev_drift)
    weight = _mass_ratio(st.on_chute, ids, gr)
    if not isinstance(weight, float):
        e = weight * e
    all_ids = np.concatenate([st.prev_ids, ids])
    order = np.argsort(all_ids, kind="stable")
    st.prev_ids, st.prev_e = all_ids[order], np.concatenate([st.prev_e, e])[order]


def common_ids(ids: NDArray[Any], prev: NDArray[Any]) -> tuple[NDArray[np.intp], NDArray[np.intp]]:
    """Where the bodies of ``ids`` present in ``prev`` (both ascending, without repeats)
    sit in each: the indices into ``ids`` and the matching ones into ``prev``. (A search
    of sorted keys in a sorted array is six times faster than of unsorted ones.)"""
    if not prev.size or not ids.size:
        empty = np.zeros(0, dtype=np.intp)
        return empty, empty
    at = np.minimum(np.searchsorted(prev, ids), prev.size - 1)
    ia = np.flatnonzero(prev[at] == ids)
    return ia, at[ia]


def exact_sum(x: NDArray[np.float64]) -> float:
    """The correctly rounded sum (whatever the order of ``x``)."""
    return math.fsum(x.tolist())


def _mass_ratio(on_chute: OnChute, ids: NDArray[Any], gr: Mixture) -> NDArray[np.float64] | float:
    """Each read body's mass over the nominal grain's (1 when every grain has it): the
    energy invariant weighs each grain's energy per unit mass by it, since a collision
    conserves the sum of m e, not of e (a heavy grain hitting a light one raises the
    plain sum of v^2 / 2)."""
    if gr.uniform:
        return 1.0
    m0 = gr.types[0].mass_nominal_kg
    return np.array([on_chute[int(b)][2].mass / m0 for b in ids])


def _moment_per_mass(
    on_chute: OnChute, ids: NDArray[Any], gr: Mixture
) -> NDArray[np.float64] | float:
    """I / m of each read body (one number when every grain has the nominal size)."""
    if gr.uniform:
        body = next(iter(on_chute.values()))[2] if on_chute else None
        return body.moment / body.mass if body is not None else 0.0
    return np.array([on_chute[int(b)][2].moment / on_chute[int(b)][2].mass for b in ids])
