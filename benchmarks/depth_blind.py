"""How close to one batch a model can come that does not know which grain is at which
depth (README, *Simulation against the continuum model*; docs/theory.md §9.10).

The kinetic equation for f(x, u, t) knows each grain's place and speed across the chute,
and of the depths only how far they spread (``P(t)``). What that leaves unknown is who
meets whom. This script measures what it costs. Per batch ``chute compare`` takes, it
runs MEMBERS hard-disk gases (the ``disks`` rule, which follows the simulation to
L1 ~0.001 on the straight chute from the batch's own start), each from the batch's
grains at tau0 with every grain's x and vx kept and the depths and down-chute speeds
(y, vy) dealt out among the grains again at random, no two closer than a diameter
(``sandbox.compare.kinetic.depth_blind_start``, seeded by the batch's and the member's numbers).
Their pointwise median is the L1-best guess from what such a model knows: L1 is least
for the median at each place. Their mean is printed beside it. Scored against the batch
as ``chute compare`` scores a model (L1 per grain, last frame all batches share), with
the default model and the single gas from the batch's own depths on the same batches.

Both guesses improve as members are added: the script prints them at 4, 8, ... MEMBERS
and the extrapolation ``2 L(M) - L(M // 2)`` (if the excess falls as 1/M; where it falls
as 1/sqrt(M), the floor is lower).

On the straight chute (walls the same at every depth) the default model's information is
a part of this: the floor bounds it. On the other chutes the walls depend on depth, which
the default model keeps per grain, so the floor there is a guide, not a bound.

Prints a table per chute, then NAME=VALUE lines: ``depth_blind_l1_<chute>`` (the median
at MEMBERS), ``depth_blind_mean_l1_<chute>``, ``depth_blind_l1_extrapolated_<chute>``,
``default_l1_<chute>``, ``default_above_depth_blind_<chute>`` (the default model's L1
less the median's, batch by batch, mean) and ``own_depths_l1_<chute>`` (the gas from the
batch's own start).

Run: python benchmarks/depth_blind.py [RUN_DIR] [MEMBERS]
"""

from __future__ import annotations

import math
import sys
import time
from typing import Any

import numpy as np
from _batches import mean_se, per_batch, run_folder

from sandbox.compare.batches import BatchGrains
from sandbox.compare.kinetic import (
    depth_blind_start,
    l1_xi,
    particle_prediction,
    xi_profile,
)
from sandbox.compare.settings import CompareSettings

Array = Any
MEMBERS = 32


def counts(members: int) -> list[int]:
    """The member counts the guesses are read at: ``members`` halved down to 4 (or to
    ``members`` alone if it is below 8), ascending."""
    out = [members]
    while out[0] // 2 >= 4:
        out.insert(0, out[0] // 2)
    return out


def one_batch(args: tuple[Any, ...]) -> dict[str, Array]:
    """One batch's L1 / grains per frame: the median and the mean of the first M
    depth-blind gases for each M of :func:`counts`, the default model, the own-depth
    gas."""
    bg, k0, n_t, chute, config, members = args
    s = CompareSettings()
    taus = bg.tau[k0 : k0 + n_t]
    sim = np.array([xi_profile(bg.frames[k0 + m], chute, s.cells, s.width_m) for m in range(n_t)])

    def score(profile: Array) -> Array:
        return l1_xi(profile, sim, bg.count)

    def gas(b: BatchGrains) -> Array:
        return particle_prediction(b, k0, taus, chute, config, s.cells, s.width_m, "disks")

    gases = []
    for m in range(members):
        start = depth_blind_start(bg.frames[k0], config.grains.diameter_m, bg.batch, m)
        gases.append(gas(bg.with_frame(k0, start)))
    g = np.array(gases)
    out = {"default": score(particle_prediction(bg, k0, taus, chute, config, s.cells,
                                                s.width_m)),
           "own": score(gas(bg))}  # fmt: skip
    for m in counts(members):
        out[f"median{m}"] = score(np.median(g[:m], axis=0))
        out[f"mean{m}"] = score(g[:m].mean(axis=0))
    return out


def main(argv: list[str]) -> int:
    text = argv[2] if len(argv) > 2 else str(MEMBERS)
    if not text.isdigit() or int(text) < 4:
        print(f"MEMBERS = {text!r} is not allowed: a whole number >= 4")
        return 2
    members = int(text)
    run = run_folder(argv, "depth-blind-")
    started = time.perf_counter()
    config, _, results = per_batch(run, one_batch, members)
    ms, lines = counts(members), []
    for chute in config.chutes:
        rows = results[chute.name]

        def last(key: str, rows: list[dict[str, Array]] = rows) -> Array:
            return np.array([r[key][-1] for r in rows])

        print(f"{chute.name}: {len(rows)} batches, last frame, L1 / grains: the default "
              f"model {mean_se(last('default'))}, the gas from the batch's own depths "
              f"{mean_se(last('own'))}; depth-blind gases:")  # fmt: skip
        print("   members   median   mean")
        for m in ms:
            print(f"   {m:7d}   {last(f'median{m}').mean():.3f}    {last(f'mean{m}').mean():.3f}")
        top = last(f"median{ms[-1]}").mean()
        extrapolated = 2.0 * top - last(f"median{ms[-2]}").mean() if len(ms) > 1 else math.nan
        above = last("default") - last(f"median{ms[-1]}")
        print(f"   median extrapolated (excess as 1/M): {extrapolated:.3f}; the default model "
              f"above the median, batch by batch: {mean_se(above)}")  # fmt: skip
        lines += [f"depth_blind_l1_{chute.name}={top:.4f}",
                  f"depth_blind_mean_l1_{chute.name}={last(f'mean{ms[-1]}').mean():.4f}",
                  f"depth_blind_l1_extrapolated_{chute.name}={extrapolated:.4f}",
                  f"default_l1_{chute.name}={last('default').mean():.4f}",
                  f"default_above_depth_blind_{chute.name}={above.mean():.4f}",
                  f"own_depths_l1_{chute.name}={last('own').mean():.4f}"]  # fmt: skip
    print(f"({time.perf_counter() - started:.0f} s)")
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
