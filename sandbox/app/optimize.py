"""``chute optimize``: search a family of chute and ejector designs with optuna.

One driver asks the sampler for a round of ``batch`` designs, runs every design's
replicates at once (a sweep folder a round: the process pool or the Dask cluster of
``chute sweep``), and tells the sampler each design's replicate means. The study lives
in SQLite through optuna's RDB storage (``study.db``), inside the study folder with
each round's runs, so that a study killed at any moment and started again continues:

- the designs of a round are asked before any of them is told, each with a sampler
  seeded by the study's seed and the trial's number, so a design depends only on the
  trials told before its round (and the round's size): a resumed study asks exactly
  what an unbroken one would;
- a trial asked and not told (killed mid-round) is run again from its round's sweep
  folder, whose finished runs are kept: no trial is lost or asked twice, no run is
  done twice;
- every other file is written whole (a temporary file and a rename).

Every design is the mean of its replicates on common random numbers (replicate ``r``
has the same seed for every design, as in sweeps), with its standard error recorded.
After the search the best designs are run again on fresh seeds, paired with the base
design on the same seeds (:mod:`sandbox.app.optimize_check`).
"""

from __future__ import annotations

import contextlib
import json
import math
import warnings
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..model.stop import sigterm_raises
from ..store.folder import (
    folder_inside,
    prepare_marked_folder,
    regular_file_inside,
    unlock_folder,
)
from . import study_file as sf
from .study_runs import Design, Evaluation, Evaluator, SweepEvaluator, expanded
from .study_trials import best_trials, feasible, trial_rows, write_trials
from .sweep_file import replicate_seed

STUDY_DB = "study.db"
STUDY_TOML = "study.json"
"""The study as parsed, the folder's marker (a different study is refused)."""
SQLITE_SIDE_FILES = ("-journal", "-wal", "-shm")
"""The files SQLite keeps beside a database while it writes."""


# -- the sampler ------------------------------------------------------------------------


