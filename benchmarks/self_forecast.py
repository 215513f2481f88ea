"""The simulation's own forecast of each batch, and how often batches meet: what any model
of one batch followed from tau0 can do at best (README, *Simulation against the
continuum model*; docs/theory.md §9.9).

For a run folder (by default the default experiment, run into a temporary folder), per
chute, every batch with two frames after tau0 = 0.04 s (as ``chute compare`` takes
them) is restarted alone in pymunk from its grains at tau0, with the run's physics,
walls and grains, at a fixed step, and its profiles per unit xi at the run's frames
are compared with the run's own as ``chute compare`` compares a model (L1 per grain,
mean over batches, at the last frame all batches share):

- ``restart``: one restart at a fixed 5 us step from the grains as recorded;
- ``forecast``: the mean profile of MEMBERS restarts at a fixed 10 us step, each from
  the grains moved by normal noise of sd ``f d`` in x and y (the ``forecast`` rule's
  starts, ``f = physics.overlap_fraction``).

And ``meet``: the grains of a batch that are within 1.2 d of another batch's grain at
some recorded frame up to that last frame (mean per batch; ``batches_meet_grains`` in
``compare.json``): collisions that no model of one batch has.

Prints a line per chute, then NAME=VALUE lines: ``self_restart_l1_<chute>``,
``self_forecast_l1_<chute>``, ``batches_meet_grains_<chute>``.

Run: python benchmarks/self_forecast.py [RUN_DIR] [MEMBERS]
"""

from __future__ import annotations

import sys
import time
from typing import Any

import numpy as np
from _batches import per_batch, run_folder

from sandbox.compare.batches import batches_meet
from sandbox.compare.kinetic import l1_xi, moved_start, xi_profile
from sandbox.compare.settings import CompareSettings
from sandbox.geometry import Chute
from sandbox.model import world

Array = Any
MEMBERS = 8
RESTART_DT_S = 5e-6
MEMBER_DT_S = 1e-5


def restart(
    g: dict[str, Array], taus: list[float], chute: Chute, config: Any, dt: float
) -> list[dict[str, Array]]:
    """The grains ``g`` at ``taus[0]`` alone on the chute, in pymunk at a fixed ``dt``:
    their places at each of ``taus``."""
    space = world.make_space(config.physics, config.mixture, g["x"].size)
    world.add_walls(space, chute, config.mixture)
    grain = config.mixture.types[0]
    bodies = [
        world.add_grain(space, grain, float(x), float(y), float(u), float(v))[0]
        for x, y, u, v in zip(g["x"], g["y"], g["vx"], g["vy"], strict=True)
    ]
    t, out = taus[0], []
    for target in taus:
        while target - t > 1e-12:
            h = min(dt, target - t)
            world.set_step(space, h)
            space.step(h)
            t += h
        out.append(
            {
                "x": np.array([b.position.x for b in bodies]),
                "y": np.array([b.position.y for b in bodies]),
            }
        )
    return out


def one_batch(args: tuple[Any, ...]) -> tuple[Array, Array]:
    """One batch's distance per frame: the single restart's and the members' mean's."""
    bg, k0, n_t, chute, config, members, cells, kernel_m = args
    g0 = bg.frames[k0]
    taus = [float(t) for t in bg.tau[k0 : k0 + n_t]]
    sim = np.array([xi_profile(bg.frames[k0 + m], chute, cells, kernel_m) for m in range(n_t)])

    def profiles(states: list[dict[str, Array]]) -> Array:
        return np.array([xi_profile(s, chute, cells, kernel_m) for s in states])

    single = profiles(restart(g0, taus, chute, config, RESTART_DT_S))
    mean = np.zeros_like(single)
    for m in range(members):
        g = moved_start(g0, config, bg.batch, m)
        mean += profiles(restart(g, taus, chute, config, MEMBER_DT_S)) / members
    n = g0["x"].size
    return l1_xi(single, sim, n), l1_xi(mean, sim, n)


def main(argv: list[str]) -> int:
    members = int(argv[2]) if len(argv) > 2 else MEMBERS
    run = run_folder(argv, "self-forecast-")
    settings, started = CompareSettings(), time.perf_counter()
    config, traj, results = per_batch(run, one_batch, members, settings.cells, settings.width_m)
    meets = {c.name: batches_meet(traj[c.name], config, settings.tau0_s) for c in config.chutes}
    lines = []
    for chute in config.chutes:
        mine = results[chute.name]
        single = np.mean([a[-1] for a, _ in mine])
        mean = np.mean([b[-1] for _, b in mine])
        print(f"{chute.name}: {len(mine)} batches, last frame: one restart at "
              f"{RESTART_DT_S * 1e6:g} us {single:.3f}, the mean of {members} moved "
              f"restarts {mean:.3f}; {meets[chute.name]:.1f} grains a batch met another "
              "batch's")  # fmt: skip
        lines += [f"self_restart_l1_{chute.name}={single:.4f}",
                  f"self_forecast_l1_{chute.name}={mean:.4f}",
                  f"batches_meet_grains_{chute.name}={meets[chute.name]:.2f}"]  # fmt: skip
    print(f"({time.perf_counter() - started:.0f} s)")
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
