"""Refresh every result of the documentation: run each benchmark and study, and write
what it measured to ``docs/results/<name>.json`` (the studies that write their own
tables, and the ``NAME=VALUE`` lines every other benchmark ends with).

Run: python benchmarks/refresh.py [--quick] [SCRIPT.py ...]

With script names, only those run (``python benchmarks/refresh.py optimize_speed.py``).

``--quick`` checks that they still build: every script compiles and imports its
modules, and the default run's study runs; nothing in ``docs/results`` changes except
``default_run.json``.
"""

from __future__ import annotations

import py_compile
import re
import subprocess
import sys
from pathlib import Path

from _results import write

HERE = Path(__file__).resolve().parent
STUDIES = ("default_run.py",)
"""Scripts that write their own ``docs/results`` file."""
SKIP = ("refresh.py", "_results.py", "_batches.py")
LINE = re.compile(r"^([A-Za-z][A-Za-z0-9_.]*)=([-+0-9.eEinfa]+)$")


def scripts(only: list[str] | None = None) -> list[Path]:
    found = sorted(p for p in HERE.glob("*.py") if p.name not in SKIP)
    if only:
        unknown = sorted(set(only) - {p.name for p in found})
        if unknown:
            raise SystemExit(f"refresh: no benchmark {unknown[0]!r}; one of "
                             + ", ".join(p.name for p in found))  # fmt: skip
        found = [p for p in found if p.name in only]
    return found


def values_of(output: str) -> dict[str, float]:
    """The ``NAME=VALUE`` lines of a benchmark's output."""
    out = {}
    for line in output.splitlines():
        m = LINE.match(line.strip())
        if m:
            out[m.group(1)] = float(m.group(2))
    return out


def refresh(quick: bool, only: list[str] | None = None) -> int:
    failed = 0
    for path in scripts(only):
        py_compile.compile(str(path), doraise=True)
        if quick and path.name not in STUDIES:
            print(f"{path.name}: compiles")
            continue
        done = subprocess.run([sys.executable, str(path)], cwd=HERE, capture_output=True,
                              text=True)  # fmt: skip
        if done.returncode != 0:
            print(f"{path.name}: failed\n{done.stderr[-2000:]}", file=sys.stderr)
            failed += 1
            continue
        if path.name not in STUDIES:
            vals = values_of(done.stdout)
            first = (path.read_text().split('"""')[1].strip().splitlines() or [path.stem])[0]
            write(path.stem, path.stem.replace("_", " "), first, f"python benchmarks/{path.name}",
                  values=vals)  # fmt: skip
        print(f"{path.name}: written")
    return failed


if __name__ == "__main__":
    names = [a for a in sys.argv[1:] if a != "--quick"]
    sys.exit(1 if refresh("--quick" in sys.argv[1:], names) else 0)
