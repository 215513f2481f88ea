"""How the default model's distance to the simulation depends on the grains a batch has,
with the flow held fixed (README, *Simulation against the continuum model*).

L1 per grain compares a smooth prediction with a profile of a batch's grains, and a
profile of fewer grains is noisier. This script reads it on one run twice: against each
batch whole, as ``chute compare`` does, and against random halves of the same batches
(each half's grains picked at random, the same grains at every frame, the particle
model started from the half's own grains at tau0). The halves move exactly as the whole
batches do, so the change is what the count alone does to the score.

For a run folder (by default the default experiment with ``[feed] equal_throughput =
false``, the 150-grain batches on which issue 18 set its targets, run into a temporary
folder), per chute, every batch ``chute compare`` takes, SPLITS random splits each into
two halves (seeded by the batch's number), at the last frame all batches share: the
mean over batches of the default model's L1 / grains and of the constant density's,
whole and halved (each batch's halves averaged first), with the standard error over
batches.

Prints a line per chute, then NAME=VALUE lines: ``whole_batch_l1_<chute>``,
``half_batch_l1_<chute>``, ``half_batch_ratio_<chute>`` (halved over whole) and the
constant density's ``whole_batch_baseline_<chute>`` and ``half_batch_baseline_<chute>``.

Run: python benchmarks/half_batches.py [RUN_DIR] [SPLITS]
"""

from __future__ import annotations

import sys
import time
from typing import Any

import numpy as np
from _batches import mean_se, per_batch, run_folder

from sandbox.compare.batches import BatchGrains
from sandbox.compare.kinetic import l1_xi, particle_prediction, xi_profile
from sandbox.compare.settings import CompareSettings

Array = Any
SPLITS = 2


def scores(bg: BatchGrains, k0: int, n_t: int, chute: Any, config: Any) -> Array:
    """The default model's and the constant density's L1 / grains for one batch at
    ``n_t`` frames from ``k0``: shape (2, n_t)."""
    s = CompareSettings()
    taus = bg.tau[k0 : k0 + n_t]
    sim = np.array([xi_profile(bg.frames[k0 + m], chute, s.cells, s.width_m) for m in range(n_t)])
    model = particle_prediction(bg, k0, taus, chute, config, s.cells, s.width_m)
    n = bg.count
    return np.array([l1_xi(model, sim, n), l1_xi(np.full_like(sim, n), sim, n)])


def one_batch(args: tuple[Any, ...]) -> tuple[Array, Array, int]:
    """One batch's scores whole and its halves' mean (each shape (2, n_t)), and its
    grains."""
    bg, k0, n_t, chute, config, splits = args
    rng = np.random.default_rng([bg.batch, 18])
    halves = []
    for _ in range(splits):
        order = rng.permutation(bg.count)
        for idx in (order[: bg.count // 2], order[bg.count // 2 :]):
            half = BatchGrains(
                bg.batch, bg.tau, tuple({k: v[idx] for k, v in f.items()} for f in bg.frames)
            )
            halves.append(scores(half, k0, n_t, chute, config))
    return scores(bg, k0, n_t, chute, config), np.mean(halves, axis=0), bg.count


def main(argv: list[str]) -> int:
    splits = int(argv[2]) if len(argv) > 2 else SPLITS
    run = run_folder(argv, "half-batches-", "[feed]\nequal_throughput = false\n")
    started = time.perf_counter()
    config, _, results = per_batch(run, one_batch, splits)
    lines = []
    for chute in config.chutes:
        whole = np.array([w[:, -1] for w, _, _ in results[chute.name]])
        half = np.array([h[:, -1] for _, h, _ in results[chute.name]])
        grains = "/".join(str(c) for c in sorted({n for _, _, n in results[chute.name]}))
        print(f"{chute.name}: {whole.shape[0]} batches of {grains} grains, last frame: the default "
              f"model {mean_se(whole[:, 0])} whole, {mean_se(half[:, 0])} halved; the "
              f"constant density {mean_se(whole[:, 1])} whole, {mean_se(half[:, 1])} "
              "halved")  # fmt: skip
        lines += [f"whole_batch_l1_{chute.name}={whole[:, 0].mean():.4f}",
                  f"half_batch_l1_{chute.name}={half[:, 0].mean():.4f}",
                  f"half_batch_ratio_{chute.name}={half[:, 0].mean() / whole[:, 0].mean():.3f}",
                  f"whole_batch_baseline_{chute.name}={whole[:, 1].mean():.4f}",
                  f"half_batch_baseline_{chute.name}={half[:, 1].mean():.4f}"]  # fmt: skip
    print(f"({time.perf_counter() - started:.0f} s)")
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
