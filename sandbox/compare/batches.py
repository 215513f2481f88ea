"""The grains of each batch, frame by frame, and the walls at the batch's depth: what
both comparisons of a run with the continuum models start from (the kinetic models',
:mod:`sandbox.compare.kinetic`, and the thesis model's, :mod:`sandbox.compare.thesis`)."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.spatial import cKDTree

from continuum.kinetic.frame import Frame

from ..config import ExperimentConfig
from ..errors import ConfigError
from ..geometry import Chute
from .settings import usable_batches

Array = NDArray[np.float64]


def first_batches(
    trajectories: dict[str, dict[str, Array]], count: int | None
) -> dict[str, dict[str, Array]]:
    """Each chute's trajectory rows of its first ``count`` batches (by batch number);
    all of them if ``count`` is None. ``count`` must be at least 2: the other batches'
    mean, a reference of the comparison, needs two."""
    if count is None:
        return trajectories
    if isinstance(count, bool) or not isinstance(count, int) or count < 2:
        raise ConfigError(
            f"--batches = {count!r} is not allowed: a whole number >= 2 (the other "
            "batches' mean needs two)"
        )
    out = {}
    for chute, cols in trajectories.items():
        numbers = np.unique(cols["batch"])[:count]
        keep = np.isin(cols["batch"], numbers)
        out[chute] = {k: v[keep] for k, v in cols.items()}
    return out


@dataclass(frozen=True)
class BatchGrains:
    """The grains of one batch at each frame where all of it is on the chute."""

    batch: int
    tau: Array
    frames: tuple[dict[str, Array], ...]  # x, y, vx, vy per frame, grains in id order

    @property
    def count(self) -> int:
        return int(self.frames[0]["x"].size)

    def with_frame(self, k: int, grains: dict[str, Array]) -> BatchGrains:
        """This batch with its frame ``k`` replaced by ``grains``: a model started there
        from another start (``kinetic.moved_start``, ``depth_blind_start``)."""
        return dataclasses.replace(self, frames=(*self.frames[:k], grains, *self.frames[k + 1 :]))


def batch_grains(traj: dict[str, Array], config: ExperimentConfig) -> list[BatchGrains]:
    """Every batch with at least three whole frames."""
    batch = traj["batch"].astype(int)
    out = []
    for b in np.unique(batch):
        sel = batch == b
        n = np.unique(traj["grain_id"][sel]).size
        frames, taus = [], []
        for tf in np.unique(traj["t"][sel]):
            here = sel & (traj["t"] == tf)
            if np.count_nonzero(here) != n:
                continue
            order = np.argsort(traj["grain_id"][here], kind="stable")
            frames.append({k: traj[k][here][order].astype(float) for k in ("x", "y", "vx", "vy")})
            taus.append(float(tf) - b * config.feed.delay_s)
        if len(frames) >= 3:
            out.append(BatchGrains(int(b), np.array(taus), tuple(frames)))
    return out


def compared_batches(
    traj: dict[str, Array], config: ExperimentConfig, tau0_s: float
) -> tuple[list[tuple[BatchGrains, int]], int]:  # fmt: skip
    """The batches a comparison with the models takes (every batch with two frames after
    ``tau0_s``, with the index of its first frame there) and the number of frames all of
    them share from there."""
    usable = usable_batches(batch_grains(traj, config), tau0_s)
    return usable, min(bg.tau.size - k0 for bg, k0 in usable)


MEET_DIAMETERS = 1.2
"""Two grains of different batches this many diameters apart or closer at a frame
have met, or are about to (:func:`batches_meet`)."""


def batches_meet(
    traj: dict[str, Array], config: ExperimentConfig, tau0_s: float
) -> float:  # fmt: skip
    """Grains per batch (the mean over the compared batches) within
    :data:`MEET_DIAMETERS` diameters of another batch's grain at some recorded frame up
    to the last frame the comparison uses: collisions between batches, which no model
    of one batch has (README, *Simulation against the continuum model*)."""
    usable, n_t = compared_batches(traj, config, tau0_s)
    last = {bg.batch: float(bg.tau[k0 + n_t - 1]) for bg, k0 in usable}
    near: dict[int, set[int]] = {b: set() for b in last}
    batch = traj["batch"].astype(int)
    reach = MEET_DIAMETERS * config.grains.diameter_m
    for t in np.unique(traj["t"]):
        here = traj["t"] == t
        pos = np.c_[traj["x"][here], traj["y"][here]].astype(float)
        b, gid = batch[here], traj["grain_id"][here].astype(int)
        pairs = cKDTree(pos).query_pairs(reach, output_type="ndarray")  # (k, 2), k may be 0
        for i in pairs[b[pairs[:, 0]] != b[pairs[:, 1]]].ravel():
            k = int(b[i])
            if k in near and float(t) - k * config.feed.delay_s <= last[k] + 1e-9:
                near[k].add(int(gid[i]))
    return float(np.mean([len(v) for v in near.values()]))


def walls_at(chute: Chute, y: Array | float) -> tuple[Array, Array]:
    """The left wall and the width at depth ``y`` (clipped to the chute)."""
    yy = np.clip(np.asarray(y, dtype=float), 0.0, chute.length_m)
    left = np.asarray(chute.left_x(yy), dtype=float)
    return left, np.asarray(chute.right_x(yy), dtype=float) - left


def batch_frame(
    chute: Chute, y0: float, v0: float, g_along: float, tau0: float, tau1: float
) -> Frame:
    """The walls at the batch's predicted mean depth from ``tau0`` to ``tau1``, with
    their rates of change, tabulated every 0.5 ms and interpolated."""
    ts = np.linspace(tau0 - 1e-3, tau1 + 1e-3, max(8, int((tau1 - tau0) / 5e-4) + 5))
    s = ts - tau0
    left, width = walls_at(chute, y0 + v0 * s + 0.5 * g_along * s * s)
    dl, dw = np.gradient(left, ts), np.gradient(width, ts)

    def frame(t: float) -> tuple[float, float, float, float]:
        return (
            float(np.interp(t, ts, left)),
            float(np.interp(t, ts, width)),
            float(np.interp(t, ts, dl)),
            float(np.interp(t, ts, dw)),
        )

    return frame
