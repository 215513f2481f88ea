"""Grain-steps per second of the sandbox, and the cost of everything around space.step.

The scene: ``n`` disks of 1 mm released in 20 batch lines (2 mm apart, 16 ms between
lines) down a straight chute 1 m long, whose width holds ``n / 20`` per line, for
``T`` simulated seconds. Two runs of the same scene in this process:

- *full*: :func:`sandbox.model.run.simulate_chute`, everything a run does (feed, the
  restitution handlers, batch reads, exit records with interpolated crossings,
  invariants), with trajectories off;
- *bare*: the same releases (same positions and velocities) and ``space.step`` only.

A grain-step is one grain advanced one step: the full run's are counted from its
records (each grain from its release to its exit, or to the end), the bare loop's
from the releases (in 0.25 s no grain reaches the exit of the 1 m chute, so both
loops hold the same grains throughout). The faster of two runs of each, alternated,
is kept. Prints both rates per size, then the headline figures as
NAME=VALUE lines: ``overhead_ratio`` (full / bare grain-steps per second, at 10^4
disks; 1 means no overhead) and ``grain_steps_per_s_10k_disks`` (full run).
The same for rice polygons (30 solver iterations) follows the disks.

Run: python benchmarks/sandbox_throughput.py [T_SECONDS]
"""

from __future__ import annotations

import dataclasses
import sys
import time

import numpy as np

from sandbox.config import ExperimentConfig, FeedConfig, GrainConfig, PhysicsConfig
from sandbox.config.feedline import line_x
from sandbox.geometry import StraightChute
from sandbox.model import world
from sandbox.model.feed import batch_velocities
from sandbox.model.run import simulate_chute

BATCHES = 20


def scene(n: int, t_max: float, rice: bool = False) -> ExperimentConfig:
    """Disks 2 mm apart in lines 16 ms apart, or rice (6 x 2.5 mm, along the chute)
    5 mm apart in lines 45 ms apart."""
    per_line = n // BATCHES
    spacing, delay = (5e-3, 0.045) if rice else (2e-3, 0.016)
    chute = StraightChute(name="bench", width_m=spacing * per_line + 1e-3, length_m=1.0)
    grains = (
        GrainConfig(shape="rice", density_kg_m3=1036.0, thickness_m=2.5e-3)
        if rice
        else GrainConfig()
    )
    return dataclasses.replace(
        ExperimentConfig(),
        name="bench",
        snapshot_times_s=(),
        trajectory_interval_s=0.0,
        # a fixed step: the loop's overhead over space.step at the same steps
        physics=dataclasses.replace(PhysicsConfig(), t_max_s=t_max, dt_s=2e-5),
        grains=grains,
        feed=dataclasses.replace(
            FeedConfig(), batches=BATCHES, delay_s=delay, spacing_m=spacing, spawn_y_m=4e-3
        ),
        chutes=(chute,),
    )


def full(cfg: ExperimentConfig) -> tuple[float, float]:
    """(grain-steps, wall seconds) of a full run."""
    start = time.perf_counter()
    r = simulate_chute(cfg, cfg.chutes[0], np.random.default_rng(1))
    wall = time.perf_counter() - start
    # each grain from its batch's release to its exit, or to the end of the run
    line = line_x(cfg.chutes[0], cfg.feed).size
    end = np.full(r.entered, r.t_end_s)
    end[r.exits["grain_id"].astype(int)] = r.exits["t"]
    release = (np.arange(r.entered) // line) * cfg.feed.delay_s
    return float(np.sum(end - release) / cfg.physics.dt_s), wall


def bare(cfg: ExperimentConfig) -> tuple[float, float]:
    """(grain-steps, wall seconds) of space.step alone on the same releases."""
    ph, gr, fd = cfg.physics, cfg.grains, cfg.feed
    chute = cfg.chutes[0]
    xs = line_x(chute, fd)
    space = world.make_space(ph, gr, n_grains_hint=fd.batches * xs.size)
    world.add_walls(space, chute, gr)
    rng = np.random.default_rng(1)
    dt = ph.dt_s
    steps = int(round(ph.t_max_s / dt))
    release = {int(round(k * fd.delay_s / dt)): k for k in range(fd.batches)}
    present = 0
    grain_steps = 0.0
    start = time.perf_counter()
    for step in range(steps):
        if step in release:
            u, v = batch_velocities(rng, xs.size, fd, xs - xs[0])
            for x0, u0, v0 in zip(xs, u, v, strict=True):
                world.add_grain(
                    space, gr, float(x0), fd.spawn_y_m, float(u0), float(v0), 1.0, 0.5 * np.pi
                )
            present += xs.size
        space.step(dt)
        grain_steps += present
    return grain_steps, time.perf_counter() - start


def main(t_max: float = 0.25) -> None:
    rates = {}
    for n, rice in [(n, r) for r in (False, True) for n in (1_000, 3_000, 10_000)]:
        cfg = scene(n, t_max, rice)
        # alternate and keep the faster of two of each: the machines are shared
        runs_b, runs_f = [], []
        for _ in range(2):
            runs_b.append(bare(cfg))
            runs_f.append(full(cfg))
        gs_b, w_b = min(runs_b, key=lambda r: r[1])
        gs_f, w_f = min(runs_f, key=lambda r: r[1])
        rates[n, rice] = (gs_f / w_f, gs_b / w_b)
        what = "rice grains" if rice else "disks"
        print(
            f"{n:>6} {what}: full run {gs_f / w_f:.3e} grain-steps/s ({w_f:.1f} s), "
            f"bare space.step {gs_b / w_b:.3e} ({w_b:.1f} s), ratio {gs_f / w_f / (gs_b / w_b):.3f}"
        )
    full_10k, bare_10k = rates[10_000, False]
    print(f"overhead_ratio={full_10k / bare_10k:.3f}")
    print(f"grain_steps_per_s_10k_disks={full_10k:.4g}")


if __name__ == "__main__":
    main(float(sys.argv[1]) if len(sys.argv) > 1 else 0.25)
