"""The cost of ``chute compare`` on the default run, with the class model's compiled
loops (``continuum.kinetic.compiled``, where numba is installed) and without them.

Issue 18 asks that ``chute compare`` on the default run stay under a minute on two
cores. Each repeat runs the command twice in fresh processes, on the numpy path
(``CHUTE_NO_JIT=1``) and on the compiled one, in alternating order (the machine's
speed drifts: the two sides see the same drift), each into its own copy of the run
folder; the medians are reported. The two ``compare.json`` are checked to be equal
leaf for leaf: the compiled loops repeat the numpy path's arithmetic.

Prints each timing, then NAME=VALUE lines: ``compare_wall_s`` (the path a plain
``chute compare`` takes here), ``compare_wall_s_numpy``, ``compare_wall_s_numba``,
``compare_jit_speedup`` (numpy / numba), ``compare_paths_equal`` (1 or 0) and
``compare_path`` (numba or numpy).

Run: python benchmarks/compare_speed.py [RUN_DIR] [REPEATS=3]
(without RUN_DIR the default experiment is run first, into a temporary folder)
"""

from __future__ import annotations

import json
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from _batches import run_folder

from continuum.kinetic import compiled as kinetic_jit


def timed(run: Path, folder: Path, numpy_only: bool) -> tuple[float, str]:
    """Wall seconds of ``chute compare`` on a copy of ``run`` in ``folder``, and its
    ``compare.json`` as canonical text."""
    copy = folder / ("numpy" if numpy_only else "numba")
    shutil.rmtree(copy, ignore_errors=True)
    shutil.copytree(run, copy, ignore=shutil.ignore_patterns("compare*"))
    env = {**os.environ, "CHUTE_NO_JIT": "1" if numpy_only else "0"}
    cmd = [sys.executable, "-m", "sandbox", "compare", str(copy)]
    start = time.perf_counter()
    subprocess.run(cmd, env=env, check=True, stdout=subprocess.DEVNULL)
    wall = time.perf_counter() - start
    saved = json.loads((copy / "compare.json").read_text())
    return wall, json.dumps(saved, sort_keys=True)  # NaN as "NaN": equal where both are


def main(argv: list[str]) -> None:
    if len(argv) > 3 or (len(argv) == 3 and not argv[2].isdigit()) or argv[2:] == ["0"]:
        raise SystemExit("usage: python benchmarks/compare_speed.py [RUN_DIR] [REPEATS >= 1]")
    repeats = int(argv[2]) if len(argv) == 3 else 3
    run = run_folder(argv[:2], "compare-speed-")
    compiled = kinetic_jit.enabled()
    walls: dict[bool, list[float]] = {True: [], False: []}
    equal = True
    with tempfile.TemporaryDirectory() as tmp:
        for i in range(repeats):
            sides = ((True, False) if i % 2 == 0 else (False, True)) if compiled else (True,)
            got = {}
            for numpy_only in sides:
                wall, got[numpy_only] = timed(run, Path(tmp), numpy_only)
                walls[numpy_only].append(wall)
                print(f"repeat {i + 1}: {'numpy' if numpy_only else 'numba'} {wall:.1f} s")
            if compiled:
                equal &= got[True] == got[False]
    numpy_s = statistics.median(walls[True])
    numba_s = statistics.median(walls[False]) if compiled else float("nan")
    print(f"compare.json equal on both paths: {equal if compiled else 'numba not installed'}")
    print(f"compare_wall_s={numba_s if compiled else numpy_s:.1f}")
    print(f"compare_wall_s_numpy={numpy_s:.1f}")
    print(f"compare_wall_s_numba={numba_s:.1f}")
    print(f"compare_jit_speedup={numpy_s / numba_s:.2f}")
    print(f"compare_paths_equal={int(equal) if compiled else 'nan'}")
    print(f"compare_path={'numba' if compiled else 'numpy'}")


if __name__ == "__main__":
    main(sys.argv)
