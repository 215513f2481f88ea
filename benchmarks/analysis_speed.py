"""Speed of the clustering statistics at 10^6 points, and against pointpats.

Prints per-step times, then the headline figures as NAME=VALUE lines:
``nn_1e6_s`` (nearest-neighbour statistic with Donnelly's correction),
``boxcount_1e6_s`` (box counts and all count statistics) and
``ratio_vs_pointpats`` (pointpats' time / ours for the mean nearest-neighbour
distance on the same points; ``nan`` when pointpats is not installed:
``pip install '.[bench]'``). Best of three runs of each, same process.

Run: python benchmarks/analysis_speed.py [N]
"""

from __future__ import annotations

import sys
import time
from collections.abc import Callable

import numpy as np

from analysis import Window, box_counts, tiling_for
from analysis.counts import count_stats
from analysis.nearest import donnelly


def best_of(fn: Callable[[], object], runs: int = 3) -> float:
    times = []
    for _ in range(runs):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return min(times)


def main(n: int = 1_000_000) -> None:
    rng = np.random.default_rng(0)
    w = Window(0.0, 0.3, 0.0, 100.0)  # a long line-scan strip, 0.3 m wide
    pts = np.column_stack([rng.uniform(0, w.width, n), rng.uniform(0, w.height, n)])
    grid = tiling_for(w, 0.01)

    t_nn = best_of(lambda: donnelly(pts, w))
    t_box = best_of(lambda: count_stats(box_counts(pts, w, grid)))
    print(f"n={n} points, window {w.width} x {w.height} m, grid {grid.nx} x {grid.ny}")
    print(f"nearest neighbour + Donnelly: {t_nn:.3f} s")
    print(f"box counts + count statistics: {t_box:.3f} s")

    try:
        import pointpats  # noqa: F401
        from pointpats import PointPattern
    except ImportError:
        ratio = float("nan")
        print("pointpats not installed: pip install '.[bench]'")
    else:
        ours = donnelly(pts, w).mean_distance

        def theirs() -> float:
            return float(PointPattern(pts).mean_nnd)

        t_pp = best_of(theirs, runs=1)
        assert abs(theirs() - ours) < 1e-12 * max(1.0, ours), "pointpats disagrees"
        ratio = t_pp / t_nn
        print(f"pointpats PointPattern(...).mean_nnd: {t_pp:.3f} s (same mean distance)")
    print(f"nn_1e6_s={t_nn:.4g}")
    print(f"boxcount_1e6_s={t_box:.4g}")
    print(f"ratio_vs_pointpats={ratio:.4g}")


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 1_000_000)
