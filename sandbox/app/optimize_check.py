"""The answer of a study, checked: its best designs run again on fresh seeds.

A search ranks designs on the seeds it used, and the best of many noisy means is
biased low (the winner's curse). So the ``validate.designs`` best designs and the base
design are run again on ``validate.seeds`` seeds none of the search used (a separate
stream of the base's seed), each design on the same seeds as the base, and compared in
pairs: the difference of a score on each seed, its mean and its 95% Student-t
interval over the seeds. The gap between a design's mean in the search and on the
fresh seeds is the winner's curse, printed beside it.
"""

from __future__ import annotations

import copy
import dataclasses
import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
from scipy import stats

from .. import config as cfgmod
from ..config import ExperimentConfig
from . import study_file as sf
from .study_runs import Design, Evaluation, Evaluator
from .study_trials import STATS, best_trials

LEVEL = 0.95


def paired(design: Sequence[float], base: Sequence[float]) -> dict[str, float]:
    """The paired difference ``design - base`` over common seeds: mean, its 95%
    Student-t interval, and the relative change of the mean against the base's mean.

    Parameters
    ----------
    design, base : sequence of float
        One score of the design and of the base, seed by seed.

    Returns
    -------
    dict
        ``design_mean``, ``base_mean``, ``diff``, ``ci_low``, ``ci_high``, ``relative``
        and ``seeds``.

    Examples
    --------
    >>> r = paired([1.0, 2.0, 3.0], [2.0, 3.0, 4.5])
    >>> r["diff"], round(r["relative"], 4)
    (-1.1666666666666667, -0.3684)
    """
    d = np.asarray(design, dtype=float) - np.asarray(base, dtype=float)
    n = d.size
    mean = float(d.mean())
    half = float(stats.t.ppf(0.5 + LEVEL / 2, n - 1) * d.std(ddof=1) / math.sqrt(n))
    b = float(np.mean(base))
    return {
        "design_mean": float(np.mean(design)),
        "base_mean": b,
        "diff": mean,
        "ci_low": mean - half,
        "ci_high": mean + half,
        "relative": mean / b if b != 0 else math.nan,
        "seeds": n,
    }


def best_config(study: sf.Study, settings: dict[str, Any]) -> ExperimentConfig:
    """The base configuration with a design's settings and the base's own seed: what
    ``best.toml`` holds, for ``chute run`` as it is.

    Parameters
    ----------
    study : Study
        The parsed study.
    settings : dict
        The design's settings by parameter key.

    Returns
    -------
    ExperimentConfig
        The base configuration with them, at the base's own seed.
    """
    plain = copy.deepcopy(study.base)
    for key, value in settings.items():
        sf.put(plain, key, value)
    return cfgmod.from_dict(plain)


def validate(
    study: sf.Study, trials: Sequence[Any], evaluator: Evaluator, out_dir: Path
) -> dict[str, Any]:
    """Run the best designs and the base on fresh seeds (``evaluator`` given a study
    whose replicates are the validation seeds) and compare them in pairs.

    Parameters
    ----------
    study : Study
        The parsed study (``validate.designs`` and ``validate.seeds``).
    trials : sequence of FrozenTrial
        The study's trials.
    evaluator : Evaluator
        Runs the designs on the fresh seeds.
    out_dir : Path
        Where the runs go (a sweep folder).

    Returns
    -------
    dict
        Per design its paired comparisons, its search means and the winner's curse, and
        the run folders; or why nothing was validated.
    """
    best = best_trials(study, trials, study.validate_designs)
    if not best:
        return {"designs": [], "why": "no trial met every constraint: nothing to validate"}
    fresh = dataclasses.replace(study, replicates=study.validate_seeds)
    designs = [Design(-1, {})] + [Design(t.number, study.settings_of(t.params)) for t in best]
    evals: list[Evaluation] = evaluator(fresh, designs, Path(out_dir))
    base = evals[0]
    if base.error is not None:
        return {"designs": [], "why": f"the base design did not run: {base.error}"}
    keys = list(dict.fromkeys([*(k for k, _ in study.objectives), *STATS]))
    out: list[dict[str, Any]] = []
    for t, ev in zip(best, evals[1:], strict=True):
        row: dict[str, Any] = {"trial": t.number, "params": dict(t.params)}
        if ev.error is not None:
            row["error"] = ev.error
            out.append(row)
            continue
        row["scores"] = {k: paired(ev.values[k], base.values[k]) for k in keys
                         if k in ev.values and k in base.values}  # fmt: skip
        row["search"] = {k: t.user_attrs.get(f"{k}_mean") for k in keys}
        row["winners_curse"] = {
            k: (row["search"][k] - row["scores"][k]["design_mean"])
            if row["search"].get(k) is not None and k in row["scores"] else None
            for k in keys
        }  # fmt: skip
        row["folders"] = ev.folders
        out.append(row)
    return {"designs": out, "base_folders": base.folders, "seeds": study.validate_seeds,
            "level": LEVEL}  # fmt: skip


def headline(study: sf.Study, check: dict[str, Any]) -> str:
    """The answer in one sentence, as a sorter engineer asks it.

    Parameters
    ----------
    study : Study
        The parsed study (its first objective is the one in words).
    check : dict
        What :func:`validate` returned.

    Returns
    -------
    str
        One sentence.
    """
    rows = [r for r in check.get("designs", []) if "scores" in r]
    if not rows:
        return check.get("why", "no design was validated")
    r = rows[0]
    key, direction = study.objectives[0]
    s = r["scores"][key]
    scale, unit = (100.0, " percentage points") if key in sf.FRACTIONS else (1.0, "")
    better = s["diff"] < 0 if direction == "minimize" else s["diff"] > 0
    distinct = s["ci_high"] < 0 or s["ci_low"] > 0
    rel = abs(s["relative"]) * 100 if math.isfinite(s["relative"]) else math.nan
    word = key.replace("_", " ")
    if not distinct:
        verdict = "is not distinguishable from the base design on"
    else:
        verdict = f"{'improves' if better else 'worsens'} by {rel:.0f}% against the base design"
        verdict += " on"
    rate = r["scores"].get("feed_rate_t_h", {}).get("design_mean")
    at = f" at {rate:.3g} t/h" if rate is not None and math.isfinite(rate) else ""
    removal = r["scores"].get("removal_efficiency", {}).get("design_mean")
    tail = (f", removing {100 * removal:.1f}% of defects"
            if removal is not None and math.isfinite(removal) else "")  # fmt: skip
    gap = r["winners_curse"].get(key)
    curse = (f"; its search mean was {scale * gap:+.3g}{unit} off its fresh-seed mean "
             "(the winner's curse)" if gap is not None else "")  # fmt: skip
    return (
        f"The best design (trial {r['trial']}) {verdict} {word}{at} "
        f"({scale * s['diff']:+.3g}{unit}, {int(100 * LEVEL)}% CI {scale * s['ci_low']:+.3g} to "
        f"{scale * s['ci_high']:+.3g}, {s['seeds']} fresh seeds){tail}{curse}."
    )


__all__ = ["LEVEL", "best_config", "headline", "paired", "validate"]
