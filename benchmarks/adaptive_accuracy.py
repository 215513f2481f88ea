"""Accuracy of the adaptive step against a fixed 5 us reference, and what it costs.

For the four chutes of the default experiment and the rice example
(``examples/rice.toml``), each run alone with the default experiment's feed (the
equal-throughput line of the default experiment), at seeds 1..SEEDS, under:

- ``ref``: a fixed 5 us step (the reference);
- ``fixed2.5``: a fixed 2.5 us step, the control: a step more accurate than the
  reference, so its shifts are what the measure reads for a step with no error of its
  own (on a chaotic chute, the seed-to-seed chance alone);
- ``fixed20``: the old default, a fixed 20 us step;
- ``f=<f>``: the adaptive step at ``physics.overlap_fraction = f``, for each f in FS.

Scores compared: yield loss, collateral index, c_km and the index of dispersion (ID).
For each chute, score and setting, the shift is the mean over seeds of the paired
difference (setting - reference, same seed), in units of the standard error of the
reference's seed-to-seed spread (its standard deviation over seeds / sqrt(seeds)). The
default f is the largest f whose shifts all stay within 1.

Runs go to a process pool (one worker per core); each run's figures are kept in
OUT/<case>/<setting>/<seed>.json, so a killed study resumes where it stopped.

Prints a table per chute, the shifts, then NAME=VALUE lines:
``score_shift_se`` (the largest shift over chutes and scores at the default f),
``max_overlap_fraction`` (the largest max overlap / d of the default-step runs),
``wall_ratio_<case>`` (wall time, adaptive default over fixed 20 us, median over seeds)
and ``score_shift_se_<setting>`` for every setting.

Run: python benchmarks/adaptive_accuracy.py [SEEDS] [OUT]
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

import numpy as np

from sandbox import config as cfgmod
from sandbox.app import api
from sandbox.config import ExperimentConfig, PhysicsConfig

FS = (0.005, 0.01, 0.02)
SCORES = ("yield_loss", "collateral_index", "c_km", "dispersion")
RICE = Path(__file__).resolve().parent.parent / "examples" / "rice.toml"


def cases() -> dict[str, ExperimentConfig]:
    """Each chute of the study alone, with its experiment's feed line fixed."""
    out: dict[str, ExperimentConfig] = {}
    base = ExperimentConfig()
    for chute in base.chutes:
        feed = dataclasses.replace(base.feed, count=base.line_count, equal_throughput=False)
        out[chute.name] = dataclasses.replace(base, feed=feed, chutes=(chute,))
    rice = cfgmod.load(RICE)
    out["rice"] = dataclasses.replace(rice, chutes=rice.chutes[:1])
    return out


def settings() -> dict[str, dict[str, float]]:
    out = {"ref": {"dt_s": 5e-6}, "fixed2.5": {"dt_s": 2.5e-6}, "fixed20": {"dt_s": 2e-5}}
    for f in FS:
        out[f"f={f:g}"] = {"dt_s": 0.0, "overlap_fraction": f}
    return out


def one(case: str, setting: str, seed: int) -> dict[str, Any]:
    """One run: its scores, invariants and wall time."""
    config = cases()[case]
    physics = dataclasses.replace(config.physics, **settings()[setting])
    config = dataclasses.replace(config, physics=physics, seed=seed)
    start = time.perf_counter()
    result = api.simulate(config)
    wall = time.perf_counter() - start
    chute = config.chutes[0].name
    summary = result.summary["chutes"][chute]
    scores = result.scores.get(chute, {})
    return {
        "wall_s": wall,
        "steps": summary.get("steps"),
        "scores": {k: scores.get(k, math.nan) for k in SCORES},
        "invariants": summary.get("invariants", {}),
    }


def _job(args: tuple[str, str, int, str]) -> tuple[str, str, int]:
    case, setting, seed, out = args
    path = Path(out) / case / setting / f"{seed}.json"
    if not path.is_file():
        data = one(case, setting, seed)
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_suffix(".tmp")
        tmp.write_text(json.dumps(data))
        tmp.replace(path)
    return case, setting, seed


