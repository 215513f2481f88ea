"""Wall time of one simulated second of a continuous feed of 10^4 disks per second, with
the adaptive step and the old fixed 20 us step, and the cost against the grains on the
chute.

The scene: a straight chute 0.3 m wide and 1 m long at 60 degrees, 1 mm disks fed
continuously at 10^4 grains/s (inlet speed 0.5 m/s, so that the feed line can take
the rate) for the whole simulated time; the run is :func:`sandbox.model.run.simulate_chute`
with everything on but trajectories. A chute runs in one process: a 2-core machine
runs two such chutes (or sweep points) at this speed side by side. The adaptive and
the fixed runs alternate, REPEATS times, and the medians are reported (a shared
machine is noisy; the ratio is read within one run).

Cost against size: the same feed on chutes as wide as it takes to hold about 10^3,
3x10^3, 10^4 and 3x10^4 grains once full (the rate scaled with the width), timed over
the simulated time after the first grains reached the exit (from progress reports),
adaptive step; ``scale_exponent`` is the least-squares slope of log(wall per simulated
second) against log(grains on the chute): 1 is linear.

Prints the grains that entered, exited and were on the chute, then NAME=VALUE lines:
``wall_s_per_sim_s_10k_feed`` (adaptive step, the default),
``wall_s_per_sim_s_10k_feed_fixed_20us``, ``adaptive_speedup`` (fixed over adaptive),
``wall_s_per_sim_s_rice`` (the same feed of rice polygons, 6 x 2.5 mm, 5 mm places,
inlet at 1.5 m/s, adaptive),
``wall_s_per_sim_s_<N>_grains`` and ``scale_exponent``.

Run: python benchmarks/sandbox_scale.py [SIM_SECONDS] [REPEATS] [--no-scale]
"""

from __future__ import annotations

import math
import sys
import time

import numpy as np

from sandbox import config as cfgmod
from sandbox.model.records import Progress
from sandbox.model.run import simulate_chute

TRANSIT_S = 0.45
"""About the time a grain takes from the feed line (0.5 m/s) to the exit of 1 m."""
SIZES = (1_000, 3_000, 10_000, 30_000)


def config(
    sim_s: float, rice: bool = False, dt_s: float = 0.0, rate: float = 1e4, width: float = 0.3
) -> cfgmod.ExperimentConfig:
    grains = {"shape": "rice", "density_kg_m3": 1036.0, "thickness_m": 2.5e-3} if rice else {}
    feed = {"kind": "continuous", "rate_grains_s": rate, "v_mean_m_s": 1.5 if rice else 0.5}
    if rice:  # 5 mm places, 4 mm down: the line takes 1.5e4 grains/s at 1.5 m/s
        feed.update(spacing_m=5e-3, spawn_y_m=4e-3)
    return cfgmod.from_dict(
        {
            "name": "scale",
            "snapshot_times_s": [],
            "trajectory_interval_s": 0.0,
            "physics": {"t_max_s": sim_s, "dt_s": dt_s},
            "grains": grains,
            "feed": feed,
            "chutes": [{"kind": "straight", "width_m": width, "length_m": 1.0}],
        }
    )


def run(cfg: cfgmod.ExperimentConfig, label: str) -> float:
    """Wall seconds per simulated second of the whole run."""
    start = time.perf_counter()
    r = simulate_chute(cfg, cfg.chutes[0], np.random.default_rng(1))
    wall = time.perf_counter() - start
    inv = r.invariants
    steps = f"{r.steps} steps, mean {r.t_end_s / r.steps * 1e6:.1f} us"
    print(
        f"{label}, {r.t_end_s:g} simulated s: {r.entered} grains entered, {r.exited} exited, "
        f"{r.remaining} on the chute at the end, {r.escaped} escaped; {steps}; "
        f"max overlap {inv['max_overlap_fraction']:.4f} d; {wall:.1f} s wall"
    )
    return wall / r.t_end_s


def steady(grains: int, sim_s: float) -> tuple[float, float]:
    """Wall seconds per simulated second once the chute is full, and the mean number of
    grains on it then, for a feed that holds about ``grains`` on the chute."""
    rate = grains / TRANSIT_S
    width = 0.3 * rate / 1e4
    cfg = config(TRANSIT_S + sim_s, rate=rate, width=width)
    seen: list[tuple[float, float, int]] = []

    def progress(p: Progress) -> None:
        seen.append((time.perf_counter(), p.t_s, p.entered - p.exited))

    simulate_chute(cfg, cfg.chutes[0], np.random.default_rng(1), progress, 0.5)
    full = [s for s in seen if s[1] >= TRANSIT_S]
    if len(full) < 2:
        raise SystemExit(f"{grains} grains: too few progress reports after the chute filled")
    wall = (full[-1][0] - full[0][0]) / (full[-1][1] - full[0][1])
    on = float(np.mean([s[2] for s in full]))
    print(f"about {grains} grains: {on:.0f} on the chute, chute {width:.2f} m wide, {wall:.2f} s/s")
    return wall, on


def main(sim_s: float = 1.0, repeats: int = 1, scale: bool = True) -> None:
    adaptive, fixed = [], []
    for _ in range(repeats):
        adaptive.append(run(config(sim_s), "disks, adaptive step"))
        fixed.append(run(config(sim_s, dt_s=2e-5), "disks, fixed 20 us"))
    rice = run(config(sim_s, rice=True), "rice, adaptive step")
    a, f = float(np.median(adaptive)), float(np.median(fixed))
    sizes: list[tuple[int, float, float]] = []
    if scale:
        for n in SIZES:
            wall, on = steady(n, 0.25)
            sizes.append((n, wall, on))
    print(f"wall_s_per_sim_s_10k_feed_fixed_20us={f:.3f}")
    print(f"adaptive_speedup={f / a:.3f}")
    print(f"wall_s_per_sim_s_rice={rice:.3f}")
    if sizes:
        for n, wall, _ in sizes:
            print(f"wall_s_per_sim_s_{n}_grains={wall:.3f}")
        x = np.log([on for _, _, on in sizes])
        y = np.log([wall for _, wall, _ in sizes])
        slope = float(np.polyfit(x, y, 1)[0])
        print(f"scale_exponent={slope:.3f}" if math.isfinite(slope) else "scale_exponent=nan")
    print(f"wall_s_per_sim_s_10k_feed={a:.3f}")


if __name__ == "__main__":
    args = [a for a in sys.argv[1:] if not a.startswith("--")]
    main(
        float(args[0]) if args else 1.0,
        int(args[1]) if len(args) > 1 else 1,
        "--no-scale" not in sys.argv,
    )
