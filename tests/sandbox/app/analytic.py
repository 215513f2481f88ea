"""An analytic noisy objective that goes through ``chute optimize``'s driver in place of
the runs (validation case 1, and the kill-and-resume test): its optimum is known."""

from __future__ import annotations

import json
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from sandbox.app.optimize import Design, Evaluation

OPTIMUM = {"ejector.open_time_s": 0.0021, "chutes.straight.width_m": 0.071}
SCALE = {"ejector.open_time_s": 0.003, "chutes.straight.width_m": 0.08}
NOISE = 0.02
"""The independent noise's standard deviation, per replicate (the common part, shared
by every design on a replicate, moves all designs alike and cancels in comparisons)."""

STUDY = {
    "name": "analytic",
    "base": {
        "chutes": [{"kind": "straight", "width_m": 0.05, "length_m": 0.3}],
        "feed": {"batches": 2},
        "score": {"frames": 4, "box_m": 0.005},
    },
    "trials": 30,
    "batch": 3,
    "replicates": 3,
    "seed": 5,
    "parameters": {
        "ejector.open_time_s": {"low": 0.0005, "high": 0.005},
        "chutes.straight.width_m": {"low": 0.03, "high": 0.12},
    },
    "constraints": [{"score": "removal_efficiency", "min": 0.5}],
}


def value(settings: dict[str, Any]) -> float:
    return float(sum(((settings[k] - OPTIMUM[k]) / SCALE[k]) ** 2 for k in OPTIMUM))


def throughput(settings: dict[str, Any]) -> float:
    """A second objective that pulls against the first: wider is more throughput."""
    return float(0.1 * settings["chutes.straight.width_m"])


class Analytic:
    """Each replicate: the quadratic plus a common shift of replicate r plus independent
    noise drawn from the design and r (so a rerun gives the same numbers)."""

    def __init__(self) -> None:
        self.calls = 0
        self.evaluated: list[int] = []

    def __call__(self, study: Any, designs: Sequence[Design], round_dir: Path) -> list[Evaluation]:
        self.calls += 1
        round_dir.mkdir(parents=True, exist_ok=True)
        out = []
        for d in designs:
            self.evaluated.append(d.number)
            key = json.dumps(d.settings, sort_keys=True).encode()
            vals = []
            for r in range(study.replicates):
                rng = np.random.default_rng([r, *key])
                common = np.random.default_rng(r).normal(0, NOISE)
                vals.append(value(d.settings) + common + rng.normal(0, NOISE))
            removal = [0.0 if d.settings["chutes.straight.width_m"] > 0.11 else 1.0] * len(vals)
            out.append(Evaluation(values={"yield_loss": vals, "removal_efficiency": removal,
                                          "feed_rate_t_h": [throughput(d.settings)] * len(vals),
                                          "collateral_index": [1.0] * len(vals)}))  # fmt: skip
        return out