def run_all(seeds: int, out: Path) -> dict[tuple[str, str, int], dict[str, Any]]:
    jobs = [
        (case, setting, seed, str(out))
        for seed in range(1, seeds + 1)
        for setting in settings()
        for case in cases()
    ]
    # the slowest first, so that the pool ends together
    jobs.sort(key=lambda j: (j[1] != "fixed2.5", j[1] != "ref", j[0] != "bent"))
    done = 0
    with ProcessPoolExecutor(max_workers=os.cpu_count() or 1) as pool:
        for case, setting, seed in pool.map(_job, jobs):
            done += 1
            print(f"[{done}/{len(jobs)}] {case} {setting} seed {seed}", file=sys.stderr)
    return {(c, s, k): json.loads((out / c / s / f"{k}.json").read_text()) for c, s, k, _ in jobs}


def shifts(
    runs: dict[tuple[str, str, int], dict[str, Any]], seeds: int
) -> dict[str, dict[str, dict[str, float]]]:
    """Per setting, chute and score: the mean paired shift over the reference's SE."""
    out: dict[str, dict[str, dict[str, float]]] = {}
    for setting in settings():
        if setting == "ref":
            continue
        out[setting] = {}
        for case in cases():
            row = {}
            for score in SCORES:
                ref = np.array(
                    [runs[(case, "ref", k)]["scores"][score] for k in range(1, seeds + 1)]
                )
                new = np.array(
                    [runs[(case, setting, k)]["scores"][score] for k in range(1, seeds + 1)]
                )
                se = float(np.std(ref, ddof=1) / math.sqrt(seeds))
                shift = float(np.mean(new - ref))
                row[score] = abs(shift) / se if se > 0 else (0.0 if shift == 0 else math.inf)
            out[setting][case] = row
    return out


def main(seeds: int = 5, out: Path | None = None) -> None:
    out = out or Path("runs") / "adaptive_accuracy"
    runs = run_all(seeds, out)
    table = shifts(runs, seeds)
    default = f"f={PhysicsConfig().overlap_fraction:g}"
    for case in cases():
        print(f"\n{case}: mean over {seeds} seeds (sd)")
        print(f"  {'setting':9s} " + " ".join(f"{s:>22s}" for s in SCORES)
              + "   max overlap/d  energy gain  wall s   steps")  # fmt: skip
        for setting in settings():
            rs = [runs[(case, setting, k)] for k in range(1, seeds + 1)]
            cells = []
            for s in SCORES:
                v = np.array([r["scores"][s] for r in rs])
                cells.append(f"{np.mean(v):12.4g} ({np.std(v, ddof=1):7.2g})")
            ov = max(r["invariants"].get("max_overlap_fraction", math.nan) for r in rs)
            eg = max(r["invariants"].get("energy_gain_relative", math.nan) for r in rs)
            wall = float(np.median([r["wall_s"] for r in rs]))
            steps = float(np.median([r["steps"] for r in rs]))
            print(f"  {setting:9s} " + " ".join(cells)
                  + f"   {ov:13.4f}  {eg:11.2g}  {wall:6.1f}  {steps:7.0f}")  # fmt: skip
    print("\nshift of the mean against the 5 us reference, in standard errors of its spread")
    for setting, rows in table.items():
        for case, row in rows.items():
            cells = " ".join(f"{row[s]:6.2f}" for s in SCORES)
            print(f"  {setting:9s} {case:9s} {cells}")
    worst = {s: max(max(r.values()) for r in rows.values()) for s, rows in table.items()}
    overlap = max(
        runs[(c, default, k)]["invariants"]["max_overlap_fraction"]
        for c in cases()
        for k in range(1, seeds + 1)
    )
    print()
    for case in cases():
        ratio = np.median(
            [runs[(case, default, k)]["wall_s"] / runs[(case, "fixed20", k)]["wall_s"]
             for k in range(1, seeds + 1)]
        )  # fmt: skip
        print(f"wall_ratio_{case}={ratio:.3f}")
    for setting, value in worst.items():
        print(f"score_shift_se_{setting}={value:.3f}")
    print(f"max_overlap_fraction={overlap:.4f}")
    print(f"score_shift_se={worst[default]:.3f}")


if __name__ == "__main__":
    main(
        int(sys.argv[1]) if len(sys.argv) > 1 else 5,
        Path(sys.argv[2]) if len(sys.argv) > 2 else None,
    )
