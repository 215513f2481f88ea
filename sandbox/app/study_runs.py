"""A study's designs run: each round's designs and their replicates as one sweep folder
(``chute sweep``'s pool, Dask and resume), every design on the same seeds, and each
design's scores read back from its run folders."""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from concurrent.futures import Executor
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Protocol

from ..errors import ConfigError
from ..store.folder import read_json, regular_file_inside
from . import study_file as sf
from .study_trials import STATS
from .sweep_file import Sweep, replicate_seed


@dataclass(frozen=True)
class Design:
    """One trial to evaluate: its number and settings."""

    number: int
    settings: dict[str, Any]


@dataclass
class Evaluation:
    """One design's replicates: each score's values (one per replicate), or why the
    design could not be evaluated."""

    values: dict[str, list[float]] = field(default_factory=dict)
    error: str | None = None
    folders: list[str] = field(default_factory=list)


class Evaluator(Protocol):
    """Runs a round of designs; the study's runs (:class:`SweepEvaluator`) or, in
    tests, an analytic objective through the same driver."""

    def __call__(self, study: sf.Study, designs: Sequence[Design], round_dir: Path
                 ) -> list[Evaluation]: ...  # fmt: skip


def expanded(study: sf.Study, settings: dict[str, Any]) -> dict[str, Any]:
    """A design's settings as a sweep takes them: an element ``key[i]`` of a list
    becomes the whole list (the base's, with the element set).

    Parameters
    ----------
    study : Study
        The parsed study (its base holds the lists).
    settings : dict
        A design's settings by parameter key.

    Returns
    -------
    dict
        The same settings with each ``key[i]`` as its whole list.
    """
    out: dict[str, Any] = {}
    data = json.loads(json.dumps(study.base))
    for key, value in settings.items():
        if "[" in key:
            whole = key.split("[", 1)[0]
            sf.put(data, key, value)
            out[whole] = sf.get(data, whole)
        else:
            out[key] = value
    return out


class SweepEvaluator:
    """Each round a sweep folder: every design's replicates, on the same seeds for every
    design, run through ``chute sweep``'s machinery (pool, Dask, resume)."""

    def __init__(self, workers: int | None = None, executor: Executor | None = None,
                 seed_offset: int = 0) -> None:  # fmt: skip
        self.workers, self.executor, self.seed_offset = workers, executor, seed_offset

    def __call__(self, study: sf.Study, designs: Sequence[Design], round_dir: Path
                 ) -> list[Evaluation]:  # fmt: skip
        from .sweep import point_dir, run_sweep

        out: list[Evaluation] = [Evaluation() for _ in designs]
        unique: dict[str, int] = {}
        runnable: list[dict[str, Any]] = []
        slot: list[int | None] = []
        for d in designs:
            try:
                settings = expanded(study, d.settings)
                study.config(d.settings, 0)  # a design the toolkit refuses is not run
            except ConfigError as exc:
                out[len(slot)].error = str(exc)
                slot.append(None)
                continue
            text = json.dumps(settings, sort_keys=True)
            if text not in unique:
                unique[text] = len(runnable)
                runnable.append(settings)
            slot.append(unique[text])
        if not runnable:
            return out
        base = dict(study.base, seed=seeded(study, self.seed_offset))
        sweep = Sweep(round_dir.name, base, tuple(runnable), study.replicates,
                      tuple(dict.fromkeys(k for s in runnable for k in s)),
                      source={"points": runnable})  # fmt: skip
        run_sweep(sweep, round_dir, workers=self.workers, executor=self.executor,
                  progress=False)  # fmt: skip
        points = sweep.points()
        for i, k in enumerate(slot):
            if k is None:
                continue
            reps = points[k * study.replicates : (k + 1) * study.replicates]
            out[i] = _read_replicates(study, [point_dir(round_dir, p) for p in reps])
        return out


def seeded(study: sf.Study, offset: int) -> int:
    """The base seed the replicates are spawned from: the base's own for the search,
    a stream apart from it for validation (``offset`` > 0).

    Parameters
    ----------
    study : Study
        The parsed study (its base's seed).
    offset : int
        0 for the search; the validation's offset otherwise.

    Returns
    -------
    int
        The seed.
    """
    seed = int(study.base.get("seed", 1))
    return seed if offset == 0 else replicate_seed(seed, offset)


def _read_replicates(study: sf.Study, folders: Sequence[Path]) -> Evaluation:
    ev = Evaluation(folders=[str(f) for f in folders])
    for folder in folders:
        path = regular_file_inside(folder, folder / "summary.json")
        summary = read_json(path) if path is not None else None
        chute = (summary or {}).get("chutes", {}).get(study.chute) if isinstance(summary, dict) \
            else None  # fmt: skip
        scores = chute.get("scores") if isinstance(chute, dict) else None
        if not isinstance(scores, dict):
            why = chute.get("score_error") if isinstance(chute, dict) else None
            ev.error = f"{folder.name}: {why or 'the run did not complete'}"
            return ev
        for key in dict.fromkeys(
            [
                *STATS,
                *(k for k, _ in study.objectives),
                *(c.key for c in study.constraints if c.of == "score"),
            ]
        ):
            v = scores.get(key)
            ev.values.setdefault(key, []).append(float(v) if isinstance(v, int | float) else
                                                 math.nan)  # fmt: skip
    return ev


__all__ = ["Design", "Evaluation", "Evaluator", "SweepEvaluator", "expanded", "seeded"]
