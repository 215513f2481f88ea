"""The README's main job, measured: ``chute run`` with no configuration (the default
experiment: 16 batches of 1 mm disks down the four thesis chutes at equal throughput),
its scores per chute written to ``docs/results/default_run.json``.

Run: python benchmarks/default_run.py
"""

from __future__ import annotations

import json
import sys
import tempfile
from pathlib import Path

from _results import write

from sandbox.app.cli import main


def run() -> Path:
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "run"
        if main(["run", "--out", str(out), "--quiet"]) != 0:
            raise SystemExit("the default run failed")
        summary = json.loads((out / "summary.json").read_text())
    rows = []
    for name in summary["ranking"]:
        c = summary["chutes"][name]
        s = c["scores"]
        rows.append([name, round(c["feed_rate_grains_s"]), s["n"], 100 * s["yield_loss"],
                     s["collateral_index"], s["collateral_hits"], s["c_donnelly"],
                     s["dispersion"]])  # fmt: skip
    table = {
        "title": "Scores per chute, least yield loss first",
        "columns": [
            "chute",
            "fed grains/s",
            "grains scored",
            "yield loss %",
            "collateral index",
            "hits per defect",
            "c (Donnelly)",
            "index of dispersion",
        ],  # fmt: skip
        "rows": rows,
        "note": f"Equal throughput: {summary['equal_throughput_means']}.",
    }
    values = {f"{name}_yield_loss_percent": r[3] for name, r in zip(summary["ranking"], rows,
                                                                   strict=True)}  # fmt: skip
    return write(
        "default_run",
        "The default run",
        "The built-in default experiment (chute run with no arguments), seed 1.",
        "python benchmarks/default_run.py",
        tables=[table],
        values=values,
    )


if __name__ == "__main__":
    path = run()
    data = json.loads(path.read_text())
    for k, v in data["values"].items():
        print(f"{k}={v:.6g}")
    sys.exit(0)