def sampler_for(study: sf.Study, number: int) -> Any:
    """The sampler that asks trial ``number``: seeded by the study's seed and the
    number alone, so a resumed study asks what an unbroken one would.

    Parameters
    ----------
    study : Study
        The parsed study (its sampler, seed and size).
    number : int
        The trial's number.

    Returns
    -------
    optuna.samplers.BaseSampler
        A fresh sampler, seeded for that trial.
    """
    import optuna

    seed = replicate_seed(study.seed, number) % 2**32  # numpy RandomState seeds
    # the constraints each told trial carries (Trial.set_constraint) are the samplers' own
    if study.sampler == "random":
        return optuna.samplers.RandomSampler(seed=seed)
    startup = max(4, min(10, study.trials // 4))
    if study.sampler == "gp":
        return optuna.samplers.GPSampler(seed=seed, n_startup_trials=startup)
    if study.sampler == "nsga2":
        return optuna.samplers.NSGAIISampler(seed=seed, population_size=max(4, study.batch))
    return optuna.samplers.TPESampler(seed=seed, n_startup_trials=startup, multivariate=True,
                                      constant_liar=False)  # fmt: skip


def distributions(study: sf.Study) -> dict[str, Any]:
    """optuna's distribution of each parameter.

    Parameters
    ----------
    study : Study
        The parsed study.

    Returns
    -------
    dict
        Each parameter's optuna distribution, by key.
    """
    import optuna.distributions as od

    out: dict[str, Any] = {}
    for p in study.parameters:
        if p.kind == "choice":
            out[p.key] = od.CategoricalDistribution(list(p.choices))
        elif p.kind == "int":
            out[p.key] = od.IntDistribution(int(p.low), int(p.high), log=p.log)  # type: ignore[arg-type]
        else:
            out[p.key] = od.FloatDistribution(float(p.low), float(p.high), log=p.log)  # type: ignore[arg-type]
    return out


@contextlib.contextmanager
def quiet_optuna() -> Iterator[None]:
    """optuna's info logging and experimental warnings off (the progress bar speaks)."""
    import optuna

    level = optuna.logging.get_verbosity()
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", optuna.exceptions.ExperimentalWarning)
        try:
            yield
        finally:
            optuna.logging.set_verbosity(level)


def directions(study: sf.Study) -> list[Any]:
    """optuna's direction of each objective."""
    return [d for _, d in study.objectives]


def open_study(study: sf.Study, out_dir: Path) -> Any:
    """The optuna study in ``out_dir/study.db`` (made, or loaded to continue).

    Parameters
    ----------
    study : Study
        The parsed study (its name and directions).
    out_dir : Path
        The study folder.

    Returns
    -------
    optuna.study.Study
        The stored study.
    """
    import optuna

    url = f"sqlite:///{(out_dir / STUDY_DB).resolve()}"
    storage = optuna.storages.RDBStorage(url, engine_kwargs={"connect_args": {"timeout": 60}})
    return optuna.create_study(
        study_name=study.name,
        storage=storage,
        directions=directions(study),
        load_if_exists=True,
    )


def prepare(study: sf.Study, out_dir: Path) -> None:
    """Make the study folder, or check that it holds this study; take its lock. Its
    database (and SQLite's files beside it) must be regular files inside it."""
    text = json.dumps(marker(study), indent=2, sort_keys=True) + "\n"
    prepare_marked_folder(out_dir, STUDY_TOML, text, "study", ("rounds",))
    for name in (STUDY_DB, *(STUDY_DB + s for s in SQLITE_SIDE_FILES)):
        regular_file_inside(Path(out_dir), Path(out_dir) / name)


def marker(study: sf.Study) -> dict[str, Any]:
    """What makes a study itself: changing any of it is another study."""
    return {"format_version": 1, "name": study.name, "base": study.base, "chute": study.chute,
            "trials": study.trials, "batch": study.batch, "replicates": study.replicates,
            "seed": study.seed, "sampler": study.sampler,
            "objectives": [list(o) for o in study.objectives],
            "constraints": [[c.of, c.key, _finite(c.min), _finite(c.max)]
                            for c in study.constraints],
            "parameters": [[p.key, p.kind, p.low, p.high, p.log, list(p.choices)]
                           for p in study.parameters],
            "validate": [study.validate_designs, study.validate_seeds]}  # fmt: skip


def _finite(v: float) -> float | None:
    return v if math.isfinite(v) else None


# -- the loop ---------------------------------------------------------------------------


@dataclass
class Outcome:
    """What a call of :func:`run_study` did."""

    told: int
    asked_before: int
    trials: list[Any]


def _tell(ostudy: Any, study: sf.Study, number: int, ev: Evaluation, round_no: int,
          out_dir: Path) -> None:  # fmt: skip
    import optuna

    trial = next(t for t in ostudy.get_trials(deepcopy=False) if t.number == number)
    handle = optuna.trial.Trial(ostudy, trial._trial_id)
    handle.set_user_attr("round", round_no)
    handle.set_user_attr("folders", [Path(f).relative_to(out_dir).as_posix() for f in ev.folders
                                     if Path(f).is_relative_to(out_dir)])  # fmt: skip
    ostudy.sampler = sampler_for(study, number)
    if ev.error is not None:
        handle.set_user_attr("error", ev.error[:500])
        ostudy.tell(number, state=optuna.trial.TrialState.FAIL)
        return
    stats: dict[str, float] = {}
    for key, vals in ev.values.items():
        arr = np.asarray(vals, dtype=float)
        stats[f"{key}_mean"] = float(arr.mean())
        stats[f"{key}_se"] = (float(arr.std(ddof=1) / math.sqrt(arr.size)) if arr.size > 1
                              else math.nan)  # fmt: skip
    for k, x in stats.items():
        handle.set_user_attr(k, x if math.isfinite(x) else None)
    values = [stats.get(f"{k}_mean", math.nan) for k, _ in study.objectives]
    if not all(math.isfinite(v) for v in values):
        handle.set_user_attr("error", "an objective is not a number in some replicate")
        ostudy.tell(number, state=optuna.trial.TrialState.FAIL)
        return
    violations: list[float] = []
    for c in study.constraints:
        here = stats.get(f"{c.key}_mean", math.nan) if c.of == "score" else trial.params[c.key]
        v = c.violation(float(here))
        violations.append(v if math.isfinite(v) else 1.0)
    handle.set_user_attr("violations", violations or [0.0])
    for c, v in zip(study.constraints, violations, strict=True):
        handle.set_constraint(f"{c.of}:{c.key}:{c.min}:{c.max}", v)  # <= 0: met
    ostudy.tell(number, values if len(values) > 1 else values[0])


def _suggest(ostudy: Any, study: sf.Study, number: int, dists: dict[str, Any]) -> dict[str, Any]:
    """Trial ``number``'s parameters, asked of its own sampler in memory, from the trials
    told so far: nothing is written, so a stop here leaves no trial half asked. Trial 0
    is the base design itself where the bounds hold it
    (:meth:`~sandbox.app.study_file.Study.base_design`): the
    search starts from the chute one has, and never ends worse than it on its seeds."""
    import optuna

    base = study.base_design() if number == 0 else None
    if base is not None:
        return base

    told = [
        t
        for t in ostudy.get_trials(deepcopy=True)
        if t.state in (optuna.trial.TrialState.COMPLETE, optuna.trial.TrialState.FAIL)
    ]
    shadow = optuna.create_study(directions=directions(study),
                                 sampler=sampler_for(study, number))  # fmt: skip
    shadow.add_trials(told)
    return dict(shadow.ask(dists).params)


def _ask(ostudy: Any, study: sf.Study, number: int, dists: dict[str, Any]) -> None:
    """Put trial ``number`` into the study with its parameters fixed in one write (an
    enqueued trial), then start it."""
    ostudy.enqueue_trial(_suggest(ostudy, study, number, dists))
    _start_waiting(ostudy, dists)


def _start_waiting(ostudy: Any, dists: dict[str, Any]) -> None:
    """Start every trial enqueued and not yet started (one a stop came between), as it
    was enqueued: a waiting trial left behind would be skipped by the count of trials
    asked, and the next ask would start it under the next number's parameters."""
    import optuna

    waiting = (optuna.trial.TrialState.WAITING,)
    while ostudy.get_trials(deepcopy=False, states=waiting):
        ostudy.sampler = optuna.samplers.RandomSampler(seed=0)  # the fixed values decide
        ostudy.ask(dists)


def _complete_params(ostudy: Any, dists: dict[str, Any]) -> None:
    """A trial started and stopped before all its parameters were written gets the rest
    from the values it was enqueued with."""
    import optuna
    import optuna.distributions as od

    for t in ostudy.get_trials(deepcopy=False, states=(optuna.trial.TrialState.RUNNING,)):
        missing = [k for k in dists if k not in t.params]
        if not missing:
            continue
        handle = optuna.trial.Trial(ostudy, t._trial_id)
        for k in missing:
            d = dists[k]
            if isinstance(d, od.CategoricalDistribution):
                handle.suggest_categorical(k, d.choices)
            elif isinstance(d, od.IntDistribution):
                handle.suggest_int(k, d.low, d.high, log=d.log)
            else:
                handle.suggest_float(k, d.low, d.high, log=d.log)


def _parameter_refusal(study: sf.Study, params: dict[str, Any]) -> str | None:
    """Why a design breaks a parameter constraint (it is not run), or None."""
    for c in study.constraints:
        if c.of == "parameter" and c.violation(float(params[c.key])) > 0:
            return f"{c.key} = {params[c.key]:g} is outside the constraint [{c.min:g}, {c.max:g}]"
    return None


def run_study(
    study: sf.Study,
    out_dir: Path,
    evaluator: Evaluator,
    *,
    on_round: Callable[[int, list[Any]], None] | None = None,
) -> Outcome:
    """Ask, evaluate and tell until the study has its trials; resumable at any moment.

    Parameters
    ----------
    study : Study
        The parsed study.
    out_dir : Path
        The study folder: made, or continued when it holds this study.
    evaluator : Evaluator
        Runs a round of designs (:class:`SweepEvaluator` for the simulation).
    on_round : callable, optional
        Called with the round's number and every trial after each round is told.

    Returns
    -------
    Outcome
        The trials told in this call, those asked before it, and every trial.

    Raises
    ------
    ResultsError
        When the folder holds another study, is not empty, or is locked by another
        command.
    """
    import optuna

    out_dir = Path(out_dir)
    prepare(study, out_dir)
    dists = distributions(study)
    with quiet_optuna(), sigterm_raises(KeyboardInterrupt):
        ostudy = open_study(study, out_dir)
        asked_before = len(ostudy.get_trials(deepcopy=False))
        told = 0
        while True:
            _start_waiting(ostudy, dists)
            trials = ostudy.get_trials(deepcopy=False)
            open_ = [t for t in trials if t.state == optuna.trial.TrialState.RUNNING]
            if not open_ and len(trials) >= study.trials:
                break
            # the round of the first trial not told, and its trials: asked first, all
            first = min((t.number for t in open_), default=len(trials))
            round_no = first // study.batch
            end = min((round_no + 1) * study.batch, study.trials)
            for number in range(len(trials), end):
                _ask(ostudy, study, number, dists)
            _complete_params(ostudy, dists)
            trials = ostudy.get_trials(deepcopy=False)
            # the whole round is evaluated (its sweep folder is the same whatever was told
            # before a stop; finished runs are kept), the trials not yet told are told
            members = [t for t in trials if round_no * study.batch <= t.number < end]
            todo = [t for t in members if t.state == optuna.trial.TrialState.RUNNING]
            designs, refused = [], {}
            for t in members:
                why = _parameter_refusal(study, t.params)
                if why is None:
                    designs.append(Design(t.number, study.settings_of(t.params)))
                else:
                    refused[t.number] = Evaluation(error=why)
            round_dir = folder_inside(out_dir, out_dir / "rounds" / f"{round_no:04d}")
            evals = evaluator(study, designs, round_dir) if designs else []
            results = {d.number: ev for d, ev in zip(designs, evals, strict=True)} | refused
            for t in todo:
                _tell(ostudy, study, t.number, results[t.number], round_no, out_dir)
                told += 1
            if on_round is not None:
                on_round(round_no, ostudy.get_trials(deepcopy=False))
        return Outcome(told, asked_before, ostudy.get_trials(deepcopy=True))


def release(out_dir: Path) -> None:
    """Let the study folder's lock go."""
    unlock_folder(Path(out_dir))


__all__ = [
    "Design",
    "Evaluation",
    "Evaluator",
    "Outcome",
    "SweepEvaluator",
    "best_trials",
    "distributions",
    "expanded",
    "feasible",
    "open_study",
    "run_study",
    "sampler_for",
    "trial_rows",
    "write_trials",
]
