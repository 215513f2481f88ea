"""What ``chute optimize`` costs and whether it finds the known answer.

1. The taper example (``examples/optimize_taper.toml``) on 2 workers: the search alone
   (``--no-validate``) gives ``optimize_trials_per_hour``; the same command again
   continues it with the check on fresh seeds, and the two together are
   ``optimize_wall_s``, end to end.
2. Validation case 2: in that study the feed rate is the same for every design, so
   the widest outlet spreads the grains most; ``optimize_found_optimum`` is 1 when the
   best design's outlet is within a fifth of the range of the widest the bounds allow
   (``optimize_best_outlet_m`` is printed too).
3. The replicates' spread: ``optimize_replicate_sd`` is the standard deviation of the
   base design's yield loss over the fresh seeds, ``optimize_effect_range`` the range
   of the trials' mean yield losses; the study's 3 replicates put a design's standard
   error at sd / sqrt(3), which must be far below the range for the search to see it.
4. ``optimize_parallel_speedup``: the taper example cut to 8 designs (its 3 replicates,
   no check) with 2 workers against 1, the same trials; repeats interleaved, the median
   ratio. What does not run in parallel (starting, opening the study, the page at the
   end: a few seconds) is in both.

Prints NAME=VALUE lines.

Run: python benchmarks/optimize_speed.py [REPEATS]
"""

from __future__ import annotations

import csv
import json
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
EXAMPLE = ROOT / "examples" / "optimize_taper.toml"


def optimize(study: Path, out: Path, workers: int, *extra: str) -> float:
    start = time.perf_counter()
    subprocess.run([sys.executable, "-m", "sandbox", "optimize", str(study), "--out", str(out),
                    "--workers", str(workers), "--quiet", *extra], check=True,
                   stdout=subprocess.DEVNULL)  # fmt: skip
    return time.perf_counter() - start


def small_study(tmp: Path) -> Path:
    text = EXAMPLE.read_text()
    text = text.replace("trials = 20", "trials = 8")
    path = tmp / "small.toml"
    path.write_text(text)
    return path


def main(repeats: int = 3) -> None:
    with tempfile.TemporaryDirectory() as tmp_s:
        tmp = Path(tmp_s)
        search = optimize(EXAMPLE, tmp / "taper", 2, "--no-validate")  # the search alone
        wall = search + optimize(EXAMPLE, tmp / "taper", 2)  # continued: the check on top
        rows = list(csv.DictReader((tmp / "taper" / "trials.csv").open()))
        check = json.loads((tmp / "taper" / "validation.json").read_text())
        best = min((r for r in rows if r["feasible"] == "true"),
                   key=lambda r: float(r["yield_loss_mean"]))  # fmt: skip
        outlet = float(best["chutes.tapered.outlet_width_m"])
        lo, hi = 0.03, 0.079
        found = int(outlet >= hi - 0.2 * (hi - lo))
        base = check["designs"][0]["scores"]["yield_loss"]
        means = [float(r["yield_loss_mean"]) for r in rows if r["yield_loss_mean"]]
        base_vals = _base_values(tmp / "taper", check)
        pair = f"base {base['base_mean']:.4f} -> {base['design_mean']:.4f}"
        print(f"taper example: {wall:.0f} s end to end, {len(rows)} trials, best outlet "
              f"{outlet:.4f} m, {pair}")  # fmt: skip
        small = small_study(tmp)
        one, two = [], []
        for k in range(repeats):  # interleaved
            one.append(optimize(small, tmp / f"one{k}", 1, "--no-validate"))
            two.append(optimize(small, tmp / f"two{k}", 2, "--no-validate"))
            same = (tmp / f"one{k}" / "trials.csv").read_text() == (
                tmp / f"two{k}" / "trials.csv").read_text()  # fmt: skip
            print(f"repeat {k}: 1 worker {one[-1]:.1f} s, 2 workers {two[-1]:.1f} s, "
                  f"same trials: {same}")  # fmt: skip
            if not same:
                raise SystemExit("1 and 2 workers gave different trials")
    speedup = statistics.median(a / b for a, b in zip(one, two, strict=True))
    print(f"optimize_wall_s={wall:.1f}")
    print(f"optimize_trials_per_hour={len(rows) / (search / 3600):.1f}")
    print(f"optimize_found_optimum={found}")
    print(f"optimize_best_outlet_m={outlet:.4f}")
    print(f"optimize_replicate_sd={statistics.stdev(base_vals):.5f}")
    print(f"optimize_effect_range={max(means) - min(means):.5f}")
    print(f"optimize_parallel_speedup={speedup:.2f}")


def _base_values(folder: Path, check: dict) -> list[float]:  # type: ignore[type-arg]
    out = []
    for rel in check["base_folders"]:
        summary = json.loads((folder / rel / "summary.json").read_text())
        out.append(float(summary["chutes"]["tapered"]["scores"]["yield_loss"]))
    return out


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 3)
