"""Parallel speed-up of ``chute sweep`` for a sweep of equal runs.

The same sweep (``RUNS`` seed replicates of one small experiment, so every run
costs the same) is run twice into fresh folders in this process: serially
(``workers=1``, in this process) and in a process pool of one worker per core.
Both include everything a sweep does (simulation, scoring, images, the table);
the pool also pays for starting its processes. The run folders are checked to
hold identical exit records.

Prints both wall times, then the headline figures as NAME=VALUE lines:
``speedup`` (serial wall / parallel wall) and ``workers``.

Run: python benchmarks/sweep_speedup.py [RUNS]
"""

from __future__ import annotations

import os
import sys
import tempfile
import time
from pathlib import Path

from sandbox.app import sweep as sw

BASE = {
    "name": "speedup",
    "snapshot_times_s": [0.2],
    "trajectory_interval_s": 0.0,
    "feed": {"batches": 16},
    "score": {"frames": 8, "box_m": 0.005},
    "chutes": [{"kind": "straight", "width_m": 0.1, "length_m": 1.0}],
}


def timed(spec: sw.Sweep, out: Path, workers: int) -> float:
    start = time.perf_counter()
    done = sw.run_sweep(spec, out, workers=workers, progress=False)
    wall = time.perf_counter() - start
    if done.complete != done.total:
        raise SystemExit(f"{done.total - done.complete} runs did not complete in {out}")
    return wall


def exits(out: Path) -> dict[str, bytes]:
    return {d.name: (d / "exits.csv").read_bytes() for d in (out / "runs").iterdir()}


def main(runs: int | None = None) -> None:
    workers = os.cpu_count() or 1
    runs = runs or 2 * workers
    spec = sw.from_dict({"name": "speedup", "base": BASE, "replicates": runs})
    with tempfile.TemporaryDirectory() as tmp:
        serial = timed(spec, Path(tmp) / "serial", 1)
        print(f"serial:   {runs} runs in {serial:.2f} s ({serial / runs:.2f} s per run)")
        parallel = timed(spec, Path(tmp) / "parallel", workers)
        print(f"parallel: {runs} runs in {parallel:.2f} s on {workers} workers")
        same = exits(Path(tmp) / "serial") == exits(Path(tmp) / "parallel")
        print(f"identical exit records: {same}")
        if not same:
            raise SystemExit("serial and parallel sweeps differ")
    print(f"speedup={serial / parallel:.3f}")
    print(f"workers={workers}")


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else None)
