"""Wall time of one simulated second of a continuous feed of 10^4 disks per second.

The scene: a straight chute 0.3 m wide and 1 m long at 60 degrees, 1 mm disks fed
continuously at 10^4 grains/s (inlet speed 0.5 m/s, so that the feed line can take
the rate) for the whole simulated time; the run is :func:`sandbox.model.run.simulate_chute`
with everything on but trajectories. A chute runs in one process: a 2-core machine
runs two such chutes (or sweep points) at this speed side by side.

Prints the grains that entered, exited and were on the chute at the end, then the
headline figure as a NAME=VALUE line: ``wall_s_per_sim_s_10k_feed`` (wall seconds per
simulated second, disks). The same feed of rice polygons (6 x 2.5 mm, 5 mm places,
inlet at 1.5 m/s) is reported on the line before it.

Run: python benchmarks/sandbox_scale.py [SIM_SECONDS]
"""

from __future__ import annotations

import sys
import time

import numpy as np

from sandbox import config as cfgmod
from sandbox.model.run import simulate_chute


def run(sim_s: float, rice: bool) -> float:
    """Wall seconds per simulated second of the feed, disks or rice."""
    grains = {"shape": "rice", "density_kg_m3": 1036.0, "thickness_m": 2.5e-3} if rice else {}
    feed = {"kind": "continuous", "rate_grains_s": 1e4, "v_mean_m_s": 1.5 if rice else 0.5}
    if rice:  # 5 mm places, 4 mm down: the line takes 1.5e4 grains/s at 1.5 m/s
        feed.update(spacing_m=5e-3, spawn_y_m=4e-3)
    cfg = cfgmod.from_dict(
        {
            "name": "scale",
            "snapshot_times_s": [],
            "trajectory_interval_s": 0.0,
            "physics": {"t_max_s": sim_s},
            "grains": grains,
            "feed": feed,
            "chutes": [{"kind": "straight", "width_m": 0.3, "length_m": 1.0}],
        }
    )
    start = time.perf_counter()
    r = simulate_chute(cfg, cfg.chutes[0], np.random.default_rng(1))
    wall = time.perf_counter() - start
    print(
        f"{'rice' if rice else 'disks'}, {sim_s:g} simulated s: {r.entered} grains entered, "
        f"{r.exited} exited, {r.remaining} on the chute at the end, {r.escaped} escaped; "
        f"{wall:.1f} s wall"
    )
    return wall / r.t_end_s


def main(sim_s: float = 1.0) -> None:
    disks = run(sim_s, rice=False)
    rice = run(sim_s, rice=True)
    print(f"rice: {rice:.3f} wall s per simulated s")
    print(f"wall_s_per_sim_s_10k_feed={disks:.3f}")


if __name__ == "__main__":
    main(float(sys.argv[1]) if len(sys.argv) > 1 else 1.0)
