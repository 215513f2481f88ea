"""A study's trials read back: ``trials.csv``'s rows, which trials meet the
constraints, and the best of them (the Pareto front's, with several objectives)."""

from __future__ import annotations

import csv
import io
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from ..store.folder import write_atomic
from . import study_file as sf

STATS = ("yield_loss", "removal_efficiency", "feed_rate_t_h", "collateral_index")
"""Scores every trial records (mean and standard error), besides its objectives."""


def violations_of(trial: Any) -> Sequence[float]:
    """How far a told trial is outside each constraint (<= 0: met).

    Parameters
    ----------
    trial : FrozenTrial
        A told trial.

    Returns
    -------
    sequence of float
        One value per constraint.
    """
    return trial.user_attrs.get("violations", [0.0])


def trial_rows(study: sf.Study, trials: Sequence[Any]) -> list[dict[str, Any]]:
    """``trials.csv``'s rows: each trial's state, parameters, scores and feasibility.

    Parameters
    ----------
    study : Study
        The parsed study (its parameters and scores).
    trials : sequence of FrozenTrial
        The study's trials.

    Returns
    -------
    list of dict
        One row per trial, by trial number.
    """
    rows = []
    for t in sorted(trials, key=lambda t: t.number):
        row: dict[str, Any] = {"trial": t.number, "round": t.user_attrs.get("round", ""),
                               "state": t.state.name.lower()}  # fmt: skip
        row.update({p.key: t.params.get(p.key, "") for p in study.parameters})
        keys = dict.fromkeys(
            [
                *(k for k, _ in study.objectives),
                *STATS,
                *(c.key for c in study.constraints if c.of == "score"),
            ]
        )
        for k in keys:
            for part in ("mean", "se"):
                v = t.user_attrs.get(f"{k}_{part}")
                row[f"{k}_{part}"] = "" if v is None else repr(float(v))
        row["feasible"] = "" if t.state.name != "COMPLETE" else str(feasible(t)).lower()
        row["error"] = t.user_attrs.get("error", "")
        rows.append(row)
    return rows


def feasible(trial: Any) -> bool:
    """A told trial meets every constraint.

    Parameters
    ----------
    trial : FrozenTrial
        A trial of a study.

    Returns
    -------
    bool
        It is complete and meets every constraint.
    """
    return trial.state.name == "COMPLETE" and all(v <= 0 for v in violations_of(trial))


def best_trials(study: sf.Study, trials: Sequence[Any], k: int) -> list[Any]:
    """The ``k`` best feasible trials: by the objective; with several objectives, the
    Pareto front's members, by the first objective.

    Parameters
    ----------
    study : Study
        The parsed study (its objectives' directions).
    trials : sequence of FrozenTrial
        The study's trials.
    k : int
        How many.

    Returns
    -------
    list of FrozenTrial
        The best feasible trials, best first; none when no trial is feasible.
    """
    ok = [t for t in trials if feasible(t)]
    if not ok:
        return []
    if len(study.objectives) == 1:
        sign = 1.0 if study.objectives[0][1] == "minimize" else -1.0
        return sorted(ok, key=lambda t: (sign * t.values[0], t.number))[:k]
    signs = [1.0 if d == "minimize" else -1.0 for _, d in study.objectives]

    def dominated(a: Any) -> bool:
        va = [s * v for s, v in zip(signs, a.values, strict=True)]
        for b in ok:
            vb = [s * v for s, v in zip(signs, b.values, strict=True)]
            if all(x <= y for x, y in zip(vb, va, strict=True)) and vb != va:
                return True
        return False

    front = [t for t in ok if not dominated(t)]
    return sorted(front, key=lambda t: (signs[0] * t.values[0], t.number))[:k]


def write_trials(study: sf.Study, trials: Sequence[Any], path: Path) -> None:
    """``trials.csv``, written whole.

    Parameters
    ----------
    study : Study
        The parsed study.
    trials : sequence of FrozenTrial
        The study's trials.
    path : Path
        The file to write (``trials.csv``), through a temporary file and a rename.
    """
    rows = trial_rows(study, trials)
    buf = io.StringIO()
    if rows:
        w = csv.DictWriter(buf, fieldnames=list(rows[0]), lineterminator="\n")
        w.writeheader()
        w.writerows(rows)
    write_atomic(path, buf.getvalue())


__all__ = ["STATS", "best_trials", "feasible", "trial_rows", "violations_of", "write_trials"]
